"""The WebSocket protocol (JSON text messages), encoded and decoded in one place.

Server → client::

    {"type": "hello", "version": 1, "fps": 60, "live": true, "face": "default",
     "au_names": [...], "emotions": [...],
     "head_axes": ["yaw", "pitch", "roll"], "gaze_axes": ["yaw", "pitch"],
     "visemes": ["A", "I", "U", "E", "O"],
     "params": {"k": 10, "alpha": 18, "removal": "mean", "epsilon": null},
     "param_spec": [{"key": "k", "label": "expressiveness", "minimum": 0, ...}, ...]}
    {"type": "frame", "seq": 120, "t": 2.0, "event": 3,
     "au": {"AU01": 0.01, ...}, "emotions": {"happiness": 0.7, ...},
     "head": {"yaw": 1.2, "pitch": -0.4, "roll": 2.0},      (degrees, streamer.vocab.HEAD_AXES)
     "gaze": {"yaw": 0.0, "pitch": -3.0},                    (degrees, relative to the head)
     "visemes": {"A": 0.0, "I": 0.0, "U": 0.0, "E": 0.0, "O": 0.0}}
    {"type": "analysis", "id": 3, "t": 1.98, "source": "ws", "user": "", "speak": false,
     "text": "...", "words": [...], ...}
    {"type": "params", "params": {...}}          (after a params change, to everyone)
    {"type": "controls", "paused": false, "caps": {"anger": 0.4, ...}, "off": [],
     "hold": 1.0, "fade": 1.2, "mood_weight": 1.0, "source": "ws", "user": ""}
        (after a control change, to everyone; the hello's "controls" holds the same
         without source and user)
    {"type": "trigger", "name": "hug", "fired": true, "held": null, "t": 3.2,
     "source": "twitch", "user": "alice"}          (a trigger matched; held: cooldown,
                                                     user_cooldown)
    {"type": "correction", "action": "added", "t": 4.1, "source": "ws", "user": "",
     "correction": {"number": 3, "channel": "twitch:#aki", "text": "...", "label": "fear",
                    "shown": "disgust", "line": 12, "source": "ws", "user": "", "at": 1.7e9}}
        (a correction was added or undone — "action": "undone" — to everyone)
    {"type": "corrections", "corrections": [{"number": 1, ...}, ...]}
        (the answer to a "corrections" message, to that client only)
    {"type": "error", "error": "bad_json", "message": "..."}

An ``analysis`` carries at most :data:`MAX_ANALYSIS_TEXT_CHARS` of its line and
:data:`MAX_ANALYSIS_WORDS` items of each per-word list; a cut one has ``"truncated": true``,
``text_length``, ``word_count`` and ``unknown_count``. Every ``analysis`` says ``moved``
(whether the line moved the face), ``reason`` (why not: one of
:data:`streamer.contract.controls.REASONS`, else null) and ``trigger`` (the trigger it
fired, else null); a line dropped before analysis (chat policy, flood rule) is an
``analysis`` with ``"id": 0`` and only ``text``, ``user``, ``source`` and those three, sent
only to the clients subscribed to ``status`` (the control page).

Client → server::

    {"type": "text", "text": "so happy", "intensity": 1.0}   (intensity optional, 0–2)
    {"type": "text", "text": "hello chat", "speak": true, "duration": 1.8}
        (speak: mouth the words; duration: seconds the line lasts, (0, 600], e.g. the length
         of the TTS clip, so voice and mouth end together; without it, the speaking rate)
    {"type": "params", "k": 8, "alpha": 18, "removal": "none"}   (each optional)
    {"type": "control", "paused": true, "caps": {"anger": 0.4}, "off": ["disgust"],
     "hold": 2.0, "fade": 1.0, "mood_weight": 0.5}                (each optional)
    {"type": "subscribe", "topic": "status"}
        (a ``status`` message now and once a second after, for the control page)
    {"type": "correct", "id": 12, "emotion": "surprise"}
    {"type": "correct", "text": "don't open that door", "emotion": "fear",
     "channel": "twitch:#aki"}
        (the line with analysis id 12 — or this text, said in channel, default "local" —
         showed that emotion, or "calm"; the channel's next similar lines read so at once;
         docs/streaming/corrections.md. Refused with "bad_correction" under --mode paper)
    {"type": "corrections", "channel": "twitch:#aki"}   (channel optional: every channel)
    {"type": "undo_correction", "channel": "twitch:#aki", "number": 3}
        (each optional: channel "local", number the channel's newest correction)

Status (to subscribers only)::

    {"type": "status", "t": 12.5,
     "outputs": [{"name": "vts", "state": "retrying", "detail": "retrying in 4 s"}, ...],
     "sources": [{"name": "twitch:channel", "state": "connected", "detail": "..."}, ...],
     "reasons": {"rate": 0, ...}, "triggers": [...], "recent": [...]}
    {"type": "event", "text": "thanks for the raid!", "user": "Aki", "source": "firebot"}
    {"type": "event", "trigger": "hug", "user": "Aki", "source": "sammi"}
        (a bot's line, or a trigger of the trigger table by name (text then optional): user
        and source optional; the same body as ``POST /api/event``)
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from streamer import checks
from streamer.animation.speech import MAX_SPEAK_SECONDS
from streamer.checks import is_number
from streamer.contract.controls import CONTROL_KEYS
from streamer.contract.frame import (
    AcceptedEvent,
    ControlsEvent,
    CorrectionEvent,
    Frame,
    TriggerEvent,
)
from streamer.contract.ports import EngineInfo, LinkStatus
from streamer.errors import ConfigError, ProtocolError
from streamer.expression.paramspec import PARAM_KEYS, param_spec_json

__all__ = [
    "ERROR_CODES",
    "MAX_ANALYSIS_TEXT_CHARS",
    "MAX_ANALYSIS_WORDS",
    "PROTOCOL_VERSION",
    "STATUS_TOPICS",
    "ClientMessage",
    "ControlRequest",
    "CorrectRequest",
    "CorrectionsRequest",
    "ParamsRequest",
    "SubscribeRequest",
    "TextRequest",
    "UndoCorrectionRequest",
    "WireError",
    "decode_client",
    "encode_analysis",
    "encode_controls",
    "encode_correction",
    "encode_corrections",
    "encode_error",
    "encode_frame",
    "encode_hello",
    "encode_params",
    "encode_status",
    "encode_text",
    "encode_trigger",
    "to_json",
]

PROTOCOL_VERSION: Final = 1
#: Every ``error`` code a client can receive. A message over the size limit gets none: the
#: websockets library closes that connection with 1009 before we read it.
ERROR_CODES: Final[tuple[str, ...]] = (
    "bad_json",  # not JSON / not UTF-8 / binary frame
    "bad_message",  # JSON, but the wrong shape or types
    "unknown_type",  # a "type" the server does not know
    "bad_params",  # params the pipeline refuses
    "bad_text",  # text the pipeline refuses (empty after cleaning, too long)
    "bad_control",  # a control change the engine refuses (unknown emotion, out of range)
    "bad_correction",  # a correction that cannot be taken (unknown line, rate, paper mode)
)
#: Deepest nesting a client message may have (none needs more than 2).
MAX_DEPTH: Final = 8
_DIGITS: Final = 4
_TEXT_FIELDS: Final = frozenset({"type", "text", "intensity", "speak", "duration"})
_EVENT_FIELDS: Final = frozenset({"type", "text", "user", "source", "trigger"})
#: What an event's ``source`` may be: a short name (``firebot``, ``mixitup``, ``discord``).
#: Longest trigger name an event may ask for (trigger names are at most 60 characters).
MAX_TRIGGER_CHARS: Final = 60
_SOURCE: Final = re.compile(r"[a-z0-9][a-z0-9_.-]{0,31}")
#: Longest ``user`` name taken.
MAX_USER_CHARS: Final = 100
_DEGREE_DIGITS: Final = 3
#: Most characters of a line an ``analysis`` message carries: every chat platform's line
#: whole (Twitch allows 500, YouTube 200); a longer spoken text or caption is cut.
MAX_ANALYSIS_TEXT_CHARS: Final = 500
#: Most items of each per-word list (``words``, ``weights``, ``unknown``) it carries.
MAX_ANALYSIS_WORDS: Final = 100
#: The analysis' lists that grow with the line (``weights`` goes with ``words``), and the
#: keys a cut message gives their whole length under.
_WORD_LISTS: Final = ("words", "weights", "unknown")
_COUNTS: Final = {"words": "word_count", "unknown": "unknown_count"}
#: What a client may subscribe to.
STATUS_TOPICS: Final = ("status",)
#: The engine's parts of a status message (empty where the engine has none).
_ENGINE_PARTS: Final[Mapping[str, Any]] = {"reasons": {}, "triggers": [], "recent": []}


def to_json(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"), ensure_ascii=False, default=_default)


def _default(obj: Any) -> Any:
    # numpy scalars / arrays and tuples of them from the analysis record.
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, Mapping):
        return dict(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _rounded(values: Mapping[str, float], digits: int = _DIGITS) -> dict[str, float]:
    return {k: round(v, digits) for k, v in values.items()}


def encode_hello(info: EngineInfo, face: str = "default",
                 avatar: Mapping[str, str] | None = None, avatars: Sequence[str] = ()) -> str:
    """``face`` is the style the server was started with (``--face``): the viewer shows it
    unless its URL names another. ``avatar`` (``{"name", "url"}``) is the VRM model it was
    started with (``--avatar``), ``avatars`` the names of the models kept in the user's
    config directory (``?avatar=NAME``)."""
    return to_json({"type": "hello", "version": PROTOCOL_VERSION, "fps": info.fps,
                    "live": info.live, "face": face,
                    "avatar": dict(avatar) if avatar is not None else None,
                    "avatars": list(avatars),
                    "au_names": list(info.au_names), "emotions": list(info.emotions),
                    "head_axes": list(info.head_axes), "gaze_axes": list(info.gaze_axes),
                    "visemes": list(info.visemes), "params": dict(info.params),
                    "param_spec": param_spec_json(), "controls": dict(info.controls)})


def encode_frame(frame: Frame, avatar: Mapping[str, float] | None = None) -> str:
    """``avatar``: the viewer's avatar rig evaluated for this frame (``[viewer] avatar_rig``),
    the values the VRM face style applies to the model's expressions by name."""
    body = {"type": "frame", "seq": frame.seq, "t": round(frame.t, 6),
            "event": frame.event, "au": _rounded(frame.au),
            "emotions": _rounded(frame.emotions),
            "head": _rounded(frame.head, _DEGREE_DIGITS),
            "gaze": _rounded(frame.gaze, _DEGREE_DIGITS),
            "visemes": _rounded(frame.visemes)}
    if avatar is not None:
        body["avatar"] = _rounded(avatar)
    return to_json(body)


