"""Rig mappings: frame values -> an avatar app's parameters, read from TOML — sans-I/O.

A rig file::

    [rig]
    name = "my-model"
    extends = "vrm0"              # optional: start from a shipped rig (or another file)
    remove = ["Blink"]            # optional: drop parameters of the rig it extends
    dominant_threshold = 0.3      # optional: the emotion that counts as "dominant"
    drive = ["mouth"]             # optional: parts of the face tracking owns that Kansei
                                  # Face drives anyway (see TRACKING_PARTS)

    [hotkeys]                     # optional: an app hotkey per dominant emotion (VTS)
    happiness = "Smile"

    [expressions]                 # optional: the model's own expression per emotion (VTS)
    happiness = "Smile.exp3.json"
    threshold = 0.5               # the emotion must reach this to show its expression
    hold = 2.0                    # seconds an expression stays at least
    fade = 0.5                    # seconds it fades in (VTS clamps to 0-2)

    [parameters.Joy]
    range = [0.0, 1.0]            # default [0, 1]
    rest = 0.0                    # value when every input is 0 (default: 0 clamped into range)
    inputs = { happiness = 1.0, AU12 = 0.2 }
    curve = "linear"              # see CURVES
    tracking = "mouth"            # optional: the streamer's tracking owns it (see below)
    comment = "where this entry comes from"

A parameter's value is ``rest + curve(sum(weight * source))`` clamped to its range; sources
are AU names (``AU12``), emotions (``happiness``), ``head.yaw|pitch|roll`` and
``gaze.yaw|pitch`` in degrees, and ``viseme.A|I|U|E|O`` (see :func:`known_sources`).
``kind = "dominant"`` makes an integer parameter instead: 0 when no input reaches the
threshold, else the 1-based position (in the file's order) of the strongest weighted input.

``tracking`` names the part of the face (:data:`TRACKING_PARTS`) the streamer's own face
tracking drives through this parameter (head turn, eye gaze and lids, blink, lip-sync):
outputs leave such a parameter alone unless the rig's ``drive`` (or the output's own
``drive`` option) names its part. A user's file need not tag VTube Studio's or VRM's own
names: :func:`tracking_parts` takes the tag of a shipped rig's parameter of that name.

Every number has a range: weights, range ends and thresholds lie within ±:data:`MAX_MAGNITUDE`
(what VTube Studio accepts for a parameter; far beyond any avatar), and a rig holds at most
:data:`MAX_PARAMETERS` parameters (real rigs have 5-100; each one costs every frame).

Everything wrong with a file — an unknown source, a range whose minimum is not below its
maximum, a rest outside it, a typo in a key — is one :class:`~streamer.errors.ConfigError`
line when the rig is loaded, never a surprise mid-stream.
"""

from __future__ import annotations

import functools
import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final, Protocol

from streamer import checks
from streamer.errors import ConfigError
from streamer.suggest import did_you_mean
from streamer.tomlfile import read_toml
from streamer.vocab import AU_NAMES, EMOTIONS, GAZE_AXES, HEAD_AXES, VISEMES, canonical_emotion

__all__ = [
    "BUILTIN_RIGS",
    "CURVES",
    "EXPRESSION_SUFFIX",
    "KINDS",
    "MAX_MAGNITUDE",
    "MAX_PARAMETERS",
    "TRACKING_PARTS",
    "TYPES",
    "ExpressionMap",
    "FrameLike",
    "Rig",
    "RigParameter",
    "drive_parts",
    "frame_sources",
    "known_sources",
    "load_rig",
    "parse_rig",
    "rig_spec",
    "tracking_parts",
]

#: The rigs shipped in ``streamer/rigs/data`` (``load_rig("vrm0")``).
BUILTIN_RIGS: Final[tuple[str, ...]] = ("arkit", "vrm0", "vrm1", "vts", "vrchat")

#: Most parameters a rig may hold (ARKit perfect sync, the largest shipped rig, has 52).
MAX_PARAMETERS: Final = 1024
#: Largest magnitude of any number in a rig file (VTube Studio's own parameter range).
MAX_MAGNITUDE: Final = 1_000_000.0

HEAD_PREFIX: Final = "head."
GAZE_PREFIX: Final = "gaze."
VISEME_PREFIX: Final = "viseme."


