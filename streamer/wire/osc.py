"""OSC wire format (OSC 1.0), built and parsed with python-osc — sans-I/O.

Out: one bundle per frame (timetag "immediately"), one message per value::

    /kansei/au/AU12 f         0..1
    /kansei/emotion/happiness f   0..1
    /kansei/head/yaw f        degrees (also pitch, roll; streamer.vocab.HEAD_AXES)
    /kansei/gaze/yaw f        degrees relative to the head (also pitch)
    /kansei/viseme/A f        0..1 (also I, U, E, O)

A bundle never exceeds ``max_bytes`` (default 1,500, a typical Ethernet MTU, so a bundle is
never fragmented); a frame that does not fit is split into several bundles.

In: ``/kansei/text s [f]`` — a text and an optional intensity gain (0–2);
``/kansei/speak s [f]`` — a text to mouth (and show), with an optional duration in seconds
((0, 600]: the length of the TTS clip, so voice and mouth end together);
``/kansei/params s x [s x ...]`` — synthesis parameters as key/value pairs
(``/kansei/params "k" 8.0 "removal" "none"``);
``/kansei/auth s`` — the token remote senders present (:mod:`adapters.osc_in`).

Datagrams are walked by :func:`parse_packet`, not by python-osc's ``OscPacket``: that one
follows a bundle element's size without checking it (a size of -8 walks back to the same
element forever) and recurses once per nested bundle (2,500 levels raise RecursionError),
and it logs a warning per unknown type tag. Here every element size must be positive, a
multiple of 4 and inside its bundle, bundles nest at most ``MAX_BUNDLE_DEPTH`` deep, a
datagram holds at most ``MAX_MESSAGES`` messages, and type tags are checked before
python-osc decodes a message's arguments — so one datagram costs work proportional to its
length, once. Timetags are read past and ignored: inputs act on arrival.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from pythonosc import osc_bundle_builder, osc_message, osc_message_builder
from pythonosc.parsing import osc_types

from streamer.animation.speech import MAX_SPEAK_SECONDS
from streamer.checks import is_number
from streamer.contract.frame import Frame
from streamer.errors import ProtocolError

__all__ = [
    "AUTH_ADDRESS",
    "AU_PREFIX",
    "CONTROL_ADDRESS",
    "CORRECT_ADDRESS",
    "EMOTION_PREFIX",
    "GAZE_PREFIX",
    "HEAD_PREFIX",
    "MAX_BUNDLE_BYTES",
    "MAX_BUNDLE_DEPTH",
    "MAX_MESSAGES",
    "PARAMS_ADDRESS",
    "PAUSE_ADDRESS",
    "RESUME_ADDRESS",
    "SPEAK_ADDRESS",
    "TEXT_ADDRESS",
    "VISEME_PREFIX",
    "OscText",
    "auth_token",
    "decode_controls",
    "decode_corrections",
    "decode_params",
    "decode_text_packet",
    "decode_texts",
    "encode_frame",
    "encode_messages",
    "frame_values",
    "parse_packet",
]

AU_PREFIX: Final = "/kansei/au/"
EMOTION_PREFIX: Final = "/kansei/emotion/"
HEAD_PREFIX: Final = "/kansei/head/"
GAZE_PREFIX: Final = "/kansei/gaze/"
VISEME_PREFIX: Final = "/kansei/viseme/"
TEXT_ADDRESS: Final = "/kansei/text"
SPEAK_ADDRESS: Final = "/kansei/speak"
PARAMS_ADDRESS: Final = "/kansei/params"
AUTH_ADDRESS: Final = "/kansei/auth"
PAUSE_ADDRESS: Final = "/kansei/pause"
RESUME_ADDRESS: Final = "/kansei/resume"
CONTROL_ADDRESS: Final = "/kansei/control"
CORRECT_ADDRESS: Final = "/kansei/correct"
MAX_BUNDLE_BYTES: Final = 1500
#: Bundles inside bundles, at most (the outermost is 1).
MAX_BUNDLE_DEPTH: Final = 8
#: Messages in one datagram, at most.
MAX_MESSAGES: Final = 64
#: Argument types an input message may carry (no blobs, arrays, MIDI or colours).
_INPUT_TAGS: Final = frozenset("ifdhsTFN")
_BUNDLE_PREFIX: Final = b"#bundle\x00"
_BUNDLE_HEADER: Final = 16  # "#bundle\0" + 8-byte timetag
_ELEMENT_SIZE: Final = 4  # int32 size prefix of each bundle element


def frame_values(frame: Frame) -> list[tuple[str, float]]:
    """The (address, value) pairs of one frame: AUs, emotions, head, gaze, visemes, each in
    vocabulary order."""
    out = [(AU_PREFIX + name, float(v)) for name, v in frame.au.items()]
    out += [(EMOTION_PREFIX + name, float(v)) for name, v in frame.emotions.items()]
    out += [(HEAD_PREFIX + name, float(v)) for name, v in frame.head.items()]
    out += [(GAZE_PREFIX + name, float(v)) for name, v in frame.gaze.items()]
    out += [(VISEME_PREFIX + name, float(v)) for name, v in frame.visemes.items()]
    return out


def _message(address: str, value: float) -> bytes:
    builder = osc_message_builder.OscMessageBuilder(address=address)
    builder.add_arg(value, osc_message_builder.OscMessageBuilder.ARG_TYPE_FLOAT)
    return bytes(builder.build().dgram)


def _bundle(messages: list[bytes]) -> bytes:
    builder = osc_bundle_builder.OscBundleBuilder(osc_bundle_builder.IMMEDIATELY)
    for dgram in messages:
        builder.add_content(osc_message.OscMessage(dgram))
    return bytes(builder.build().dgram)


def encode_messages(values: Iterable[tuple[str, float]],
                    max_bytes: int = MAX_BUNDLE_BYTES) -> list[bytes]:
    """Bundles holding one float message per value, each at most ``max_bytes`` long."""
    bundles: list[bytes] = []
    current: list[bytes] = []
    size = _BUNDLE_HEADER
    for address, value in values:
        dgram = _message(address, value)
        need = _ELEMENT_SIZE + len(dgram)
        if _BUNDLE_HEADER + need > max_bytes:
            raise ProtocolError(f"OSC message {address} does not fit in {max_bytes} bytes")
        if current and size + need > max_bytes:
            bundles.append(_bundle(current))
            current, size = [], _BUNDLE_HEADER
        current.append(dgram)
        size += need
    if current:
        bundles.append(_bundle(current))
    return bundles


def encode_frame(frame: Frame, max_bytes: int = MAX_BUNDLE_BYTES) -> list[bytes]:
    return encode_messages(frame_values(frame), max_bytes)


@dataclass(frozen=True, slots=True)
class OscText:
    text: str
    intensity: float | None = None
    speak: bool = False
    duration: float | None = None


def _message_of(dgram: bytes, where: int) -> osc_message.OscMessage:
    try:
        _, index = osc_types.get_string(dgram, 0)
        if index < len(dgram):
            tags, _ = osc_types.get_string(dgram, index)
            if not tags.startswith(","):
                raise ProtocolError(f"OSC message at byte {where}: type tags must start "
                                    "with ','")
            unknown = sorted(set(tags[1:]) - _INPUT_TAGS)
            if unknown:
                raise ProtocolError(f"OSC message at byte {where}: unsupported argument type "
                                    f"{unknown[0]!r}")
        return osc_message.OscMessage(dgram)
    except (osc_types.ParseError, osc_message.ParseError, struct.error, IndexError) as exc:
        raise ProtocolError(f"OSC message at byte {where} does not parse: {exc}") from None
    except UnicodeDecodeError as exc:
        # python-osc decodes OSC strings itself and lets this one through.
        raise ProtocolError(f"OSC string is not UTF-8 (byte {exc.start}: {exc.reason})") from None


def parse_packet(data: bytes) -> list[osc_message.OscMessage]:
    """The messages of one datagram (a message, or a bundle of them), in datagram order.

    :class:`ProtocolError` for anything that is not well-formed OSC 1.0 within the limits
    above. Iterative: each step either consumes a whole element or finishes a bundle, so a
    datagram of n bytes takes at most n/4 steps whatever its sizes claim.
    """
    if data.startswith(b"/"):
        return [_message_of(bytes(data), 0)]
    if not data.startswith(_BUNDLE_PREFIX):
        raise ProtocolError("not an OSC packet: a datagram starts with '/' or '#bundle'")
    if len(data) < _BUNDLE_HEADER:
        raise ProtocolError("not an OSC packet: bundle shorter than its header")
    out: list[osc_message.OscMessage] = []
    # (next element's offset, end of its bundle, depth of that bundle)
    stack: list[tuple[int, int, int]] = [(_BUNDLE_HEADER, len(data), 1)]
    while stack:
        pos, end, depth = stack.pop()
        if pos >= end:
            continue
        if end - pos < _ELEMENT_SIZE:
            raise ProtocolError(f"OSC bundle element at byte {pos}: size cut off")
        (size,) = struct.unpack_from(">i", data, pos)
        start = pos + _ELEMENT_SIZE
        if size <= 0 or size % 4 or start + size > end:
            raise ProtocolError(f"OSC bundle element at byte {pos}: size {size} is not a "
                                f"positive multiple of 4 within its bundle")
        stack.append((start + size, end, depth))
        if data.startswith(_BUNDLE_PREFIX, start):
            if depth >= MAX_BUNDLE_DEPTH:
                raise ProtocolError(f"OSC bundles nested deeper than {MAX_BUNDLE_DEPTH}")
            if size < _BUNDLE_HEADER:
                raise ProtocolError(f"OSC bundle at byte {start} is shorter than its header")
            stack.append((start + _BUNDLE_HEADER, start + size, depth + 1))
        elif data.startswith(b"/", start):
            if len(out) >= MAX_MESSAGES:
                raise ProtocolError(f"more than {MAX_MESSAGES} OSC messages in one datagram")
            out.append(_message_of(bytes(data[start:start + size]), start))
        else:
            raise ProtocolError(f"OSC bundle element at byte {start} is neither a message "
                                "nor a bundle")
    return out


def _one_text(params: Sequence[Any], address: str, what: str) -> tuple[str, float | None]:
    if not params or not isinstance(params[0], str) or len(params) > 2:
        raise ProtocolError(f"{address} takes a string and {what} (a float)")
    if len(params) == 1:
        return params[0], None
    if not is_number(params[1]):
        raise ProtocolError(f"{address}: {what} must be a finite number")
    return params[0], float(params[1])


def _text(params: Sequence[Any]) -> OscText:
    text, intensity = _one_text(params, TEXT_ADDRESS, "an optional intensity")
    if intensity is not None and not 0.0 <= intensity <= 2.0:
        raise ProtocolError(f"{TEXT_ADDRESS} intensity must be a number in [0, 2]")
    return OscText(text, intensity)


def _speak(params: Sequence[Any]) -> OscText:
    text, duration = _one_text(params, SPEAK_ADDRESS, "an optional duration")
    if duration is not None and not 0.0 < duration <= MAX_SPEAK_SECONDS:
        raise ProtocolError(f"{SPEAK_ADDRESS} duration must be a number of seconds in "
                            f"(0, {MAX_SPEAK_SECONDS:g}]")
    return OscText(text, speak=True, duration=duration)


#: Input addresses -> what their arguments become.
_DECODERS: Final[Mapping[str, Callable[[Sequence[Any]], OscText]]] = {
    TEXT_ADDRESS: _text,
    SPEAK_ADDRESS: _speak,
}

#: Addresses that are not texts but are understood (read by :func:`auth_token`).
_CONTROL: Final = frozenset({AUTH_ADDRESS, PARAMS_ADDRESS, PAUSE_ADDRESS, RESUME_ADDRESS,
                             CONTROL_ADDRESS, CORRECT_ADDRESS})


def decode_texts(messages: Iterable[osc_message.OscMessage]) -> list[OscText]:
    """The texts among parsed messages; :class:`ProtocolError` for an unknown address or
    wrong arguments."""
    out: list[OscText] = []
    for msg in messages:
        decode = _DECODERS.get(msg.address)
        if decode is not None:
            out.append(decode(list(msg.params)))
        elif msg.address not in _CONTROL:
            raise ProtocolError(f"unknown OSC address {msg.address!r}; send "
                                f"{', '.join([*_DECODERS, PARAMS_ADDRESS])}")
    return out


def decode_params(messages: Iterable[osc_message.OscMessage]) -> list[dict[str, Any]]:
    """The changes of each ``/kansei/params`` message: ``s x`` pairs, a key then its value
    (numbers for k/alpha/epsilon, a string for removal). The engine checks the values."""
    out: list[dict[str, Any]] = []
    for msg in messages:
        if msg.address != PARAMS_ADDRESS:
            continue
        params = list(msg.params)
        if not params or len(params) % 2 or not all(isinstance(k, str) for k in params[::2]):
            raise ProtocolError(f"{PARAMS_ADDRESS} takes key/value pairs: a string key, then "
                                "its value")
        out.append(dict(zip(params[::2], params[1::2], strict=True)))
    return out


def _control_value(key: str, value: Any) -> tuple[str, Any]:
    if key.startswith("caps."):
        return "caps", {key[5:]: value}
    if key == "paused" and isinstance(value, int) and not isinstance(value, bool):
        return key, bool(value)  # OSC senders without T/F send 0 or 1
    if key == "off" and isinstance(value, str):
        return key, [name.strip() for name in value.split(",") if name.strip()]
    return key, value


def decode_controls(messages: Iterable[osc_message.OscMessage]) -> list[dict[str, Any]]:
    """The control changes of ``/kansei/pause``, ``/kansei/resume`` and each
    ``/kansei/control s x ...`` (key/value pairs: ``paused`` T/F or 0/1, ``caps.EMOTION``
    0-1, ``off`` a comma-separated list of emotions, ``hold``, ``fade``, ``mood_weight``).
    The engine checks the values."""
    out: list[dict[str, Any]] = []
    for msg in messages:
        if msg.address in (PAUSE_ADDRESS, RESUME_ADDRESS):
            out.append({"paused": msg.address == PAUSE_ADDRESS})
        elif msg.address == CONTROL_ADDRESS:
            params = list(msg.params)
            if not params or len(params) % 2 or not all(isinstance(k, str)
                                                        for k in params[::2]):
                raise ProtocolError(f"{CONTROL_ADDRESS} takes key/value pairs: a string "
                                    "key, then its value")
            change: dict[str, Any] = {}
            for key, value in zip(params[::2], params[1::2], strict=True):
                name, checked = _control_value(key, value)
                if name == "caps" and isinstance(change.get("caps"), dict):
                    change["caps"].update(checked)
                else:
                    change[name] = checked
            out.append(change)
    return out


def decode_corrections(messages: Iterable[osc_message.OscMessage]
                       ) -> list[tuple[str, int | None]]:
    """Each ``/kansei/correct s [i]``: the emotion (or ``calm``) a line really showed, and
    the line's analysis id (none: the newest line read from OSC and the other local
    inputs). The engine checks the emotion and the id."""
    out: list[tuple[str, int | None]] = []
    for msg in messages:
        if msg.address != CORRECT_ADDRESS:
            continue
        params = list(msg.params)
        if not (1 <= len(params) <= 2 and isinstance(params[0], str) and (
                len(params) == 1 or (isinstance(params[1], int)
                                     and not isinstance(params[1], bool) and params[1] > 0))):
            raise ProtocolError(f"{CORRECT_ADDRESS} takes an emotion (a string) and "
                                "optionally the line's id (an int above 0)")
        out.append((params[0], params[1] if len(params) == 2 else None))
    return out


def auth_token(messages: Iterable[osc_message.OscMessage]) -> str | None:
    """The token of the datagram's ``/kansei/auth s`` message, if it has one."""
    for msg in messages:
        if msg.address == AUTH_ADDRESS:
            params = list(msg.params)
            if len(params) != 1 or not isinstance(params[0], str):
                raise ProtocolError(f"{AUTH_ADDRESS} takes one string, the token")
            return params[0]
    return None


def decode_text_packet(data: bytes) -> list[OscText]:
    """The ``/kansei/text`` and ``/kansei/speak`` messages in a datagram (message or bundle).

    :class:`ProtocolError` if it does not parse as OSC, or holds a message with another
    address or wrong arguments.
    """
    return decode_texts(parse_packet(data))