def encode_analysis(event: AcceptedEvent) -> str:
    """Every client gets this once per line, so a long line is cut to its first
    :data:`MAX_ANALYSIS_TEXT_CHARS` characters and :data:`MAX_ANALYSIS_WORDS` words (see
    :func:`_capped`); recordings keep the whole analysis (:mod:`streamer.wire.recording`)."""
    body = {k: v for k, v in event.analysis.items() if k not in ("type", "id")}
    source = event.event
    if not event.id:
        body["text"] = source.text  # dropped before analysis: what was said, at least
    _capped(body)
    return to_json({"type": "analysis", "id": event.id, "t": round(event.t, 6),
                    "source": source.source, "user": source.user, "speak": source.speak,
                    **body, "moved": event.moved, "reason": event.reason,
                    "trigger": event.trigger})


def _capped(body: dict[str, Any]) -> None:
    """Cut ``body``'s text and per-word lists to the analysis limits, in place. A cut message
    says ``"truncated": true`` with the whole line's ``text_length``, ``word_count`` and
    ``unknown_count``.

    A 10,000-character line's analysis is ~24 KB, sent to every client: with 50 speakers of
    such lines the writes, not the analysis, cost the frame loop its rate (issue 19, row 12b).
    """
    text = body.get("text")
    lists = {key: body[key] for key in _WORD_LISTS if isinstance(body.get(key), list | tuple)}
    if not ((isinstance(text, str) and len(text) > MAX_ANALYSIS_TEXT_CHARS)
            or any(len(v) > MAX_ANALYSIS_WORDS for v in lists.values())):
        return
    if isinstance(text, str):
        body["text"] = text[:MAX_ANALYSIS_TEXT_CHARS]
    for key, value in lists.items():
        body[key] = list(value[:MAX_ANALYSIS_WORDS])
    body["truncated"] = True
    body["text_length"] = len(text) if isinstance(text, str) else 0
    for key, count in _COUNTS.items():
        if key in lists:
            body[count] = len(lists[key])


