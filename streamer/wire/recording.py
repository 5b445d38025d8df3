"""Recording format: JSON Lines, versioned, readable even when the writer was killed.

One JSON object per line (schema: ``recording.schema.json`` beside this module)::

    {"type":"header","format":"kansei-recording","version":2,"fps":60,
     "au_names":["AU01",...],"emotions":["happiness",...],"head_axes":["yaw","pitch","roll"],
     "gaze_axes":["yaw","pitch"],"visemes":["A","I","U","E","O"],"params":{...},
     "animation":{...},"controls":{...}}
    {"type":"event","id":1,"t":0.512,"text":"so happy","intensity":null,"source":"ws",
     "user":"","speak":false,"duration":null,"meta":{},"analysis":{...}}
    {"type":"frame","seq":31,"t":0.516667,"event":1,"au":[0.01,...],"emotions":[0.2,...],
     "head":[1.2,-0.4,2.0],"gaze":[0.0,-3.0],"visemes":[0,0,0,0,0]}
    {"type":"params","t":4.2,"params":{"k":8.0,"alpha":18.0,...},"source":"ws"}
    {"type":"controls","t":5.0,"controls":{"paused":true,"caps":{...},"off":[],"hold":1.0,
     "fade":1.2,"mood_weight":1.0},"source":"chat","user":"somemod"}
    {"type":"trigger","t":6.1,"name":"hug","fired":true,"held":null,"source":"twitch",
     "user":"alice"}
    {"type":"correction","t":7.3,"action":"added","correction":{"number":1,
     "channel":"twitch:#aki","text":"...","label":"fear",...},"source":"chat","user":"mod"}
    {"type":"end","frames":1800,"skipped":0}

Version 3 adds the ``controls`` and ``trigger`` lines, and an event's ``moved``, ``reason``
and ``trigger`` (why a line did not move the face, the trigger it fired); a line dropped
before analysis (the chat policy, the flood rule) is an event with ``id`` 0 and an empty
``analysis``. Version 4 adds the ``correction`` lines (a correction added or undone:
docs/streaming/corrections.md); an event a correction moved names it in its analysis's
``corrected``.

``au``, ``emotions``, ``head``, ``gaze`` and ``visemes`` of a frame are arrays in the order the
header names (a third of the size of keyed objects). Version 1 files (no motion channels, no
speech or user fields) still read: their frames hold the head upright, eyes ahead, mouth
shut. Lines are appended as the engine runs; a writer
killed mid-line leaves a torn last line, which the reader drops (and reports).
The ``end`` line is written on clean shutdown only.

Reading (:class:`RecordingReader`) streams: one line in memory at a time, each checked as it
is reached — a hand-edited or corrupt file is a one-line :class:`RecordingError` naming the
line, never a traceback, a NaN in a frame or the whole file in memory.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, BinaryIO, Final

from streamer import checks
from streamer.animation.state import REST_GAZE, REST_HEAD, REST_VISEMES
from streamer.contract.controls import REASONS
from streamer.contract.frame import (
    AcceptedEvent,
    ControlsEvent,
    CorrectionEvent,
    Frame,
    ParamsEvent,
    TextEvent,
    TriggerEvent,
)
from streamer.contract.ports import EngineInfo
from streamer.errors import ConfigError, RecordingError
from streamer.wire.messages import to_json

__all__ = [
    "FORMAT",
    "MAX_DEPTH",
    "MAX_LINE_BYTES",
    "READABLE_VERSIONS",
    "SCHEMA_PATH",
    "VERSION",
    "Item",
    "Recording",
    "RecordingReader",
    "encode_controls",
    "encode_end",
    "encode_event",
    "encode_frame",
    "encode_header",
    "encode_params",
    "encode_trigger",
    "read_recording",
]

FORMAT: Final = "kansei-recording"
VERSION: Final = 4
#: Versions :func:`read_recording` understands.
READABLE_VERSIONS: Final = (1, 2, 3, 4)
SCHEMA_PATH: Final = Path(__file__).with_name("recording.schema.json")
_DIGITS: Final = 6


def encode_header(info: EngineInfo) -> str:
    return to_json({"type": "header", "format": FORMAT, "version": VERSION, "fps": info.fps,
                    "au_names": list(info.au_names), "emotions": list(info.emotions),
                    "head_axes": list(info.head_axes), "gaze_axes": list(info.gaze_axes),
                    "visemes": list(info.visemes),
                    "params": dict(info.params), "animation": dict(info.animation),
                    "controls": dict(info.controls)})


def encode_event(event: AcceptedEvent) -> str:
    text = event.event
    return to_json({"type": "event", "id": event.id, "t": round(event.t, _DIGITS),
                    "text": text.text, "intensity": text.intensity, "source": text.source,
                    "user": text.user, "speak": text.speak, "duration": text.duration,
                    "meta": dict(text.meta), "analysis": dict(event.analysis),
                    "moved": event.moved, "reason": event.reason, "trigger": event.trigger})


def encode_controls(event: ControlsEvent) -> str:
    return to_json({"type": "controls", "t": round(event.t, _DIGITS),
                    "controls": dict(event.controls), "source": event.source,
                    "user": event.user})


def encode_correction(event: CorrectionEvent) -> str:
    return to_json({"type": "correction", "t": round(event.t, _DIGITS), "action": event.action,
                    "correction": dict(event.correction), "source": event.source,
                    "user": event.user})


def encode_trigger(event: TriggerEvent) -> str:
    return to_json({"type": "trigger", "t": round(event.t, _DIGITS), "name": event.name,
                    "fired": event.fired, "held": event.held, "source": event.source,
                    "user": event.user})


def _row(values: Mapping[str, float], names: tuple[str, ...]) -> list[float]:
    return [round(values.get(n, 0.0), _DIGITS) for n in names]


def encode_frame(frame: Frame, info: EngineInfo) -> str:
    return to_json({"type": "frame", "seq": frame.seq, "t": round(frame.t, _DIGITS),
                    "event": frame.event,
                    "au": _row(frame.au, info.au_names),
                    "emotions": _row(frame.emotions, info.emotions),
                    "head": _row(frame.head, info.head_axes),
                    "gaze": _row(frame.gaze, info.gaze_axes),
                    "visemes": _row(frame.visemes, info.visemes)})


def encode_params(event: ParamsEvent) -> str:
    return to_json({"type": "params", "t": round(event.t, _DIGITS), "params": dict(event.params),
                    "source": event.source})


def encode_end(frames: int, skipped: int) -> str:
    return to_json({"type": "end", "frames": frames, "skipped": skipped})


#: Longest line read, in bytes (a frame line is ~0.5 KB, an event with the analysis of a
#: 10,000-character text ~0.3 MB); a longer one is refused, not loaded.
MAX_LINE_BYTES: Final = 8 * 1024 * 1024
#: Deepest nesting of JSON arrays/objects in one line (an analysis is about 4 deep).
MAX_DEPTH: Final = 32
#: Longest list of channel names in a header.
_MAX_NAMES: Final = 256
_UNIT: Final = (0.0, 1.0)
_DEGREES: Final = (-180.0, 180.0)

Item = AcceptedEvent | ParamsEvent | Frame | ControlsEvent | TriggerEvent | CorrectionEvent


@dataclass(frozen=True)
class Recording:
    """A whole recording in memory (tests, tools). :class:`RecordingReader` streams one."""

    header: Mapping[str, Any]
    info: EngineInfo
    events: tuple[AcceptedEvent, ...]
    frames: tuple[Frame, ...]
    params: tuple[ParamsEvent, ...] = ()
    #: the lines that never reached analysis (event lines with id 0)
    dropped: tuple[AcceptedEvent, ...] = ()
    controls: tuple[ControlsEvent, ...] = ()
    triggers: tuple[TriggerEvent, ...] = ()
    torn: bool = False  # the last line was cut off (writer killed) and dropped
    complete: bool = False  # an "end" line was found
    lines: tuple[Mapping[str, Any], ...] = field(default=(), repr=False)
    corrections: tuple[CorrectionEvent, ...] = ()

    def items(self) -> Iterator[Item]:
        """Params changes, events and frames in time order (params, then events, then
        frames of the same instant, as recorded)."""
        order: Mapping[type, int] = {ParamsEvent: 0, ControlsEvent: 0, TriggerEvent: 1,
                                     CorrectionEvent: 1, AcceptedEvent: 1, Frame: 2}
        everything: list[Item] = [*self.params, *self.controls, *self.triggers,
                                  *self.corrections, *self.dropped, *self.events,
                                  *self.frames]
        everything.sort(key=lambda item: (item.t, order[type(item)]))
        return iter(everything)


class _NotFinite(ValueError):
    pass


class _Malformed(RecordingError):
    """JSON, but a value is out of bounds (vs. a line that is not JSON at all)."""


def _reject_constant(name: str) -> Any:
    raise _NotFinite(f"{name} is not a finite number")


def _parse(line: bytes, where: str) -> dict[str, Any]:
    try:
        obj = json.loads(line, parse_constant=_reject_constant)
    except RecursionError:
        raise _Malformed(f"{where}: nested deeper than {MAX_DEPTH}") from None
    except _NotFinite as exc:
        raise _Malformed(f"{where}: malformed recording: {exc}") from None
    except (ValueError, UnicodeDecodeError) as exc:
        # ValueError covers JSONDecodeError, NaN/Infinity and integers over Python's
        # 4,300-digit limit.
        raise RecordingError(f"{where}: not JSON ({exc})") from None
    if not isinstance(obj, dict) or not isinstance(obj.get("type"), str):
        raise RecordingError(f"{where}: not a recording line")
    return obj


def _get(obj: Mapping[str, Any], key: str, check: Callable[[Any, str], Any],
         default: Any = ...) -> Any:
    if key not in obj:
        if default is ...:
            raise ConfigError(f"{key!r} is missing")
        return default
    return check(obj[key], repr(key))


def _names(value: Any, what: str) -> tuple[str, ...]:
    names = checks.list_of(lambda v, w: checks.text(v, w, max_len=64), value, what,
                           max_items=_MAX_NAMES)
    return tuple(names)


def _object(value: Any, what: str) -> Mapping[str, Any]:
    """A free-form object (analysis, meta, params, animation): passed on to outputs, so its
    nesting is capped here (json.loads alone stops only near the recursion limit)."""
    if not isinstance(value, dict):
        raise ConfigError(f"{what} must be an object, not {type(value).__name__}")
    return checks.nesting(value, what, MAX_DEPTH)


def _time(value: Any, what: str) -> float:
    return checks.number(value, what, low=0.0, strict=True)


def _count(value: Any, what: str) -> int:
    return checks.integer(value, what, low=0, strict=True)


def _values(names: tuple[str, ...], bounds: tuple[float, float]) -> Callable[[Any, str],
                                                                           Mapping[str, float]]:
    low, high = bounds

    def check(value: Any, what: str) -> Mapping[str, float]:
        if not isinstance(value, list) or len(value) != len(names):
            raise ConfigError(f"{what} must be a list of {len(names)} numbers")
        # Fast path for the common case (every line of a recording is a frame); the
        # per-value check below only runs to name what is wrong.
        if not all(type(v) in (int, float) and low <= v <= high for v in value):
            for v in value:
                checks.number(v, what, low=low, high=high, strict=True)
        return MappingProxyType(dict(zip(names, map(float, value), strict=True)))
    return check


def _optional(check: Callable[[Any, str], Any]) -> Callable[[Any, str], Any]:
    return lambda value, what: None if value is None else check(value, what)


def _header_info(header: Mapping[str, Any]) -> EngineInfo:
    return EngineInfo(
        fps=_get(header, "fps", lambda v, w: checks.number(v, w, low=0.0, high=1000.0,
                                                            low_open=True, strict=True)),
        params=_get(header, "params", _object, {}),
        animation=_get(header, "animation", _object, {}),
        au_names=_get(header, "au_names", _names),
        emotions=_get(header, "emotions", _names),
        head_axes=_get(header, "head_axes", _names, tuple(REST_HEAD)),
        gaze_axes=_get(header, "gaze_axes", _names, tuple(REST_GAZE)),
        visemes=_get(header, "visemes", _names, tuple(REST_VISEMES)),
        live=False,
        controls=_get(header, "controls", _object, {}))


class _Lines:
    """What each line type becomes, checked field by field against the header's names."""

    def __init__(self, info: EngineInfo) -> None:
        self._au = _values(info.au_names, _UNIT)
        self._emotions = _values(info.emotions, _UNIT)
        self._head = _values(info.head_axes, _DEGREES)
        self._gaze = _values(info.gaze_axes, _DEGREES)
        self._visemes = _values(info.visemes, _UNIT)
        self.table: Mapping[str, Callable[[Mapping[str, Any]], Item | None]] = {
            "frame": self._frame, "event": self._event, "params": self._params,
            "controls": self._controls, "trigger": self._trigger,
            "correction": self._correction, "end": lambda obj: None,
        }

    def _frame(self, obj: Mapping[str, Any]) -> Frame:
        return Frame(_get(obj, "seq", _count), _get(obj, "t", _time),
                     _get(obj, "au", self._au), _get(obj, "emotions", self._emotions),
                     _get(obj, "event", _count), _get(obj, "head", self._head, REST_HEAD),
                     _get(obj, "gaze", self._gaze, REST_GAZE),
                     _get(obj, "visemes", self._visemes, REST_VISEMES))

    def _event(self, obj: Mapping[str, Any]) -> AcceptedEvent:
        text = TextEvent(
            _get(obj, "text", lambda v, w: checks.text(v, w, max_len=1_000_000, empty=True)),
            _get(obj, "intensity",
                 _optional(lambda v, w: checks.number(v, w, low=0.0, high=2.0, strict=True))),
            _get(obj, "source", lambda v, w: checks.text(v, w, max_len=256, empty=True)),
            speak=_get(obj, "speak", checks.boolean, False),
            duration=_get(obj, "duration", _optional(
                lambda v, w: checks.number(v, w, low=0.0, low_open=True, strict=True)), None),
            user=_get(obj, "user", lambda v, w: checks.text(v, w, max_len=1024, empty=True),
                      ""),
            meta=MappingProxyType(dict(_get(obj, "meta", _object, {}))))
        return AcceptedEvent(_get(obj, "id", _count), _get(obj, "t", _time), text,
                             _get(obj, "analysis", _object),
                             _get(obj, "moved", checks.boolean, True),
                             _get(obj, "reason", _optional(_reason), None),
                             _get(obj, "trigger", _optional(_label), None))

    def _controls(self, obj: Mapping[str, Any]) -> ControlsEvent:
        return ControlsEvent(_get(obj, "t", _time),
                             MappingProxyType(dict(_get(obj, "controls", _object))),
                             _get(obj, "source", _label, "api"), _get(obj, "user", _label, ""))

    def _correction(self, obj: Mapping[str, Any]) -> CorrectionEvent:
        return CorrectionEvent(
            _get(obj, "t", _time),
            _get(obj, "action", lambda v, w: checks.choice(v, w, ("added", "undone"))),
            MappingProxyType(dict(_get(obj, "correction", _object))),
            _get(obj, "source", _label, ""), _get(obj, "user", _label, ""))

    def _trigger(self, obj: Mapping[str, Any]) -> TriggerEvent:
        return TriggerEvent(_get(obj, "t", _time), _get(obj, "name", _label),
                            _get(obj, "fired", checks.boolean),
                            _get(obj, "held", _optional(_held), None),
                            _get(obj, "source", _label, ""), _get(obj, "user", _label, ""))

    def _params(self, obj: Mapping[str, Any]) -> ParamsEvent:
        return ParamsEvent(_get(obj, "t", _time),
                           MappingProxyType(dict(_get(obj, "params", _object))),
                           _get(obj, "source", lambda v, w: checks.text(v, w, max_len=256),
                                "api"))