def _ease_in(s: float) -> float:
    return s * abs(s)


def _ease_out(s: float) -> float:
    a = abs(s)
    return math.copysign(1.0 - (1.0 - a) ** 2, s)


def _smooth(s: float) -> float:
    a = abs(s)
    return math.copysign(a * a * (3.0 - 2.0 * a), s)


#: Response curves, odd-symmetric. A non-linear curve takes the weighted sum as -1..1
#: (clamped first), so weights should scale the inputs to that range.
CURVES: Final[Mapping[str, Callable[[float], float]]] = MappingProxyType({
    "linear": lambda s: s,
    "ease-in": _ease_in,    # slow start: small inputs barely move it
    "ease-out": _ease_out,  # quick start, gentle top
    "smooth": _smooth,      # smoothstep: gentle at both ends
})

#: ``sum``: rest + curve(weighted sum). ``dominant``: index of the strongest input (int).
KINDS: Final[tuple[str, ...]] = ("sum", "dominant")

#: Parts of the face a streamer's own tracking drives (``tracking`` / ``drive`` values):
#: the head's pose, the eyes (gaze, and the lids where an app has no separate blink), the
#: blink, and the mouth's opening (lip-sync).
TRACKING_PARTS: Final[tuple[str, ...]] = ("head", "eyes", "blink", "mouth")

#: What the app receives: ``float``; ``int`` (rounded); ``bool`` (on above half the range).
TYPES: Final[tuple[str, ...]] = ("float", "int", "bool")

_PARAMETER_KEYS: Final[frozenset[str]] = frozenset(
    {"range", "rest", "inputs", "curve", "kind", "type", "threshold", "custom", "tracking",
     "comment"})
_RIG_KEYS: Final[frozenset[str]] = frozenset(
    {"name", "description", "extends", "remove", "dominant_threshold", "drive"})
_TOP_KEYS: Final[frozenset[str]] = frozenset({"rig", "parameters", "hotkeys", "expressions"})
#: VTube Studio's expression files (README "Requesting activation or deactivation of
#: expressions": a name that does not end so is refused).
EXPRESSION_SUFFIX: Final = ".exp3.json"
_EXPRESSION_SETTINGS: Final[frozenset[str]] = frozenset({"threshold", "hold", "fade"})
#: README: fadeTime is clamped to 0-2 seconds.
_MAX_FADE: Final = 2.0
_MAX_HOLD: Final = 600.0
_MAX_NAME: Final = 64
_MAX_EXTENDS: Final = 8
_DEFAULT_THRESHOLD: Final = 0.3
_HOTKEY_THRESHOLD_KEY: Final = "dominant_threshold"


class FrameLike(Protocol):
    """What a rig reads: :class:`~streamer.contract.frame.Frame` or an animation state."""

    @property
    def au(self) -> Mapping[str, float]: ...
    @property
    def emotions(self) -> Mapping[str, float]: ...
    @property
    def head(self) -> Mapping[str, float]: ...
    @property
    def gaze(self) -> Mapping[str, float]: ...
    @property
    def visemes(self) -> Mapping[str, float]: ...


@functools.cache
def known_sources() -> tuple[str, ...]:
    """Every input a rig parameter may name, in frame order."""
    return (AU_NAMES + EMOTIONS
            + tuple(HEAD_PREFIX + a for a in HEAD_AXES)
            + tuple(GAZE_PREFIX + a for a in GAZE_AXES)
            + tuple(VISEME_PREFIX + v for v in VISEMES))


def frame_sources(frame: FrameLike) -> dict[str, float]:
    """The frame flattened to ``{source: value}`` (names as in :func:`known_sources`)."""
    out: dict[str, float] = {}
    out.update(frame.au)
    out.update(frame.emotions)
    for axis, value in frame.head.items():
        out[HEAD_PREFIX + axis] = value
    for axis, value in frame.gaze.items():
        out[GAZE_PREFIX + axis] = value
    for name, value in frame.visemes.items():
        out[VISEME_PREFIX + name] = value
    return out