def encode_controls(event: ControlsEvent) -> str:
    return to_json({"type": "controls", **event.controls, "source": event.source,
                    "user": event.user})


def encode_correction(event: CorrectionEvent) -> str:
    return to_json({"type": "correction", "action": event.action, "t": round(event.t, 6),
                    "source": event.source, "user": event.user,
                    "correction": dict(event.correction)})


def encode_corrections(corrections: Sequence[Mapping[str, Any]]) -> str:
    return to_json({"type": "corrections", "corrections": [dict(c) for c in corrections]})


def encode_trigger(event: TriggerEvent) -> str:
    return to_json({"type": "trigger", "name": event.name, "fired": event.fired,
                    "held": event.held, "t": round(event.t, 6), "source": event.source,
                    "user": event.user})


def encode_params(params: Mapping[str, Any]) -> str:
    return to_json({"type": "params", "params": dict(params)})


def encode_error(code: str, message: str) -> str:
    assert code in ERROR_CODES, code
    return to_json({"type": "error", "error": code, "message": message})


def _links(links: Any) -> list[dict[str, str]]:
    return [{"name": link.name, "state": link.state.value, "detail": link.detail}
            for link in links]


def encode_status(t: float, outputs: tuple[LinkStatus, ...], sources: tuple[LinkStatus, ...],
                  engine: Mapping[str, Any]) -> str:
    """The control page's 1 Hz ``status`` message; ``engine`` holds the engine's parts."""
    body: dict[str, Any] = {"type": "status", "t": round(t, 3), "outputs": _links(outputs),
                            "sources": _links(sources)}
    for key, empty in _ENGINE_PARTS.items():
        body[key] = engine.get(key, empty)
    return to_json(body)


