"""Wire formats: OSC golden datagrams, WebSocket message codec, recording format + schema."""

from __future__ import annotations

import json
import struct
from pathlib import Path
from types import MappingProxyType

import jsonschema
import pytest
from fixtures.schemas import recording_validator

from streamer.contract.frame import AcceptedEvent, Frame, TextEvent
from streamer.contract.ports import EngineInfo
from streamer.errors import ProtocolError, RecordingError
from streamer.pipeline import Pipeline
from streamer.vocab import AU_NAMES, EMOTIONS
from streamer.wire import messages, osc, recording


def _frame(seq: int = 3, v: float = 0.5) -> Frame:
    return Frame(seq, seq / 60, MappingProxyType(dict.fromkeys(AU_NAMES, v)),
                 MappingProxyType(dict.fromkeys(EMOTIONS, v / 2)), event=2)


# ---- OSC -------------------------------------------------------------------------------

def test_osc_bundle_golden_bytes_from_the_spec() -> None:
    # OSC 1.0: "#bundle\0", timetag 1 = "immediately", then (int32 size, message) elements.
    # Message: address padded to 4 bytes with >= 1 NUL, type tag ",f" padded, big-endian float.
    expected = (
        b"#bundle\x00"
        + b"\x00\x00\x00\x00\x00\x00\x00\x01"
        + b"\x00\x00\x00\x18"  # 24 bytes follow
        + b"/kansei/au/AU12\x00"  # 15 chars + 1 NUL = 16
        + b",f\x00\x00"
        + b"\x3f\x00\x00\x00"  # 0.5
    )
    assert osc.encode_messages([("/kansei/au/AU12", 0.5)]) == [expected]


def test_osc_emotion_message_golden_bytes() -> None:
    [bundle] = osc.encode_messages([("/kansei/emotion/sadness", 1.0)])
    element = bundle[16:]
    assert element[:4] == struct.pack(">i", 32)
    assert element[4:] == b"/kansei/emotion/sadness\x00,f\x00\x00\x3f\x80\x00\x00"


def test_frame_fits_one_bundle_with_every_au_and_emotion() -> None:
    [bundle] = osc.encode_frame(_frame())
    assert len(bundle) <= 1500
    for name in AU_NAMES:
        assert f"/kansei/au/{name}\x00".encode() in bundle
    for name in EMOTIONS:
        assert f"/kansei/emotion/{name}".encode() in bundle


def test_bundles_split_under_the_byte_limit_and_keep_every_value() -> None:
    bundles = osc.encode_frame(_frame(), max_bytes=200)
    assert len(bundles) > 3
    assert all(len(b) <= 200 for b in bundles)
    from pythonosc.osc_bundle import OscBundle

    addresses = [m.address for b in bundles for m in OscBundle(b)]
    assert addresses == [a for a, _ in osc.frame_values(_frame())]


def test_osc_text_packet_decoding() -> None:
    from pythonosc.osc_message_builder import OscMessageBuilder

    b = OscMessageBuilder("/kansei/text")
    b.add_arg("so happy")
    b.add_arg(1.5)
    assert osc.decode_text_packet(b.build().dgram) == [osc.OscText("so happy", 1.5)]
    with pytest.raises(ProtocolError, match="not an OSC packet"):
        osc.decode_text_packet(b"\x00garbage")
    other = OscMessageBuilder("/other")
    other.add_arg("x")
    with pytest.raises(ProtocolError, match="unknown OSC address"):
        osc.decode_text_packet(other.build().dgram)
    num = OscMessageBuilder("/kansei/text")
    num.add_arg(3)
    with pytest.raises(ProtocolError, match="string"):
        osc.decode_text_packet(num.build().dgram)
    # python-osc decodes the string argument itself; invalid UTF-8 must not escape as
    # UnicodeDecodeError (asyncio would log a traceback and the datagram go uncounted).
    latin1 = b"/kansei/text\x00\x00\x00\x00,s\x00\x00caf\xe9\x00\x00\x00\x00"
    with pytest.raises(ProtocolError, match="not UTF-8"):
        osc.decode_text_packet(latin1)