@dataclass(frozen=True, slots=True)
class RigParameter:
    """One parameter of an avatar app and how the frame drives it."""

    name: str
    minimum: float = 0.0
    maximum: float = 1.0
    rest: float = 0.0
    #: source (see :func:`known_sources`) -> weight
    inputs: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    curve: str = "linear"
    kind: str = "sum"
    type: str = "float"
    #: ``dominant``: the weighted input must reach this to count (None: the rig's
    #: ``dominant_threshold``)
    threshold: float | None = None
    #: the app lacks it until we create it (VTube Studio custom parameters)
    custom: bool = False
    #: the part of the face (TRACKING_PARTS) the streamer's tracking drives through it
    tracking: str | None = None
    #: where the entry comes from (a published table, a spec, or our own judgement)
    comment: str = ""

    def value(self, sources: Mapping[str, float],
              dominant_threshold: float = _DEFAULT_THRESHOLD) -> float:
        """This parameter for one flattened frame (see :func:`frame_sources`)."""
        if self.kind == "dominant":
            return self._dominant(sources, dominant_threshold
                                  if self.threshold is None else self.threshold)
        total = 0.0
        for source, weight in self.inputs.items():
            total += weight * sources.get(source, 0.0)
        if self.curve != "linear":
            total = CURVES[self.curve](min(1.0, max(-1.0, total)))
        x = self.rest + total
        if not math.isfinite(x):
            x = self.rest
        x = min(self.maximum, max(self.minimum, x))
        if self.type == "int":
            return float(round(x))
        if self.type == "bool":
            return 1.0 if x > (self.minimum + self.maximum) / 2 else 0.0
        return x

    def _dominant(self, sources: Mapping[str, float], threshold: float) -> float:
        best_index, best = 0, 0.0
        for index, (source, weight) in enumerate(self.inputs.items(), start=1):
            x = weight * sources.get(source, 0.0)
            if x >= threshold and x > 0.0 and (best_index == 0 or x > best):
                best_index, best = index, x
        return float(best_index)


@dataclass(frozen=True, slots=True)
class ExpressionMap:
    """Which of the model's own expressions (VTube Studio ``.exp3.json`` files, made by its
    rigger) shows each emotion: shown while the emotion leads the face at ``threshold`` or
    more, for ``hold`` seconds at least, fading in over ``fade`` seconds."""

    files: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    threshold: float = 0.5
    hold: float = 2.0
    fade: float = 0.5


@dataclass(frozen=True, slots=True)
class Rig:
    """A named list of parameters; :meth:`evaluate` is the whole mapping for one frame."""

    name: str
    parameters: tuple[RigParameter, ...]
    #: emotion -> the app's hotkey to trigger when it becomes dominant (VTube Studio)
    hotkeys: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    #: an emotion at or above this (0-1) is "dominant" (hotkeys, ``kind = "dominant"``)
    dominant_threshold: float = _DEFAULT_THRESHOLD
    description: str = ""
    #: ``builtin:vrm0`` or the file it was read from
    origin: str = ""
    #: parts of the face (TRACKING_PARTS) Kansei Face drives even though tracking owns them
    drive: tuple[str, ...] = ()
    #: emotion -> the model's own expression (VTube Studio)
    expressions: ExpressionMap = field(default_factory=ExpressionMap)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def parameter(self, name: str) -> RigParameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def evaluate(self, frame: FrameLike) -> dict[str, float]:
        """Every parameter's value for ``frame``, each clamped to its range (pure)."""
        sources = frame_sources(frame)
        level = self.dominant_threshold
        return {p.name: p.value(sources, level) for p in self.parameters}

    def rest(self) -> dict[str, float]:
        """Every parameter at rest (what an app should be left with when we stop)."""
        return {p.name: p.value({}, self.dominant_threshold) for p in self.parameters}

    def dominant(self, frame: FrameLike) -> str | None:
        """The strongest emotion of ``frame`` if it reaches :attr:`dominant_threshold`."""
        best: str | None = None
        level = 0.0
        for emotion in EMOTIONS:
            x = frame.emotions.get(emotion, 0.0)
            if x >= self.dominant_threshold and x > 0.0 and (best is None or x > level):
                best, level = emotion, x
        return best

    def describe(self) -> str:
        return f"{self.name} ({len(self.parameters)} parameters)"


# -- reading ------------------------------------------------------------------------------