def encode_text(text: str, intensity: float | None = None, *, speak: bool = False,
                duration: float | None = None) -> str:
    """A client's text message (for Python clients: benchmarks, bots, tests)."""
    body: dict[str, Any] = {"type": "text", "text": text}
    if intensity is not None:
        body["intensity"] = intensity
    if speak:
        body["speak"] = True
    if duration is not None:
        body["duration"] = duration
    return to_json(body)


@dataclass(frozen=True, slots=True)
class TextRequest:
    text: str
    intensity: float | None = None
    speak: bool = False
    duration: float | None = None


@dataclass(frozen=True, slots=True)
class ParamsRequest:
    changes: Mapping[str, Any]


@dataclass(frozen=True, slots=True)
class ControlRequest:
    """A change of the live controls (checked by the engine: ``bad_control``)."""

    changes: Mapping[str, Any]


@dataclass(frozen=True, slots=True)
class SubscribeRequest:
    topic: str


@dataclass(frozen=True, slots=True)
class EventRequest:
    """A line from a bot or a script (``POST /api/event``, or ``type: event``)."""

    text: str
    user: str = ""
    source: str = "bot"
    #: a trigger of the trigger table to fire by name ("" : none)
    trigger: str = ""


@dataclass(frozen=True, slots=True)
class CorrectRequest:
    """A correction: the line ``line`` (an analysis id) or ``text`` (in ``channel``) showed
    ``emotion`` (checked by the engine: ``bad_correction``)."""

    emotion: str
    line: int | None = None
    text: str | None = None
    channel: str | None = None


@dataclass(frozen=True, slots=True)
class CorrectionsRequest:
    channel: str | None = None


@dataclass(frozen=True, slots=True)
class UndoCorrectionRequest:
    channel: str | None = None
    number: int | None = None


ClientMessage = (TextRequest | ParamsRequest | ControlRequest | SubscribeRequest
                 | EventRequest | CorrectRequest | CorrectionsRequest | UndoCorrectionRequest)