# ---- WebSocket messages -----------------------------------------------------------------

def test_frame_message_shape() -> None:
    msg = json.loads(messages.encode_frame(_frame()))
    assert msg["type"] == "frame" and msg["seq"] == 3 and msg["event"] == 2
    assert msg["t"] == pytest.approx(0.05)
    assert list(msg["au"]) == list(AU_NAMES) and msg["au"]["AU12"] == 0.5
    assert list(msg["emotions"]) == list(EMOTIONS)


#: A 10,000-character spoken text (the longest a line may be), as the attack row sends it.
_LONG = " ".join(("happy", "wonderful", "stream", "tonight", "amazing", "really", "thanks",
                  "everyone", "for", "coming")[k % 10] for k in range(1700))[:10_000]


def test_a_long_lines_analysis_message_is_bounded_and_its_recording_whole(
        pipeline: Pipeline) -> None:
    # Every client gets every analysis: 24 KB each for this line before the cap (issue 19,
    # row 12b: 50 such lines a second to 51 clients cost the frame loop its rate).
    analysis = pipeline.analyse(_LONG).to_dict()
    assert len(analysis["words"]) > 500
    event = AcceptedEvent(7, 1.5, TextEvent(_LONG, None, "twitch", user="Aki"), analysis)
    sent = messages.encode_analysis(event)
    assert len(sent.encode()) <= 6_000
    msg = json.loads(sent)
    assert msg["text"] == _LONG[:messages.MAX_ANALYSIS_TEXT_CHARS]
    assert msg["truncated"] is True and msg["text_length"] == 10_000
    assert msg["word_count"] == len(analysis["words"]) and msg["unknown_count"] == 0
    cut = messages.MAX_ANALYSIS_WORDS
    assert msg["words"] == analysis["words"][:cut] and msg["weights"] == analysis["weights"][:cut]
    assert msg["em"] == analysis["em"] and msg["intensity"] == analysis["intensity"]
    assert (msg["id"], msg["user"], msg["moved"]) == (7, "Aki", True)
    # A line dropped before analysis carries its text: cut the same way.
    dropped = messages.encode_analysis(
        AcceptedEvent(0, 1.5, TextEvent(_LONG, None, "twitch"), {}, False, "rate"))
    assert len(dropped.encode()) <= 1_000
    assert json.loads(dropped)["text_length"] == 10_000
    # Nothing recorded is lost: a recording is replayed and re-evaluated from its analysis.
    kept = json.loads(recording.encode_event(event))
    assert kept["text"] == _LONG and kept["analysis"]["words"] == analysis["words"]


def test_a_chat_lines_analysis_message_is_whole(pipeline: Pipeline) -> None:
    line = ("so happy " * 60)[:messages.MAX_ANALYSIS_TEXT_CHARS]
    analysis = pipeline.analyse(line).to_dict()
    msg = json.loads(messages.encode_analysis(
        AcceptedEvent(3, 0.5, TextEvent(line, None, "twitch"), analysis)))
    assert msg["text"] == line and msg["words"] == analysis["words"]
    assert "truncated" not in msg and "text_length" not in msg


@pytest.mark.parametrize(
    ("raw", "code"),
    [
        ("{nope", "bad_json"),
        (b"\xff\xfe", "bad_json"),
        ("[1, 2]", "bad_message"),
        ('{"type": "text", "text": 5}', "bad_message"),
        ('{"type": "text", "text": "a", "intensity": "loud"}', "bad_message"),
        ('{"type": "text", "text": "a", "intensity": 9}', "bad_message"),
        ('{"type": "text", "text": "a", "colour": 1}', "bad_message"),
        ('{"type": "params", "beta": 1}', "bad_message"),
        ('{"type": "params"}', "bad_message"),
        ('{"type": "dance"}', "unknown_type"),
        ('{"text": "x"}', "bad_message"),
        ('{"type": "text", "text": "a", "intensity": ' + "9" * 5000 + "}", "bad_json"),
        ("[" * 100_000 + "]" * 100_000, "bad_json"),
    ],
)
def test_bad_client_messages_get_codes(raw: str | bytes, code: str) -> None:
    with pytest.raises(messages.WireError) as info:
        messages.decode_client(raw)
    assert info.value.code == code
    reply = json.loads(messages.encode_error(info.value.code, str(info.value)))
    assert reply["type"] == "error" and reply["error"] == code and reply["message"]


