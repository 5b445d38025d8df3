"""Recording format: JSON Lines, versioned, readable even when the writer was killed.

One JSON object per line (schema: ``recording.schema.json`` beside this module)::

    {"type":"header","format":"kansei-recording","version":1,"fps":60,
     "au_names":["AU01",...],"emotions":["happiness",...],"params":{...},"animation":{...}}
    {"type":"event","id":1,"t":0.512,"text":"so happy","intensity":null,"source":"ws",
     "analysis":{...}}
    {"type":"frame","seq":31,"t":0.516667,"event":1,"au":[0.01,...],"emotions":[0.2,...]}
    {"type":"end","frames":1800,"skipped":0}

``au`` and ``emotions`` of a frame are arrays in the header's ``au_names`` / ``emotions``
order (a third of the size of keyed objects). Lines are appended as the engine runs; a writer
killed mid-line leaves a torn last line, which :func:`read_recording` drops (and reports).
The ``end`` line is written on clean shutdown only.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

from streamer.engine.frame import AcceptedEvent, Frame, TextEvent
from streamer.engine.ports import EngineInfo
from streamer.errors import RecordingError
from streamer.wire.messages import to_json

__all__ = [
    "FORMAT",
    "SCHEMA_PATH",
    "VERSION",
    "Recording",
    "encode_end",
    "encode_event",
    "encode_frame",
    "encode_header",
    "read_recording",
]

FORMAT: Final = "kansei-recording"
VERSION: Final = 1
SCHEMA_PATH: Final = Path(__file__).with_name("recording.schema.json")
_DIGITS: Final = 6


def encode_header(info: EngineInfo) -> str:
    return to_json({"type": "header", "format": FORMAT, "version": VERSION, "fps": info.fps,
                    "au_names": list(info.au_names), "emotions": list(info.emotions),
                    "params": dict(info.params), "animation": dict(info.animation)})


def encode_event(event: AcceptedEvent) -> str:
    return to_json({"type": "event", "id": event.id, "t": round(event.t, _DIGITS),
                    "text": event.event.text, "intensity": event.event.intensity,
                    "source": event.event.source, "analysis": dict(event.analysis)})


def encode_frame(frame: Frame, au_names: tuple[str, ...], emotions: tuple[str, ...]) -> str:
    return to_json({"type": "frame", "seq": frame.seq, "t": round(frame.t, _DIGITS),
                    "event": frame.event,
                    "au": [round(frame.au.get(n, 0.0), _DIGITS) for n in au_names],
                    "emotions": [round(frame.emotions.get(n, 0.0), _DIGITS) for n in emotions]})


def encode_end(frames: int, skipped: int) -> str:
    return to_json({"type": "end", "frames": frames, "skipped": skipped})


@dataclass(frozen=True)
class Recording:
    header: Mapping[str, Any]
    info: EngineInfo
    events: tuple[AcceptedEvent, ...]
    frames: tuple[Frame, ...]
    torn: bool = False  # the last line was cut off (writer killed) and dropped
    complete: bool = False  # an "end" line was found
    lines: tuple[Mapping[str, Any], ...] = field(default=(), repr=False)


def _lines(path: Path) -> Iterator[tuple[int, bytes, bool]]:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RecordingError(f"cannot read recording {path}: {exc.strerror or exc}") from None
    raw = data.split(b"\n")
    for i, line in enumerate(raw):
        if line.strip():
            yield i + 1, line, i == len(raw) - 1


def _finite(value: Any) -> float:
    # Checked here, not at the output: a "x" or NaN from a hand-edited file otherwise
    # reaches the WebSocket encoder mid-replay as a TypeError (or as invalid JSON NaN).
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"non-finite number {value!r}")
    return number


def _values(names: tuple[str, ...], values: Any) -> Mapping[str, float]:
    return MappingProxyType({n: _finite(v) for n, v in zip(names, values, strict=True)})


def read_recording(path: Path) -> Recording:
    """Parse a recording; tolerates a torn last line, :class:`RecordingError` otherwise."""
    parsed: list[Mapping[str, Any]] = []
    torn = False
    for number, line, last in _lines(path):
        try:
            obj = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            if last:
                torn = True
                break
            raise RecordingError(f"{path}:{number}: not JSON ({exc})") from None
        if not isinstance(obj, dict) or not isinstance(obj.get("type"), str):
            raise RecordingError(f"{path}:{number}: not a recording line")
        parsed.append(obj)
    if not parsed or parsed[0].get("type") != "header" or parsed[0].get("format") != FORMAT:
        raise RecordingError(f"{path} is not a Kansei recording (no header line)")
    header = parsed[0]
    if header.get("version") != VERSION:
        raise RecordingError(
            f"{path}: recording format version {header.get('version')!r}; "
            f"this kansei reads version {VERSION}"
        )
    try:
        au_names = tuple(header["au_names"])
        emotions = tuple(header["emotions"])
        info = EngineInfo(fps=float(header["fps"]), params=header.get("params", {}),
                          animation=header.get("animation", {}), au_names=au_names,
                          emotions=emotions)
        events: list[AcceptedEvent] = []
        frames: list[Frame] = []
        complete = False
        for obj in parsed[1:]:
            kind = obj["type"]
            if kind == "frame":
                frames.append(Frame(
                    int(obj["seq"]), _finite(obj["t"]),
                    _values(au_names, obj["au"]), _values(emotions, obj["emotions"]),
                    int(obj["event"]),
                ))
            elif kind == "event":
                events.append(AcceptedEvent(
                    int(obj["id"]), float(obj["t"]),
                    TextEvent(obj["text"], obj["intensity"], obj["source"]),
                    obj["analysis"],
                ))
            elif kind == "end":
                complete = True
            else:
                raise RecordingError(f"{path}: unknown line type {kind!r}")
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordingError(f"{path}: malformed recording ({exc!r})") from None
    return Recording(header, info, tuple(events), tuple(frames), torn, complete, tuple(parsed))
