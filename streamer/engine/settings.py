"""``kansei serve`` / ``replay`` settings: a TOML file (``--config``) overridden by flags.

The engine's own options are the sections below; every adapter adds its own section
(:mod:`streamer.contract.registry`), so the file's layout is::

    mode = "default"          # meaning model: default | paper
    fps = 60
    loop = "asyncio"          # event loop: asyncio | uvloop | auto (uvloop if installed)
    face = "default"          # face style of the preview and the viewer: default | anime | FILE
    speak = false             # move the mouth through every text
    allow_remote = false      # required to listen beyond loopback (then a token is needed)

    [inputs]                  # the flood rule, for every input
    rate = 5.0
    burst = 10
    max_text_chars = 10000
    analysis = "thread"       # where texts are analysed: thread | process

    [inputs.osc]              # adapters' own sections, e.g.
    listen = "127.0.0.1:9000" # (shorthand: [inputs] osc = "127.0.0.1:9000")

    [synthesis]               # paper §3.2, see streamer.expression.paramspec
    k = 10.0

    [animation]               # see streamer.animation.config.AnimationConfig
    attack = 0.25

    [controls]                # the live controls at start (see streamer.contract.controls)
    caps = { anger = 0.4 }

    [[triggers]]              # see streamer.triggers.spec
    command = "!hug"
    emotion = "happiness"

Unknown keys and tables are a :class:`ConfigError`; so is every value that fails its check.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from streamer import checks
from streamer.animation import AnimationConfig
from streamer.contract.registry import AdapterSpec
from streamer.endpoint import Endpoint
from streamer.engine.analysis import WORKERS
from streamer.engine.loops import DEFAULT as DEFAULT_LOOP
from streamer.engine.loops import LOOPS
from streamer.errors import ConfigError
from streamer.expression.paramspec import PARAM_SPECS
from streamer.options import Option, Section, read_sections
from streamer.text.analysis import DEFAULT_MAX_CHARS
from streamer.tomlfile import read_toml
from streamer.triggers.spec import Trigger, parse_triggers

__all__ = [
    "CORE_SECTIONS",
    "Endpoint",
    "ServeSettings",
    "load_settings",
]


def _face(value: Any, what: str) -> str:
    from streamer.face.model import FACES  # the shipped styles are the face package's fact

    name = checks.text(value, what, max_len=1000)
    if name not in FACES and not name.endswith(".json"):
        raise ConfigError(f"{what} must be one of {', '.join(FACES)} or a face-model .json "
                          f"file, not {name!r}")
    return name


TOP: Final = Section("", "engine", (
    Option("mode", lambda v, w: checks.choice(v, w, ("default", "paper")),
           "meaning model: default, or paper (the paper's method, faithfully)", "default",
           flag="--mode", metavar="MODE"),
    Option("fps", lambda v, w: checks.number(v, w, low=0.0, high=240.0, low_open=True),
           "frames per second", 60.0, flag="--fps", metavar="N", toml="number"),
    Option("loop", lambda v, w: checks.choice(v, w, LOOPS),
           "event loop: auto (uvloop when installed: pip install 'kansei-face[fast]'), "
           "asyncio, or uvloop", DEFAULT_LOOP, flag="--loop", metavar="LOOP"),
    Option("face", _face, "face style drawn by the preview and offered to the viewer: "
           "default, anime, or a face-model .json file", "default", flag="--face",
           metavar="STYLE"),
    Option("speak", checks.boolean, "move the mouth through every text, as if it were spoken",
           False, flag="--speak", takes="switch", toml="boolean"),
    Option("allow_remote", checks.boolean,
           "allow listening on non-loopback addresses (remote clients then need the token)",
           False, flag="--allow-remote", takes="switch", toml="boolean"),
    Option("triggers", parse_triggers,
           "what fires what: one [[triggers]] table each (a match: command, word, emote, "
           "regex, reward, bits, event, role; an action: emotion with strength and hold, "
           "vts_hotkey, vts_expression, vrchat, vmc, streamerbot, speak; cooldown, user_cooldown, "
           "priority), or the flag form MATCH=ACTION, e.g. --trigger '!hug=happiness:0.8:3s' "
           "(see Streaming > Triggers)", (), flag="--trigger", metavar="MATCH=ACTION",
           takes="append", toml="array of tables"),
), description="Top-level keys of the file.")

INPUTS: Final = Section("inputs", "flood rule (every input)", (
    Option("rate", lambda v, w: checks.number(v, w, low=0.0, high=1000.0, low_open=True),
           "text events per second per sender before coalescing", 5.0, flag="--rate",
           metavar="N", toml="number"),
    Option("burst", lambda v, w: checks.integer(v, w, low=1, high=10_000),
           "texts a sender may send at once before the rate applies", 10, flag="--burst",
           metavar="N", toml="integer"),
    Option("max_text_chars", lambda v, w: checks.integer(v, w, low=1, high=DEFAULT_MAX_CHARS),
           "longest text accepted, in characters", DEFAULT_MAX_CHARS,
           flag="--max-text-chars", metavar="N", toml="integer"),
    Option("analysis", lambda v, w: checks.choice(v, w, WORKERS),
           "where texts are analysed: thread (beside the frame loop) or process (a child "
           "process holding the model: a second core for busy channels, ~80 MB more)",
           "thread", flag="--analysis",
           metavar="WHERE"),
))


TEXT: Final = Section("text", "reading text", (
    Option("lexicons", lambda v, w: checks.list_of(checks.path, v, w),
           "your own chat lexicon files (TOML: a channel's emotes, slang, phrases -> words), "
           "read after the shipped one; in a config file, relative to the file", (),
           flag="--lexicon", metavar="FILE", takes="append", relative_path=True,
           toml="array of strings"),
    Option("spelling", checks.boolean, "correct typos of unknown words (hapy -> happy); "
           "false starts about a second sooner and holds 30 MB less", True,
           flag="--no-spelling", takes="negate", toml="boolean",
           flag_help="do not correct typos of unknown words (hapy -> happy): starts about a "
                     "second sooner and holds 30 MB less"),
    Option("languages", checks.boolean, "tell the language of each Latin-script chat line: "
           "read Spanish, Portuguese and Indonesian, leave French, German, ... calm; false "
           "reads every such line as English and holds 11 MB less", True,
           flag="--no-languages", takes="negate", toml="boolean",
           flag_help="read every Latin-script line as English (no per-line language "
                     "identification): holds 11 MB less"),
))


def _synthesis_table(table: Mapping[str, Any]) -> dict[str, Any]:
    from streamer.expression.synthesis import SynthesisParams

    try:
        return SynthesisParams(**table).to_dict()
    except TypeError as exc:
        raise ConfigError(f"config [synthesis]: {exc}") from None


SYNTHESIS: Final = Section(
    "synthesis", "expression synthesis (paper §3.2)",
    tuple(Option(spec.key, lambda v, w: v, f"{spec.label}: {spec.help}", spec.default,
                 toml="string" if spec.choices else "number") for spec in PARAM_SPECS),
    table=_synthesis_table,
    description="Flags: --k, --alpha, --removal, --epsilon.",
)
ANIMATION: Final = Section(
    "animation", "animation", table=AnimationConfig.from_mapping,
    description="Envelopes, holds and the idle layer: every field of AnimationConfig.",
)

def _control(key: str) -> Any:
    def check(value: Any, what: str) -> Any:
        from streamer.contract.controls import Controls

        checked = Controls().changed({key: value}, what.rsplit(".", 1)[0])
        return checked.to_dict()[key] if key != "caps" else dict(value)
    return check


CONTROLS: Final = Section("controls", "live controls", (
    Option("paused", _control("paused"), "start paused (the face at rest until resumed)",
           False, toml="boolean"),
    Option("caps", _control("caps"), "an emotion's ceiling, 0-1: { anger = 0.4 } keeps anger "
           "at most 0.4", None, toml="table"),
    Option("off", _control("off"), "emotions switched off", (), toml="array of strings"),
    Option("hold", _control("hold"), "base seconds a reaction holds at its peak, 0.2-30 "
           "(unset: [animation] hold_base)", None, toml="number"),
    Option("fade", _control("fade"), "seconds a reaction fades, 0.1-10 (unset: [animation] "
           "release)", None, toml="number"),
    Option("mood_weight", _control("mood_weight"), "how much a busy chat's mood counts, 0-1",
           1.0, toml="number"),
), description="The controls at start, and again when the file is saved while it runs (a "
   "key removed goes back to its default). The control page, OSC (/kansei/pause, "
   "/kansei/control) and the !kansei chat commands change them live.")

CORE_SECTIONS: Final[tuple[Section, ...]] = (TOP, INPUTS, TEXT, SYNTHESIS, ANIMATION, CONTROLS)


@dataclass(frozen=True, slots=True)
class ServeSettings:
    """The engine's settings and the settings of every adapter that is on."""

    mode: str = "default"
    fps: float = 60.0
    loop: str = "asyncio"
    face: str = "default"
    speak: bool = False
    allow_remote: bool = False
    triggers: tuple[Trigger, ...] = ()
    rate: float = 5.0
    burst: int = 10
    max_text_chars: int = DEFAULT_MAX_CHARS
    lexicons: tuple[Path, ...] = ()
    spelling: bool = True
    languages: bool = True
    analysis: str = "thread"
    synthesis: Mapping[str, Any] = field(default_factory=dict)
    animation: AnimationConfig = field(default_factory=AnimationConfig)
    #: the ``[controls]`` table (changes of the default controls)
    controls: Mapping[str, Any] = field(default_factory=dict)
    #: adapter name -> its settings (every option, defaults filled in), in registry order
    adapters: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    @property
    def core(self) -> dict[str, Any]:
        return {o.key: getattr(self, o.key)
                for o in (*TOP.options, *INPUTS.options, *TEXT.options)}