def test_good_client_messages() -> None:
    assert messages.decode_client(messages.encode_text("so happy")) == \
        messages.TextRequest("so happy")
    assert messages.decode_client(messages.encode_text("ü", 0.5)) == \
        messages.TextRequest("ü", 0.5)
    assert messages.decode_client('{"type":"text","text":"hi","intensity":0.5}') == \
        messages.TextRequest("hi", 0.5)
    assert messages.decode_client('{"type":"params","k":4,"removal":"none"}') == \
        messages.ParamsRequest({"k": 4, "removal": "none"})


# ---- recording ---------------------------------------------------------------------------

def _write_recording(path: Path, frames: int, torn: bool = False) -> None:
    info = EngineInfo(fps=60, params={"k": 10.0}, animation={"seed": 0})
    ev = AcceptedEvent(1, 0.01, TextEvent("so happy", None, "ws"), {"text": "so happy"})
    lines = [recording.encode_header(info), recording.encode_event(ev)]
    lines += [recording.encode_frame(_frame(i, i / frames), info)
              for i in range(frames)]
    text = "\n".join(lines) + "\n"
    if torn:
        text += recording.encode_frame(_frame(frames), info)[:25]
    else:
        text += recording.encode_end(frames, 0) + "\n"
    path.write_text(text, encoding="utf-8")


def test_recording_lines_validate_against_the_schema(tmp_path: Path) -> None:
    schema = json.loads(recording.SCHEMA_PATH.read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    path = tmp_path / "r.jsonl"
    _write_recording(path, 10)
    for line in path.read_text(encoding="utf-8").splitlines():
        recording_validator().validate(json.loads(line))
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"type": "frame", "seq": 1, "t": 0, "event": 0, "au": [2.0],
                             "emotions": []}, schema)


def test_recording_round_trip_and_torn_last_line(tmp_path: Path) -> None:
    path = tmp_path / "r.jsonl"
    _write_recording(path, 10)
    rec = recording.read_recording(path)
    assert rec.complete and not rec.torn
    assert [f.seq for f in rec.frames] == list(range(10))
    assert rec.frames[5].au["AU12"] == pytest.approx(0.5)
    assert rec.events[0].event.text == "so happy"
    torn = tmp_path / "torn.jsonl"
    _write_recording(torn, 10, torn=True)
    rec2 = recording.read_recording(torn)
    assert rec2.torn and not rec2.complete and len(rec2.frames) == 10


def test_recording_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"type":"frame"}\n', encoding="utf-8")
    with pytest.raises(RecordingError, match="not a Kansei recording"):
        recording.read_recording(bad)
    with pytest.raises(RecordingError, match="cannot read"):
        recording.read_recording(tmp_path / "missing.jsonl")
    path = tmp_path / "mid.jsonl"
    _write_recording(path, 3)
    lines = path.read_text(encoding="utf-8").splitlines()
    lines[2] = lines[2][:10]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(RecordingError, match=":3: not JSON"):
        recording.read_recording(path)
    good = tmp_path / "good.jsonl"
    _write_recording(good, 3)
    for bad_value in ('"x"', "NaN", "1e400", "true", '"0.5"'):  # a number, never a bool
        lines = good.read_text(encoding="utf-8").splitlines()
        frame = json.loads(lines[2])
        assert frame["type"] == "frame"
        frame["au"][0] = "BAD"  # same length: only the value is wrong
        lines[2] = json.dumps(frame).replace('"BAD"', bad_value)
        edited = tmp_path / "edited.jsonl"
        edited.write_text("\n".join(lines) + "\n", encoding="utf-8")
        with pytest.raises(RecordingError, match="malformed recording"):
            recording.read_recording(edited)
    future = tmp_path / "v9.jsonl"
    future.write_text(json.dumps({"type": "header", "format": "kansei-recording",
                                  "version": 9}) + "\n", encoding="utf-8")
    with pytest.raises(RecordingError, match="version 9"):
        recording.read_recording(future)