#: Longest channel name and corrected text a correction message may carry.
MAX_CHANNEL_CHARS: Final = 200
MAX_CORRECTED_CHARS: Final = 2000
_CORRECTION_FIELDS: Final = {
    "correct": frozenset({"type", "id", "text", "emotion", "channel"}),
    "corrections": frozenset({"type", "channel"}),
    "undo_correction": frozenset({"type", "channel", "number"}),
}


def _optional_channel(msg: Mapping[str, Any]) -> str | None:
    channel = msg.get("channel")
    if channel is not None and not (isinstance(channel, str) and channel.strip()
                                    and len(channel) <= MAX_CHANNEL_CHARS):
        raise _fail("bad_correction", "'channel' must be a channel name such as "
                    f"\"twitch:#name\" or \"local\" (at most {MAX_CHANNEL_CHARS} characters)")
    return channel


def _positive(msg: Mapping[str, Any], key: str) -> int | None:
    value = msg.get(key)
    if value is not None and not (isinstance(value, int) and not isinstance(value, bool)
                                  and 0 < value < 2**53):
        raise _fail("bad_correction", f"'{key}' must be a whole number above 0")
    return value


def _decode_correction(kind: str, msg: Mapping[str, Any]) -> ClientMessage:
    extra = sorted(set(msg) - _CORRECTION_FIELDS[kind])
    if extra:
        raise _fail("bad_correction", f"unknown field {extra[0]!r} in a {kind} message; "
                    f"known: {', '.join(sorted(_CORRECTION_FIELDS[kind] - {'type'}))}")
    channel = _optional_channel(msg)
    if kind == "corrections":
        return CorrectionsRequest(channel)
    if kind == "undo_correction":
        return UndoCorrectionRequest(channel, _positive(msg, "number"))
    emotion = msg.get("emotion")
    if not isinstance(emotion, str) or not emotion.strip() or len(emotion) > 40:
        raise _fail("bad_correction", "'emotion' must name an emotion or \"calm\"")
    line, text = _positive(msg, "id"), msg.get("text")
    if text is not None and not (isinstance(text, str) and text.strip()
                                 and len(text) <= MAX_CORRECTED_CHARS):
        raise _fail("bad_correction", f"'text' must be the line (1-{MAX_CORRECTED_CHARS} "
                    "characters)")
    if (line is None) == (text is None):
        raise _fail("bad_correction", "a correct message names the line: 'id' (its "
                    "analysis id) or 'text', not both")
    return CorrectRequest(emotion, line, text, channel)


def decode_event(msg: Mapping[str, Any]) -> EventRequest:
    """An event message's fields (``type`` already known to be ``event`` or absent)."""
    extra = sorted(set(msg) - _EVENT_FIELDS)
    if extra:
        raise _fail("bad_message", f"unknown field {extra[0]!r} in an event; known: text, "
                    "trigger, user, source")
    trigger = msg.get("trigger", "")
    if not isinstance(trigger, str) or len(trigger) > MAX_TRIGGER_CHARS:
        raise _fail("bad_message", f"'trigger' must be a trigger's name (a string of at most "
                    f"{MAX_TRIGGER_CHARS} characters)")
    text = msg.get("text", "" if trigger else None)
    if not isinstance(text, str):
        raise _fail("bad_message", "'text' must be a string (or give 'trigger': a trigger's "
                    "name)")
    user = msg.get("user", "")
    if not isinstance(user, str) or len(user) > MAX_USER_CHARS:
        raise _fail("bad_message", f"'user' must be a string of at most {MAX_USER_CHARS} "
                    "characters")
    source = msg.get("source", "bot")
    if not isinstance(source, str) or not _SOURCE.fullmatch(source):
        raise _fail("bad_message", "'source' must be a short name: lower-case letters, "
                    "digits, '_', '.', '-', at most 32 (e.g. \"firebot\")")
    return EventRequest(text, " ".join(user.split()), source, trigger.strip())