def _merge(file: Mapping[str, Any], flags: Mapping[str, Any], section: Section) -> dict[str, Any]:
    out = dict(file)
    for key, value in flags.items():
        if section.option(key).takes == "append" and key in out:
            out[key] = tuple(out[key]) + tuple(value)
        else:
            out[key] = value
    return out


def load_settings(config: Path | None, args: argparse.Namespace | None,
                  specs: Sequence[AdapterSpec], command: str = "serve",
                  overrides: Mapping[str, Any] | None = None) -> ServeSettings:
    """Settings from the file, then the flags, then ``overrides`` (engine keys)."""
    sections = [*CORE_SECTIONS, *(s for spec in specs for s in spec.sections)]
    from_file: dict[str, dict[str, Any]] = {}
    if config is not None:
        data = read_toml(config, "config")  # its own errors name the file
        if "token" in data:
            from streamer.userconfig import token_elsewhere

            raise token_elsewhere(f"config: token in {config}")
        try:
            from_file = read_sections(data, sections, config.parent)
        except ConfigError as exc:  # a value out of its range: say which file holds it
            message = str(exc).removeprefix("config: ")
            raise ConfigError(f"config {config}: {message}") from None
    merged: dict[str, dict[str, Any]] = {}
    for section in sections:
        flags = section.from_args(args) if args is not None else {}
        merged[section.name] = _merge(from_file.get(section.name, {}), flags, section)
    core: dict[str, Any] = {**merged[""], **merged["inputs"], **merged["text"]}
    if "" in merged["synthesis"]:
        core["synthesis"] = merged["synthesis"][""]
    if "" in merged["animation"]:
        core["animation"] = merged["animation"][""]
    if merged["controls"]:
        core["controls"] = dict(merged["controls"])
    if core.get("triggers"):
        core["triggers"] = parse_triggers(core["triggers"])  # names unique over file + flags
    core.update(overrides or {})
    adapters = {spec.name: spec.settings({k: v for s in spec.sections
                                          for k, v in merged[s.name].items()})
                for spec in specs if spec.enabled(merged[spec.section.name], command)}
    settings = ServeSettings(**core, adapters=adapters)
    _check_listeners(settings, specs)
    for spec in specs:  # the files adapters name (rig mappings), before any model loads
        if spec.check is not None and spec.name in adapters:
            spec.check(adapters[spec.name])
    return settings


def _check_listeners(settings: ServeSettings, specs: Sequence[AdapterSpec]) -> None:
    if settings.allow_remote:
        return
    for spec in specs:
        values = settings.adapters.get(spec.name)
        if values is None:
            continue
        for key in spec.listens:
            endpoint = values.get(key)
            if isinstance(endpoint, Endpoint) and not endpoint.is_loopback:
                option = spec.section.option(key)
                raise ConfigError(
                    f"{option.flag or spec.section.where(key)} {endpoint} is not a loopback "
                    "address; anyone on the network could drive the face. Pass "
                    "--allow-remote if that is what you want (remote clients then need the "
                    "token).")