def load_rig(spec: str | Path) -> Rig:
    """A shipped rig by name (:data:`BUILTIN_RIGS`) or a rig file (``.toml``).

    :class:`ConfigError` (one line) for an unknown name, an unreadable file, or anything in
    it that makes no sense.
    """
    return _load(spec, depth=0)


def _load(spec: str | Path, depth: int, base: Path | None = None, origin: str = "") -> Rig:
    if depth > _MAX_EXTENDS:
        raise ConfigError(f"rig {spec}: 'extends' nests deeper than {_MAX_EXTENDS} files "
                          "(a loop?)")
    text = str(spec)
    if text in BUILTIN_RIGS:
        return _builtin(text)
    path = Path(text)
    if base is not None and not path.is_absolute():
        path = base / path
    if path.suffix.lower() != ".toml" and not path.exists():
        where = f"{origin}: rig.extends: " if origin else ""
        raise ConfigError(f"{where}unknown rig {text!r}{did_you_mean(text, BUILTIN_RIGS)}: "
                          f"choose {', '.join(BUILTIN_RIGS)} or give a rig file (.toml)")
    data = read_toml(path, "rig file")
    return parse_rig(data, str(path), depth=depth, base=path.parent)


@functools.cache
def _builtin(name: str) -> Rig:
    raw = resources.files("streamer.rigs").joinpath("data", f"{name}.toml").read_text("utf-8")
    return parse_rig(tomllib.loads(raw), f"builtin:{name}")


def parse_rig(data: Mapping[str, Any], origin: str, *, depth: int = 0,
              base: Path | None = None) -> Rig:
    """A rig from a parsed TOML table; ``origin`` names it in messages."""
    where = f"rig {origin}"
    _only(data, _TOP_KEYS, where)
    head = _table(data.get("rig", {}), f"{where}: [rig]")
    _only(head, _RIG_KEYS, f"{where}: [rig]")
    parent: Rig | None = None
    if "extends" in head:
        extends = checks.text(head["extends"], f"{where}: rig.extends", max_len=1000)
        parent = _load(extends, depth + 1, base, where)
    name = checks.text(head.get("name", parent.name if parent else Path(origin).stem),
                       f"{where}: rig.name", max_len=_MAX_NAME)
    description = checks.text(head.get("description", parent.description if parent else ""),
                              f"{where}: rig.description", empty=True)
    threshold = checks.number(
        head.get(_HOTKEY_THRESHOLD_KEY,
                 parent.dominant_threshold if parent else _DEFAULT_THRESHOLD),
        f"{where}: rig.{_HOTKEY_THRESHOLD_KEY}", low=0.0, high=1.0)

    params: dict[str, RigParameter] = {p.name: p for p in parent.parameters} if parent else {}
    for gone in checks.list_of(checks.text, head.get("remove", []), f"{where}: rig.remove"):
        if gone not in params:
            raise ConfigError(
                f"{where}: rig.remove names {gone!r}, which "
                f"{'the rig it extends does not have' if parent else 'no rig has (no extends)'}"
                f"{did_you_mean(gone, params)}")
        del params[gone]
    entries = _table(data.get("parameters", {}), f"{where}: [parameters]")
    _check_count(len(entries), where)  # before reading them: 20,000 is refused at once
    for pname, entry in entries.items():
        params[pname] = _parameter(pname, entry, params.get(pname), where)
    if not params:
        raise ConfigError(f"{where}: no parameters")
    _check_count(len(params), where)  # with the ones it extends

    hotkeys = dict(parent.hotkeys) if parent else {}
    for key, value in _table(data.get("hotkeys", {}), f"{where}: [hotkeys]").items():
        emotion = canonical_emotion(key)
        label = f"{where}: hotkeys.{checks.key_label(key)}"
        if emotion is None:
            raise ConfigError(f"{label}: unknown emotion; use one of {', '.join(EMOTIONS)}")
        hotkeys[emotion] = checks.text(value, label, max_len=256)
    drive = parent.drive if parent else ()
    if "drive" in head:
        drive = drive_parts(head["drive"], f"{where}: rig.drive")
    expressions = _expressions(data.get("expressions", {}),
                               parent.expressions if parent else ExpressionMap(), where)
    return Rig(name, tuple(params.values()), MappingProxyType(hotkeys), threshold,
               description, origin, drive, expressions)


