"""WebSocket client messages and recordings: JSON of any shape is a request or a WireError,
a recording file of any content is items or a RecordingError.

JSON is generated both as text (raw, and near-valid: a valid message with a few characters
changed) and as values of random shape: the fields a message has, holding every JSON type
(huge integers, floats at the edges, deep nesting, NaN and Infinity written out).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from fuzzkit import bounded_memory, examples, one_in
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from streamer.contract.frame import AcceptedEvent, Frame, ParamsEvent
from streamer.errors import RecordingError
from streamer.wire import messages, recording

pytestmark = pytest.mark.fuzz

FIELDS = ["type", "text", "intensity", "speak", "duration", "k", "alpha", "removal",
          "epsilon"]
#: Numbers at the edges: what breaks comparisons, float() and int-to-string conversion.
EDGE_NUMBERS = [0, -0.0, 1e308, -1e308, 5e-324, 2**63, 2**1023, 10**300, True, False]

json_scalars = (st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=30)
                | st.sampled_from(EDGE_NUMBERS))
json_values = st.recursive(
    json_scalars,
    lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.sampled_from(FIELDS) | st.text(max_size=6), inner, max_size=5),
    max_leaves=20)


def _dumps(value: Any) -> str:
    # allow_nan: NaN and Infinity written out, as a peer may.
    return json.dumps(value, allow_nan=True)


@st.composite
def client_messages(draw: st.DrawFn) -> str:
    kind = draw(st.sampled_from(["text", "params", "hello", 1, None]))
    body: dict[str, Any] = {"type": kind}
    body.update(draw(st.dictionaries(st.sampled_from(FIELDS[1:]), json_values, max_size=4)))
    text = _dumps(body)
    if draw(one_in(4)):  # near-valid: a few characters changed
        for _ in range(draw(st.integers(1, 3))):
            at = draw(st.integers(0, len(text)))
            text = text[:at] + draw(st.sampled_from([*'{}[]",:\\0e-', "\ud800"])) \
                + text[at + 1:]
    return text


def _check_client(data: str | bytes) -> None:
    try:
        request = messages.decode_client(data)
    except messages.WireError as exc:
        assert exc.code in messages.ERROR_CODES
        messages.encode_error(exc.code, str(exc))  # the reply can be written
        return
    if isinstance(request, messages.TextRequest):
        assert isinstance(request.text, str)
        assert request.intensity is None or 0.0 <= request.intensity <= 2.0
        assert request.duration is None or (math.isfinite(request.duration)
                                            and request.duration > 0)
    else:
        assert request.changes and "type" not in request.changes


@given(st.text(max_size=300) | st.binary(max_size=100))
@example("1" * 5000)  # over Python's 4,300-digit int limit: a plain ValueError, not JSON's
@example("[" * 100_000)  # RecursionError inside json
def test_client_raw(data: str | bytes) -> None:
    with bounded_memory(len(data)):
        _check_client(data)


@given(client_messages() | json_values.map(_dumps))
def test_client_structured(text: str) -> None:
    with bounded_memory(len(text.encode("utf-8", "surrogatepass"))):
        _check_client(text)


# -- recordings -----------------------------------------------------------------------------
def _header(**changes: Any) -> dict[str, Any]:
    header: dict[str, Any] = {
        "type": "header", "format": recording.FORMAT, "version": 2, "fps": 60,
        "au_names": ["AU01", "AU12"], "emotions": ["happiness"], "head_axes": ["yaw"],
        "gaze_axes": ["yaw"], "visemes": ["A"], "params": {}, "animation": {}}
    header.update(changes)
    return header


LINES = [
    {"type": "frame", "seq": 1, "t": 0.1, "event": 0, "au": [0.1, 0.2], "emotions": [0.5],
     "head": [1.0], "gaze": [0.0], "visemes": [0.0]},
    {"type": "event", "id": 1, "t": 0.1, "text": "so happy", "intensity": None,
     "source": "ws", "user": "", "speak": False, "duration": None, "meta": {},
     "analysis": {}},
    {"type": "params", "t": 0.2, "params": {"k": 8.0}, "source": "ws"},
    {"type": "end", "frames": 1, "skipped": 0},
]


@st.composite
def recording_lines(draw: st.DrawFn) -> dict[str, Any]:
    """A line of a known type with some fields replaced by values of any shape."""
    line = dict(draw(st.sampled_from(LINES)))
    for key in draw(st.lists(st.sampled_from(sorted(line)), max_size=3)):
        line[key] = draw(json_values)
    if draw(one_in(6)):
        del line[draw(st.sampled_from(sorted(line)))]
    return line


@st.composite
def recording_files(draw: st.DrawFn) -> bytes:
    header = _header()
    if draw(one_in(3)):  # mostly a good header, so the lines are reached
        for key in draw(st.lists(st.sampled_from(sorted(header)), max_size=2)):
            header[key] = draw(json_values)
    rows = [_dumps(header)] + [_dumps(line) for line in draw(st.lists(recording_lines(),
                                                                        max_size=6))]
    data = "\n".join(rows).encode("utf-8", "surrogatepass") + b"\n"
    if draw(one_in(10)):
        data = data[:draw(st.integers(0, len(data)))]  # the writer killed mid-line
    elif draw(one_in(10)):
        at = draw(st.integers(0, max(0, len(data) - 1)))
        data = data[:at] + draw(st.binary(min_size=1, max_size=4)) + data[at + 1:]
    return data


def _check_recording(path: Path) -> None:
    try:
        with recording.RecordingReader(path) as reader:
            for item in reader.items():
                assert isinstance(item, Frame | AcceptedEvent | ParamsEvent)
                if isinstance(item, Frame):
                    values = [*item.au.values(), *item.emotions.values(),
                              *item.visemes.values()]
                    assert all(0.0 <= v <= 1.0 for v in values)
                    assert all(abs(v) <= 180.0 for v in [*item.head.values(),
                                                         *item.gaze.values()])
                assert math.isfinite(item.t) and item.t >= 0.0
    except RecordingError as exc:
        assert "\n" not in str(exc)  # one line


_files = settings(max_examples=examples(0.5),
                  suppress_health_check=[HealthCheck.function_scoped_fixture,
                                         HealthCheck.too_slow, HealthCheck.data_too_large])


@_files
@given(recording_files() | st.binary(max_size=400))
@example(b'{"type":"header","format":"kansei-recording","version":true}\n')
def test_recordings(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "fuzz.jsonl"
    path.write_bytes(data)
    with bounded_memory(len(data)):
        _check_recording(path)

