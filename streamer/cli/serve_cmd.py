"""``kansei serve``: the live engine — text in, animated frames out, to every adapter that is
on (the WebSocket viewer always; OSC, VMC, VTube Studio, VRChat, chat, stdin, recording,
preview as asked).

Settings come from ``--config FILE`` (TOML, see :mod:`streamer.engine.settings`), then
flags override; both are built from the adapters' own tables (:mod:`adapters.registry`).
Ctrl-C / SIGTERM stop it cleanly on every platform: the recording is closed with its end
line, sockets are closed, exit status 0.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import functools
import gc
import os
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, TextIO, cast

from streamer.animation.pronunciation import default_lexicon
from streamer.cli.commands import HelpFormatter, summary
from streamer.contract.ports import (
    ActionTaker,
    BotDoor,
    BotGate,
    Input,
    LinkBoard,
    Output,
    Reporting,
)
from streamer.contract.ratelimit import RateConfig
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.engine.analysis import ProcessWorker, ThreadWorker, Worker
from streamer.engine.engine import Analyser, Engine, settle_heap
from streamer.engine.settings import INPUTS, TEXT, TOP, ServeSettings, load_settings

if TYPE_CHECKING:
    from streamer.corrections.files import CorrectionFiles
    from streamer.pipeline import Pipeline

__all__ = [
    "LOADING",
    "NEXT_STEPS",
    "analysis",
    "corrections_for",
    "register",
    "remote_token",
    "run",
    "serve",
    "settings_from_args",
    "show_links",
]

#: The last start-up line: where a newcomer reads on (pages of the manual, by their path in
#: the checkout, since the manual has no published address).
NEXT_STEPS: Final = ("next: put the face in OBS: docs/streaming/obs.md; avatar apps: "
                     "docs/streaming/index.md; something not working: kansei doctor")

_EXAMPLES = """\
examples:
  kansei serve                                   the viewer at http://127.0.0.1:8765/
  kansei serve --stdin --speak                   type lines; the face says them
  kansei serve --vts --vmc 127.0.0.1:39539       drive VTube Studio and a VMC app
  kansei serve --chat twitch:somechannel         a Twitch channel's mood on the face
  kansei serve --chat youtube:@yourhandle        your YouTube live chat (API key: docs)
  kansei serve --events twitch:yourchannel       channel points, raids (your app's client id)
  kansei serve --chat streamerbot://127.0.0.1:8080   every chat Streamer.bot reads
  kansei serve --config examples/serve.toml      everything from a file
"""


#: Said when ``kansei serve`` listens before its meaning model is loaded.
LOADING: Final = ("meaning model: loading in the background (a second or two; a first start "
                  "builds the word space, about 15 s, and reads lines with the affect lexicons "
                  "alone meanwhile)")


def _specs() -> tuple[AdapterSpec, ...]:
    from adapters.registry import for_command

    return for_command("serve")


def register(subparsers: Any) -> None:
    from streamer.expression.params import add_synthesis_flags

    p = subparsers.add_parser(
        "serve",
        help=summary("serve"),
        description="Run the live engine: texts from the viewer, chat, OSC or stdin move a "
                    "face, streamed to the browser viewer, avatar apps (VTube Studio, VMC, "
                    "VRChat), OSC, a recording and a preview.",
        epilog=_EXAMPLES,
        formatter_class=HelpFormatter,
    )
    p.add_argument("--config", type=Path, metavar="FILE", help="TOML settings (flags override)")
    TOP.add_flags(p)
    INPUTS.add_flags(p)
    TEXT.add_flags(p)
    p.add_argument("--seed", type=int, help="seed of the idle motion (blinks, drift)")
    # Not an option: a flag's value is readable by every user of the machine. Taken only to
    # say where the token goes instead.
    p.add_argument("--token", nargs="?", const="", help=argparse.SUPPRESS)
    add_synthesis_flags(p)
    for spec in _specs():
        for section in spec.sections:
            section.add_flags(p)
    p.set_defaults(func=run)


def settings_from_args(args: argparse.Namespace,
                       specs: Sequence[AdapterSpec] | None = None) -> tuple[ServeSettings, Any]:
    """The effective settings and synthesis parameters (file, then flags)."""
    from streamer.expression.params import params_from_args
    from streamer.expression.synthesis import SynthesisParams

    settings = load_settings(args.config, args, _specs() if specs is None else specs, "serve")
    if args.seed is not None:
        settings = dataclasses.replace(
            settings, animation=dataclasses.replace(settings.animation, seed=args.seed))
    base = SynthesisParams(**settings.synthesis)
    return settings, params_from_args(args, base)


def run(args: argparse.Namespace) -> int:
    from streamer.engine import loops

    if args.token is not None:
        from streamer.userconfig import token_elsewhere

        raise token_elsewhere("--token")
    settings, params = settings_from_args(args)
    loops.resolve(settings.loop)  # a missing uvloop is an error before the model loads
    analyser, worker = analysis(settings, params)
    # What is alive now (the modules, their classes and tables, the light reader's rules)
    # lives as long as the process: frozen out of the collector's reach, the full
    # collections while the model loads and warms up walk only what they made (half their
    # 0.07 s of CPU at each start). Pipeline.warm freezes the model the same way.
    gc.freeze()
    loops.run(serve(settings, analyser, worker=worker, config=args.config), settings.loop)
    return 0


def analysis(settings: ServeSettings, params: Any, *,
             hold: threading.Event | None = None) -> tuple[Analyser, Worker]:
    """The engine's analyser and where it runs (``settings.analysis``).

    In a thread (the default) the analyser is staged (:mod:`streamer.staged`): the light
    reader answers from the start, the full model loads in the background once
    :func:`serve` listens (``hold``, for tests, keeps it back until set)."""
    from streamer.meaning.model import space_built
    from streamer.meaning.wordnet import find_wordnet_dir
    from streamer.pipeline import ParamsOnly
    from streamer.staged import Loading, StagedPipeline, light_pipeline
    from streamer.text.rules import rules_with

    if settings.analysis == "process":
        # The model is loaded in the child only; the engine keeps its params and check.
        child = functools.partial(serve_pipeline, settings.mode, None,
                                  **_reading(settings))
        return ParamsOnly(params, settings.max_text_chars), ProcessWorker(child)

    def load() -> Pipeline:
        return serve_pipeline(settings.mode, params, **_reading(settings))
    find_wordnet_dir()  # no dictionary at all: say so now, not from the background
    light = light_pipeline(params, rules_with(settings.lexicons), settings.max_text_chars,
                           languages=settings.languages)

    def ready(_pipeline: Any, seconds: float) -> None:
        settle_heap()  # the model's objects out of the collector, its temporaries returned
        say(f"meaning model ready ({settings.mode}) after {seconds:.1f} s: lines are read "
            "by it from now on")

    def failed(exc: Exception) -> None:
        say(f"{exc}; lines are read with the affect lexicons alone until a restart")

    built = functools.partial(space_built, settings.mode)
    loading = Loading(load, built, ready=ready, failed=failed, hold=hold)
    return StagedPipeline(light, loading), ThreadWorker()


def _reading(settings: ServeSettings) -> dict[str, Any]:
    return {"max_chars": settings.max_text_chars, "lexicons": settings.lexicons,
            "spelling": settings.spelling, "languages": settings.languages}


def serve_pipeline(mode: str, params: Any, *, max_chars: int, lexicons: tuple[Path, ...],
                   spelling: bool, languages: bool) -> Pipeline:
    """The full model as serve reads with it, in its thread or in a process worker's child
    (module-level and given plain values: what a child runs must pickle)."""
    from streamer.pipeline import load_pipeline

    pipeline = load_pipeline(mode, params, progress=True, max_chars=max_chars,
                             lexicons=lexicons, spelling=spelling, languages=languages)
    if languages and mode != "paper":
        # With the model: the first line that needs the language identifier (a name, an
        # emote, a typo is enough) would otherwise wait for it.
        from streamer.text.latin import shared_identifier

        shared_identifier().load()
    return pipeline


def say(line: str) -> None:
    print(f"kansei: {line}", file=sys.stderr, flush=True)


def remote_token(settings: ServeSettings) -> str | None:
    """The token remote clients need (None unless remote use is allowed): ``KANSEI_TOKEN``,
    else the one kept in the user's config folder, else a new one (kept there). Never
    printed: the line says where it is."""
    from streamer.userconfig import (
        REMOTE_TOKEN,
        TOKEN_ENV,
        check_token,
        make_token,
        read_secret,
        secret_path,
        write_secret,
    )

    if not settings.allow_remote:
        return None
    given = os.environ.get(TOKEN_ENV, "").strip()
    if given:
        say(f"remote use: clients on other machines need the token in {TOKEN_ENV}")
        return check_token(given, TOKEN_ENV)
    path = secret_path(REMOTE_TOKEN)
    token = read_secret(REMOTE_TOKEN)
    if token is None:
        token = make_token()
        path = write_secret(REMOTE_TOKEN, token)
        say(f"remote use: a new token was made and kept in {path}; clients on other "
            "machines need it (delete the file for a new one)")
    else:
        say(f"remote use: clients on other machines need the token kept in {path}")
    return check_token(token, str(path))


def corrections_for(mode: str) -> CorrectionFiles | None:
    """Where ``kansei serve`` keeps the streamer's corrections: the config directory's
    (docs/streaming/corrections.md); none with ``--mode paper``, which reads words exactly
    as the paper did."""
    from streamer.corrections.files import user_files

    return None if mode == "paper" else user_files()


def build_adapters(settings: ServeSettings, specs: Sequence[AdapterSpec],
                   ctx: BuildContext) -> list[tuple[AdapterSpec, Input | Output]]:
    """Every adapter that is on, built, in registry order."""
    return [(spec, spec.build(settings.adapters[spec.name], ctx))
            for spec in specs if spec.name in settings.adapters]


def show_links(started: Sequence[tuple[AdapterSpec, Any]]) -> None:
    """Hand every adapter with a connection state to those that show them (the control
    page), outputs apart from sources; and the chat input to the door bots come in by."""
    def reporting(role: str) -> list[Reporting]:
        return [a for spec, a in started if spec.role == role and isinstance(a, Reporting)]

    outputs, sources = reporting("output"), reporting("input")
    gates = [a for spec, a in started if spec.role == "input" and isinstance(a, BotGate)]
    for _spec, adapter in started:
        if isinstance(adapter, LinkBoard):
            adapter.show_links(outputs, sources)
        if gates and isinstance(adapter, BotDoor):
            adapter.use_gate(gates[0])  # bots' lines meet the chat's policy


async def serve(settings: ServeSettings, analyser: Analyser, *,
                stdin: TextIO | None = None, specs: Sequence[AdapterSpec] | None = None,
                worker: Worker | None = None, config: Path | None = None) -> None:
    """Run until a stop signal (or :meth:`Engine.stop`). With ``config`` (the file the
    settings came from), edits to its ``[synthesis]`` table apply while running."""
    from streamer.cli.stopping import install_stop_handlers
    from streamer.engine import loops
    from streamer.staged import StagedPipeline
    from streamer.userconfig import config_dir

    specs = _specs() if specs is None else specs
    corrections = corrections_for(settings.mode)
    if corrections is not None:
        corrections.warm()  # before the first frame, not in the tick of a channel's first line
    engine = Engine(analyser, fps=settings.fps, animation=settings.animation,
                    rate=RateConfig(settings.rate, settings.burst),
                    worker=worker or ThreadWorker(), rest=True, speak_all=settings.speak,
                    controls=settings.controls, triggers=settings.triggers,
                    corrections=corrections)
    ctx = BuildContext(control=engine, fps=settings.fps, allow_remote=settings.allow_remote,
                       token=remote_token(settings), face=settings.face,
                       config_dir=config_dir(), stdin=stdin, core=settings.core)
    built = build_adapters(settings, specs, ctx)
    staged = analyser if isinstance(analyser, StagedPipeline) else None
    if staged is None:
        if settings.analysis == "thread":
            # Touch the model once so the first real text does not pay for cold caches (a
            # process worker's child does this itself).
            analyser.analyse("hello")
        # The pronouncing dictionary too (the engine would parse it before its first
        # frame), so that its temporaries are handed back with the model's.
        default_lexicon()
        settle_heap()
    running = False
    watcher: Any = None
    started: list[tuple[AdapterSpec, Any]] = []
    uninstall = install_stop_handlers(asyncio.get_running_loop(), engine.stop)
    try:
        for spec, adapter in built:  # outputs first: an input's first text finds them
            if spec.role == "output":
                output = cast(Output, adapter)
                await output.start(engine.info)
                started.append((spec, output))
                engine.outputs.append(output)
        for spec, adapter in built:
            if spec.role == "input":
                source = cast(Input, adapter)
                await source.start(engine.submit)
                started.append((spec, source))
                if isinstance(source, ActionTaker):
                    engine.actors.append(source)
        show_links(started)
        for spec, adapter in sorted(started, key=lambda item: item[0].role != "output"):
            for line in spec.describe(adapter).splitlines():
                say(line)
        where = "a child process" if isinstance(engine.worker, ProcessWorker) else "a thread"
        say(f"engine: {settings.fps:g} fps on the {loops.current()} event loop; texts "
            f"analysed in {where}")
        for line in _describe_controls(engine):
            say(line)
        if staged is not None:
            say(LOADING)
            staged.loading.start()
        say(NEXT_STEPS)
        if config is not None:
            from streamer.cli.reload import ConfigWatcher

            watcher = ConfigWatcher(config, settings, specs, engine, say)
            watcher.start()
        running = True
        await engine.run()
    finally:
        uninstall()
        if staged is not None:
            staged.loading.release()
        if watcher is not None:
            await watcher.close()
        for _spec, adapter in reversed(started):
            try:
                await adapter.close()
            except Exception as exc:  # one adapter failing to close must not stop the rest
                say(f"{_spec.name}: error while closing: {exc}")
        if running:
            say(f"stopped after {engine.frame_count} frames ({engine.skipped} skipped)")


def _describe_controls(engine: Engine) -> list[str]:
    """Start-up lines for the triggers and any control that is not at its default."""
    lines = []
    triggers = engine.matcher.triggers
    if triggers:
        names = ", ".join(t.name for t in sorted(triggers, key=lambda t: t.index)[:8])
        more = f" and {len(triggers) - 8} more" if len(triggers) > 8 else ""
        lines.append(f"triggers: {len(triggers)} ({names}{more})")
    c = engine.controls
    changed = [f"{e} at most {v:g}" for e, v in c.caps.items() if v < 1.0]
    changed += [f"{e} off" for e in c.off]
    if c.paused:
        changed.insert(0, "paused")
    if c.mood_weight < 1.0:
        changed.append(f"chat mood weight {c.mood_weight:g}")
    if changed:
        lines.append(f"controls: {', '.join(changed)}")
    return lines