def _expressions(value: Any, base: ExpressionMap, where: str) -> ExpressionMap:
    table = _table(value, f"{where}: [expressions]")
    files = dict(base.files)
    settings: dict[str, float] = {}
    for key, entry in table.items():
        what = f"{where}: expressions.{checks.key_label(key)}"
        if key in _EXPRESSION_SETTINGS:
            high = {"threshold": 1.0, "hold": _MAX_HOLD, "fade": _MAX_FADE}[key]
            settings[key] = checks.number(entry, what, low=0.0, high=high)
            continue
        emotion = canonical_emotion(key)
        if emotion is None:
            raise ConfigError(f"{what}: neither an emotion ({', '.join(EMOTIONS)}) nor one of "
                              f"{', '.join(sorted(_EXPRESSION_SETTINGS))}")
        file = checks.text(entry, what, max_len=256)
        if not file.endswith(EXPRESSION_SUFFIX):
            raise ConfigError(f"{what}: {file!r} is not an expression file; VTube Studio's "
                              f"end in {EXPRESSION_SUFFIX} (e.g. \"{file}{EXPRESSION_SUFFIX}\")")
        files[emotion] = file
    return replace(base, files=MappingProxyType(files), **settings)


def _check_count(count: int, where: str) -> None:
    if count > MAX_PARAMETERS:
        raise ConfigError(f"{where}: {count} parameters; a rig holds at most "
                          f"{MAX_PARAMETERS} (split it, or remove the ones the app lacks)")


def _magnitude(value: Any, what: str, *, low: float = -MAX_MAGNITUDE) -> float:
    return checks.number(value, what, low=low, high=MAX_MAGNITUDE, strict=True)


def _parameter(name: str, entry: Any, base: RigParameter | None, where: str) -> RigParameter:
    what = f"{where}: parameter {name!r}"
    if not name.strip() or len(name) > _MAX_NAME or not name.isprintable():
        raise ConfigError(f"{where}: parameter name {name[:_MAX_NAME]!r} must be 1-{_MAX_NAME} "
                          "printable characters")
    table = _table(entry, what)
    _only(table, _PARAMETER_KEYS, what)
    p = base if base is not None else RigParameter(name)
    changes: dict[str, Any] = {}
    if "kind" in table:
        changes["kind"] = checks.choice(table["kind"], f"{what}: kind", KINDS)
    kind = changes.get("kind", p.kind)
    if "type" in table:
        changes["type"] = checks.choice(table["type"], f"{what}: type", TYPES)
    elif kind == "dominant":
        changes["type"] = "int"
    if "curve" in table:
        changes["curve"] = checks.choice(table["curve"], f"{what}: curve", tuple(CURVES))
    if "inputs" in table:
        changes["inputs"] = _inputs(table["inputs"], what)
    inputs = changes.get("inputs", p.inputs)
    if "range" in table:
        low, high = _range(table["range"], what)
        changes["minimum"], changes["maximum"] = low, high
    elif kind == "dominant" and base is None:
        changes["minimum"], changes["maximum"] = 0.0, float(len(inputs))
    low = changes.get("minimum", p.minimum)
    high = changes.get("maximum", p.maximum)
    if "rest" in table:
        rest = _magnitude(table["rest"], f"{what}: rest")
        if not low <= rest <= high:
            raise ConfigError(f"{what}: rest {rest:g} is outside its range [{low:g}, {high:g}]")
        changes["rest"] = rest
    elif base is None or "range" in table:
        changes["rest"] = min(high, max(low, changes.get("rest", p.rest)))
    if "threshold" in table:
        changes["threshold"] = _magnitude(table["threshold"], f"{what}: threshold", low=0.0)
    if "custom" in table:
        changes["custom"] = checks.boolean(table["custom"], f"{what}: custom")
    if "tracking" in table:
        changes["tracking"] = checks.choice(table["tracking"], f"{what}: tracking",
                                            TRACKING_PARTS)
    if "comment" in table:
        changes["comment"] = checks.text(table["comment"], f"{what}: comment", empty=True)
    out = replace(p, **changes)
    if out.kind == "dominant":
        if not out.inputs:
            raise ConfigError(f"{what}: a dominant parameter needs inputs to choose from")
        if out.type != "int":
            raise ConfigError(f"{what}: a dominant parameter is an int, not {out.type}")
        if out.minimum > 0 or out.maximum < len(out.inputs):
            raise ConfigError(f"{what}: range [{out.minimum:g}, {out.maximum:g}] cannot hold "
                              f"0-{len(out.inputs)} (none, then one per input)")
    return out