# ---- motion channels and speech / user fields (recording version 2) -----------------------

def _moving_frame() -> Frame:
    return Frame(7, 7 / 60, MappingProxyType(dict.fromkeys(AU_NAMES, 0.25)),
                 MappingProxyType(dict.fromkeys(EMOTIONS, 0.0)), event=1,
                 head=MappingProxyType({"yaw": 4.5, "pitch": -2.25, "roll": 1.0}),
                 gaze=MappingProxyType({"yaw": -6.0, "pitch": 3.5}),
                 visemes=MappingProxyType({"A": 0.75, "I": 0.0, "U": 0.125, "E": 0.0, "O": 0.0}))


def test_motion_channels_reach_every_wire_format(tmp_path: Path) -> None:
    frame = _moving_frame()
    ws = json.loads(messages.encode_frame(frame))
    assert ws["head"] == {"yaw": 4.5, "pitch": -2.25, "roll": 1.0}
    assert ws["gaze"] == {"yaw": -6.0, "pitch": 3.5}
    assert ws["visemes"]["A"] == 0.75 and ws["visemes"]["U"] == 0.125
    values = dict(osc.frame_values(frame))
    assert values["/kansei/head/pitch"] == -2.25
    assert values["/kansei/gaze/yaw"] == -6.0
    assert values["/kansei/viseme/A"] == 0.75

    info = EngineInfo(fps=60)
    spoken = AcceptedEvent(1, 0.1, TextEvent("hello there", None, "twitch", "u1", speak=True,
                                             duration=1.5, user="Alice",
                                             meta=MappingProxyType({"mod": True})),
                           {"text": "hello there"})
    path = tmp_path / "v2.jsonl"
    path.write_text("\n".join([recording.encode_header(info), recording.encode_event(spoken),
                               recording.encode_frame(frame, info),
                               recording.encode_end(1, 0)]) + "\n", encoding="utf-8")
    for line in path.read_text(encoding="utf-8").splitlines():
        recording_validator().validate(json.loads(line))
    back = recording.read_recording(path)
    assert back.frames[0].head == frame.head
    assert back.frames[0].gaze == frame.gaze
    assert back.frames[0].visemes == frame.visemes
    event = back.events[0].event
    assert (event.speak, event.duration, event.user, dict(event.meta)) == \
        (True, 1.5, "Alice", {"mod": True})


def test_version_1_recordings_still_read_with_the_face_at_rest(tmp_path: Path) -> None:
    header = {"type": "header", "format": "kansei-recording", "version": 1, "fps": 60,
              "au_names": list(AU_NAMES), "emotions": list(EMOTIONS), "params": {}}
    frame = {"type": "frame", "seq": 0, "t": 0.0, "event": 0,
             "au": [0.5] * len(AU_NAMES), "emotions": [0.0] * len(EMOTIONS)}
    event = {"type": "event", "id": 1, "t": 0.0, "text": "hi", "intensity": None,
             "source": "ws", "analysis": {}}
    path = tmp_path / "v1.jsonl"
    path.write_text("\n".join(json.dumps(x) for x in (header, event, frame)) + "\n",
                    encoding="utf-8")
    back = recording.read_recording(path)
    assert back.frames[0].au["AU12"] == 0.5
    assert set(back.frames[0].head.values()) == {0.0}
    assert set(back.frames[0].visemes.values()) == {0.0}
    assert back.events[0].event.speak is False and back.events[0].event.user == ""
