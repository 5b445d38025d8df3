"""OSC in: any datagram is messages or a ProtocolError, and the listener never raises.

Raw bytes, and valid-ish packets: messages with random addresses and type tags (known and
unknown) whose arguments may or may not match them, in bundles nested at random depths whose
element sizes are sometimes right and sometimes off by a little or a lot.
"""

from __future__ import annotations

import math
import struct
from typing import Any

import pytest
from fuzzkit import bounded_memory, examples, one_in
from hypothesis import example, given, settings
from hypothesis import strategies as st

from adapters.osc_in import OscInput
from streamer.contract.frame import TextEvent
from streamer.errors import ProtocolError
from streamer.wire import osc

pytestmark = pytest.mark.fuzz

ADDRESSES = [osc.TEXT_ADDRESS, osc.SPEAK_ADDRESS, osc.PARAMS_ADDRESS, osc.AUTH_ADDRESS,
             "/kansei/au/AU12", "/", "/x"]


def _pad(data: bytes) -> bytes:
    return data + b"\x00" * (4 - len(data) % 4)


def _string(text: str) -> bytes:
    return _pad(text.encode("utf-8", "surrogatepass"))


def _argument(tag: str, draw: st.DrawFn) -> bytes:
    if tag == "i":
        return struct.pack(">i", draw(st.integers(-2**31, 2**31 - 1)))
    if tag == "h":
        return struct.pack(">q", draw(st.integers(-2**63, 2**63 - 1)))
    if tag == "f":
        return struct.pack(">f", draw(st.floats(width=32)))
    if tag == "d":
        return struct.pack(">d", draw(st.floats()))
    if tag == "s":
        return _string(draw(st.text(max_size=40)))
    if tag == "b":
        blob = draw(st.binary(max_size=16))
        return struct.pack(">i", draw(st.sampled_from([len(blob), -1, 2**31 - 1]))) + _pad(blob)
    if tag in "TFN[]":
        return b""
    return draw(st.binary(max_size=8))  # an unknown tag: whatever bytes


@st.composite
def messages(draw: st.DrawFn, sound: bool = False) -> bytes:
    """One message; ``sound``: well-formed, arguments as the tags announce (else anything
    may be off)."""
    address = draw(st.sampled_from(ADDRESSES) | st.text(max_size=20).map(lambda s: "/" + s))
    alphabet = "ifdhsTFN" if sound else "ifdhsTFNbrmc[]tS"
    tags = draw(st.text(alphabet=alphabet, max_size=6)
                | st.sampled_from(["s", "sf", "sd", "si", "sT", "sfs"]))  # what inputs take
    body = b"".join(_argument(tag, draw) for tag in tags)
    prefix = ","
    if not sound:
        if draw(st.booleans()):  # arguments for other tags than those announced
            body = draw(st.binary(max_size=24))
        prefix = draw(st.sampled_from([",", ",", "", "x"]))
    data = _string(address) + _string(prefix + tags) + body
    if not sound and draw(one_in(5)):
        data = data[:draw(st.integers(0, len(data)))]  # cut anywhere
    return data


def _element(content: bytes, draw: st.DrawFn, sound: bool) -> bytes:
    size = len(content)
    if not sound:
        size = draw(st.sampled_from([size] * 3 + [size + 4, size - 4, 0, -size, -8, 2**31 - 1,
                                                  3]))
    return struct.pack(">i", size) + content


def _bundle(children: list[bytes], draw: st.DrawFn, sound: bool) -> bytes:
    timetag = draw(st.sampled_from([bytes(7) + b"\x01", b"\xff" * 8, bytes(8)]))
    return b"#bundle\x00" + timetag + b"".join(_element(c, draw, sound) for c in children)


@st.composite
def packets(draw: st.DrawFn) -> bytes:
    """A message, or a bundle of messages and bundles (up to 10 deep, past the limit of 8);
    half of them well-formed, so the decoders behind the parser are reached too."""
    sound = draw(st.booleans())
    packet = draw(messages(sound))
    for _ in range(draw(st.integers(0, 10))):
        siblings = draw(st.lists(messages(sound), max_size=2))
        packet = _bundle([packet, *siblings], draw, sound)
    return packet


def _check_parsed(data: bytes) -> None:
    """The parser contract, and what decoding what it gave must give."""
    try:
        parsed = osc.parse_packet(data)
    except ProtocolError:
        return
    assert len(parsed) <= osc.MAX_MESSAGES
    for decode in (osc.decode_texts, osc.decode_params, osc.auth_token):
        try:
            result: Any = decode(parsed)
        except ProtocolError:
            continue
        if decode is osc.decode_texts:
            for item in result:
                assert isinstance(item.text, str)
                assert item.intensity is None or 0.0 <= item.intensity <= 2.0
                assert item.duration is None or (math.isfinite(item.duration)
                                                 and item.duration > 0.0)


class _Control:
    def __init__(self) -> None:
        self.changes: list[dict[str, Any]] = []

    def set_params(self, changes: dict[str, Any], source: str, client: str) -> None:
        self.changes.append(changes)


def _listener() -> tuple[OscInput, list[TextEvent]]:
    events: list[TextEvent] = []
    listener = OscInput(control=_Control(), token="a-token-of-sixteen-bytes")  # type: ignore[arg-type]
    listener._sink = events.append  # what start() sets, without a socket
    return listener, events


@given(st.binary(max_size=2048))
@example(b"#bundle\x00" + bytes(8) + struct.pack(">i", -8))  # python-osc loops forever on it
def test_raw_datagrams(data: bytes) -> None:
    with bounded_memory(len(data)):
        _check_parsed(data)


@given(packets())
@example(b"/kansei/text\x00\x00\x00\x00,s\x00\x00\xff\xfe\x00\x00")  # not UTF-8
def test_structured_packets(data: bytes) -> None:
    with bounded_memory(len(data)):
        _check_parsed(data)


@settings(max_examples=examples(0.5))
@given(st.lists(packets() | st.binary(max_size=256), max_size=8),
       st.sampled_from(["127.0.0.1", "192.0.2.7"]))
def test_listener_never_raises(datagrams: list[bytes], host: str) -> None:
    """The adapter's own entry point: every datagram is accepted, rejected or dropped, and
    counted; no exception reaches the event loop's datagram callback."""
    listener, events = _listener()
    for i, data in enumerate(datagrams):
        listener.received(data, host, float(i))
    assert listener.accepted == len(events)
    assert all(isinstance(e.text, str) and e.source == "osc" for e in events)