class WireError(ProtocolError):
    """A client message that cannot be taken, with the ``error`` code to answer with."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        assert code in ERROR_CODES, code
        self.code = code


def _fail(code: str, message: str) -> WireError:
    return WireError(code, message)


def _object(data: str) -> dict[str, Any]:
    try:
        msg = json.loads(data)
    except (ValueError, RecursionError) as exc:
        # ValueError, not only JSONDecodeError: an integer literal over Python's 4300-digit
        # limit fails in int() with a plain ValueError.
        raise _fail("bad_json", f"not valid JSON: {exc}") from None
    if not isinstance(msg, dict):
        raise _fail("bad_message", "a message must be a JSON object")
    try:
        checks.nesting(msg, "a message", MAX_DEPTH)
    except ConfigError as exc:
        raise _fail("bad_message", str(exc)) from None
    return msg


def decode_post(data: bytes) -> EventRequest:
    """The body of ``POST /api/event``: an event message, its ``type`` optional."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise _fail("bad_json", "the body is not UTF-8") from None
    msg = _object(text)
    if msg.get("type", "event") != "event":
        raise _fail("unknown_type", "POST /api/event takes an event: {\"text\": ...}")
    return decode_event(msg)


def decode_client(data: str | bytes) -> ClientMessage:
    """Parse one client message; :class:`WireError` (a ProtocolError with a code) otherwise."""
    if isinstance(data, bytes):
        raise _fail("bad_json", "binary messages are not accepted; send JSON text")
    msg = _object(data)
    kind = msg.get("type")
    if kind == "event":
        return decode_event(msg)
    if kind == "text":
        text = msg.get("text")
        if not isinstance(text, str):
            raise _fail("bad_message", "'text' must be a string")
        intensity = msg.get("intensity")
        if intensity is not None and not (is_number(intensity) and 0.0 <= intensity <= 2.0):
            raise _fail("bad_message", "'intensity' must be a number in [0, 2]")
        speak = msg.get("speak", False)
        if not isinstance(speak, bool):
            raise _fail("bad_message", "'speak' must be true or false")
        duration = msg.get("duration")
        if duration is not None and not (is_number(duration)
                                         and 0.0 < duration <= MAX_SPEAK_SECONDS):
            raise _fail("bad_message", f"'duration' must be a number of seconds in "
                        f"(0, {MAX_SPEAK_SECONDS:g}]")
        extra = sorted(set(msg) - _TEXT_FIELDS)
        if extra:
            raise _fail("bad_message", f"unknown field {extra[0]!r} in a text message")
        return TextRequest(text, None if intensity is None else float(intensity), speak,
                           None if duration is None else float(duration))
    if kind == "params":
        changes = {k: v for k, v in msg.items() if k != "type"}
        unknown = sorted(set(changes) - set(PARAM_KEYS))
        if unknown:
            raise _fail("bad_message", f"unknown parameter {unknown[0]!r}; "
                        f"known: {', '.join(PARAM_KEYS)}")
        if not changes:
            raise _fail("bad_message", "a params message needs at least one parameter")
        return ParamsRequest(changes)
    if kind == "control":
        changes = {k: v for k, v in msg.items() if k != "type"}
        unknown = sorted(set(changes) - set(CONTROL_KEYS))
        if unknown:
            raise _fail("bad_control", f"unknown control {unknown[0]!r}; known: "
                        f"{', '.join(CONTROL_KEYS)}")
        if not changes:
            raise _fail("bad_control", "a control message needs at least one control")
        return ControlRequest(changes)
    if kind == "subscribe":
        return _subscribe(msg)
    if isinstance(kind, str) and kind in _CORRECTION_FIELDS:
        return _decode_correction(kind, msg)
    if not isinstance(kind, str):
        raise _fail("bad_message", "a message needs a string 'type'")
    raise _fail("unknown_type", f"unknown message type {kind!r}; send 'text', 'event', "
                "'params', 'control', 'subscribe', 'correct', 'corrections' or "
                "'undo_correction'")


def _subscribe(msg: Mapping[str, Any]) -> SubscribeRequest:
    topic = msg.get("topic")
    if topic not in STATUS_TOPICS:
        raise _fail("bad_message", f"'topic' must be one of {', '.join(STATUS_TOPICS)}")
    extra = sorted(set(msg) - {"type", "topic"})
    if extra:
        raise _fail("bad_message", f"unknown field {extra[0]!r} in a subscribe message")
    return SubscribeRequest(str(topic))