def _inputs(value: Any, what: str) -> Mapping[str, float]:
    table = _table(value, f"{what}: inputs")
    known = set(known_sources())
    out: dict[str, float] = {}
    for source, weight in table.items():
        name = canonical_emotion(source) or source
        if name not in known:
            raise ConfigError(f"{what}: unknown input {source!r}{_did_you_mean(source)}; "
                              "inputs are AUs (AU01 ... AU45), emotions (happiness ... "
                              "sadness), head.yaw|pitch|roll, gaze.yaw|pitch, viseme.A|I|U|E|O")
        if name in out:
            raise ConfigError(f"{what}: input {name!r} is given twice")
        out[name] = _magnitude(weight, f"{what}: inputs.{checks.key_label(source)}")
    return MappingProxyType(out)


def _did_you_mean(source: str) -> str:
    return did_you_mean(source, known_sources())


def _range(value: Any, what: str) -> tuple[float, float]:
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != 2:
        raise ConfigError(f"{what}: range must be [minimum, maximum], not {value!r}"[:200])
    low = _magnitude(value[0], f"{what}: range minimum")
    high = _magnitude(value[1], f"{what}: range maximum")
    if not low < high:
        raise ConfigError(f"{what}: range [{low:g}, {high:g}] is impossible "
                          "(the minimum must be below the maximum)")
    return low, high


def _table(value: Any, what: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{what} must be a table, not {type(value).__name__}")
    return value


def _only(table: Mapping[str, Any], allowed: frozenset[str], what: str) -> None:
    for key in table:
        if key not in allowed:
            raise ConfigError(f"{what}: unknown key {key!r}{did_you_mean(key, allowed)}; known: "
                              f"{', '.join(sorted(allowed))}")


def drive_parts(value: Any, what: str,
                parts: Sequence[str] = TRACKING_PARTS) -> tuple[str, ...]:
    """A check for a ``drive`` list: ``head,eyes`` (a flag) or ``["head", "eyes"]`` (a file),
    each one of ``parts``; ``none`` or empty for nothing."""
    if isinstance(value, tuple) and all(v in parts for v in value):
        return value
    if isinstance(value, str):
        items = [part.strip() for part in value.split(",") if part.strip()]
    else:
        items = list(checks.list_of(checks.text, value, what, max_items=len(TRACKING_PARTS)))
    if items == ["none"]:
        return ()
    return tuple(dict.fromkeys(checks.choice(item, what, tuple(parts)) for item in items))


def tracking_parts(rig: Rig, like: Sequence[str] = ()) -> dict[str, str]:
    """``{parameter: part}`` for the rig's parameters that the streamer's tracking owns: a
    parameter's own ``tracking`` tag, else the tag of the parameter of the same name in the
    shipped rigs ``like`` (so a user's file that names ``FaceAngleX`` or ``Blink`` afresh
    still leaves them to tracking)."""
    shipped: dict[str, str] = {}
    for other in like:
        for p in _builtin(other).parameters:
            if p.tracking is not None:
                shipped.setdefault(p.name, p.tracking)
    out: dict[str, str] = {}
    for p in rig.parameters:
        part = p.tracking or shipped.get(p.name)
        if part is not None:
            out[p.name] = part
    return out


def rig_spec(value: Any, what: str) -> str | Path:
    """A check (:mod:`streamer.checks` style) for a rig flag or config key: a shipped rig's
    name stays a string, anything else is a file path (relative to a config file's folder)."""
    if isinstance(value, Path):
        return value
    text = checks.text(value, what, max_len=1000)
    if text.lower() in BUILTIN_RIGS:
        return text.lower()
    if Path(text).suffix.lower() != ".toml":
        raise ConfigError(f"{what} must be {', '.join(BUILTIN_RIGS)} or a rig file (.toml), "
                          f"not {text!r}"[:300] + did_you_mean(text[:100], BUILTIN_RIGS))
    return Path(text)