def _label(value: Any, what: str) -> str:
    return checks.text(value, what, max_len=256, empty=True)


def _reason(value: Any, what: str) -> str:
    return checks.choice(value, what, REASONS)


def _held(value: Any, what: str) -> str:
    return checks.choice(value, what, ("cooldown", "user_cooldown"))


class RecordingReader:
    """Reads a recording one line at a time: the header at once (:class:`RecordingError` if
    it is not a Kansei recording), then :meth:`items` checks each line as it is reached.

    Memory stays one line deep however long the file; every number is checked finite and in
    range (AUs, emotions and visemes 0-1, head and gaze within ±180°, times >= 0), nesting is
    capped at ``MAX_DEPTH``, a line at ``MAX_LINE_BYTES``. A torn last line (the writer was
    killed mid-line) is dropped and flagged in :attr:`torn`.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self._file: BinaryIO = path.open("rb")
        except OSError as exc:
            raise RecordingError(f"cannot read recording {path}: {exc.strerror or exc}") \
                from None
        self._number = 0
        self.torn = False
        self.complete = False
        try:
            first = self._next_line()
            if first is None:
                raise RecordingError(f"{path} is not a Kansei recording (no header line)")
            try:
                header = _parse(first, f"{path}:1")
            except _Malformed:
                raise
            except RecordingError:
                raise RecordingError(f"{path} is not a Kansei recording (no header line)") \
                    from None
            if header.get("type") != "header" or header.get("format") != FORMAT:
                raise RecordingError(f"{path} is not a Kansei recording (no header line)")
            version = header.get("version")
            if version not in READABLE_VERSIONS or isinstance(version, bool):
                raise RecordingError(
                    f"{path}: recording format version {_shown(version)}; "
                    f"this kansei reads versions {', '.join(map(str, READABLE_VERSIONS))}")
            try:
                self.info = _header_info(header)
            except ConfigError as exc:
                raise RecordingError(f"{path}:1: malformed recording header: {exc}") from None
        except BaseException:
            self._file.close()
            raise
        self.header: Mapping[str, Any] = header
        self._lines = _Lines(self.info)

    def _next_line(self) -> bytes | None:
        """The next non-blank line (None at the end); sets :attr:`torn` for a last line
        without its newline that does not parse."""
        while True:
            line = self._file.readline(MAX_LINE_BYTES + 1)
            if not line:
                return None
            self._number += 1
            if len(line) > MAX_LINE_BYTES:
                raise RecordingError(f"{self.path}:{self._number}: line longer than "
                                     f"{MAX_LINE_BYTES} bytes")
            if line.strip():
                return line

    def lines(self) -> Iterator[tuple[Mapping[str, Any], Item | None]]:
        """Each line after the header, parsed and checked, with what it becomes."""
        while (line := self._next_line()) is not None:
            where = f"{self.path}:{self._number}"
            try:
                obj = _parse(line, where)
            except RecordingError:
                if not line.endswith(b"\n") and self._file.read(1) == b"":
                    self.torn = True  # the writer died mid-line
                    return
                raise
            build = self._lines.table.get(obj["type"])
            if build is None:
                raise RecordingError(f"{where}: unknown line type {_shown(obj['type'])}")
            try:
                item = build(obj)
            except ConfigError as exc:
                raise RecordingError(f"{where}: malformed recording: {exc}") from None
            if obj["type"] == "end":
                self.complete = True
            yield obj, item

    def items(self) -> Iterator[Item]:
        """Params changes, events and frames in file order (the order they happened)."""
        for _, item in self.lines():
            if item is not None:
                yield item

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> RecordingReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _shown(value: Any) -> str:
    shown = repr(value)
    return shown if len(shown) <= 40 else shown[:37] + "..."


def read_recording(path: Path) -> Recording:
    """A whole recording in memory; tolerates a torn last line, :class:`RecordingError`
    otherwise. For playback use :class:`RecordingReader`, which streams."""
    events: list[AcceptedEvent] = []
    dropped: list[AcceptedEvent] = []
    frames: list[Frame] = []
    changes: list[ParamsEvent] = []
    controls: list[ControlsEvent] = []
    triggers: list[TriggerEvent] = []
    corrections: list[CorrectionEvent] = []
    parsed: list[Mapping[str, Any]] = []
    with RecordingReader(path) as reader:
        parsed.append(reader.header)
        for obj, item in reader.lines():
            parsed.append(obj)
            if isinstance(item, Frame):
                frames.append(item)
            elif isinstance(item, AcceptedEvent):
                (events if item.id else dropped).append(item)
            elif isinstance(item, ParamsEvent):
                changes.append(item)
            elif isinstance(item, ControlsEvent):
                controls.append(item)
            elif isinstance(item, TriggerEvent):
                triggers.append(item)
            elif isinstance(item, CorrectionEvent):
                corrections.append(item)
        return Recording(reader.header, reader.info, tuple(events), tuple(frames),
                         tuple(changes), tuple(dropped), tuple(controls), tuple(triggers),
                         reader.torn, reader.complete, tuple(parsed), tuple(corrections))
