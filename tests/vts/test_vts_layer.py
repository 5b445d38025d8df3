"""Tracking stays the streamer's on VTube Studio (issue 20): the inputs a face tracker owns
are never sent unless asked for (``--vts-drive``), everything else goes in "add" mode as an
offset from its rest, and a face at rest sends nothing that changes the model.

The protocol core is checked on a fake clock; the plugin against the test VTS peer, whose
simulated tracker shows what a streamer would see: their own values, plus Kansei's offsets.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import pytest
from fixtures.vts_peer import VtsPeer
from fixtures.waiting import until
from test_vts_protocol import injects, ready_client, reply, sent

from adapters.vts import DRIVE_PARTS, SPEC, VtsOutput, layering
from streamer.contract.frame import Frame
from streamer.contract.ports import EngineInfo
from streamer.errors import ConfigError
from streamer.rigs import load_rig, parse_rig
from streamer.vocab import AU_NAMES, EMOTIONS
from streamer.wire import vts

#: Every input VTube Studio's face tracker drives (the VTS wiki's parameter table).
TRACKER_OWNED = frozenset({
    "FaceAngleX", "FaceAngleY", "FaceAngleZ", "FacePositionX", "FacePositionY",
    "FacePositionZ", "EyeOpenLeft", "EyeOpenRight", "EyeLeftX", "EyeLeftY", "EyeRightX",
    "EyeRightY", "MouthOpen"})


@pytest.fixture(autouse=True)
def _config_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "config"
    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(folder))
    return folder


def face(seq: int, *, smile: float = 0.0, blink: float = 0.0, yaw: float = 0.0,
         talk: float = 0.0) -> Frame:
    au = dict.fromkeys(AU_NAMES, 0.0)
    au["AU12"], au["AU45"] = smile, blink
    emotions = dict.fromkeys(EMOTIONS, 0.0)
    emotions["happiness"] = smile
    visemes = dict.fromkeys(("A", "I", "U", "E", "O"), 0.0)
    visemes["A"] = talk
    return Frame(seq, seq / 60, au, emotions, 1, head={"yaw": yaw, "pitch": 3.0, "roll": 1.0},
                 gaze={"yaw": 10.0, "pitch": 0.0}, visemes=visemes)


@contextlib.asynccontextmanager
async def running(url: str, **kwargs: Any) -> AsyncIterator[VtsOutput]:
    output = VtsOutput(url, kwargs.pop("rig", None) or load_rig("vts"), backoff=(0.02, 0.2),
                       **kwargs)
    await output.start(EngineInfo(fps=60))
    try:
        yield output
    finally:
        await output.close()


async def pump(out: VtsOutput, frames: int, **kwargs: Any) -> None:
    for seq in range(frames):
        out.send_frame(face(seq, **kwargs))
        await asyncio.sleep(1 / 60)


# -- which inputs, which mode -------------------------------------------------------------------
def test_by_default_the_tracker_owned_inputs_are_left_out_and_the_rest_added() -> None:
    set_names, add_names = layering(load_rig("vts"))
    assert set_names == ()
    assert not TRACKER_OWNED & set(add_names)
    assert {"MouthSmile", "Brows", "BrowLeftY", "BrowRightY", "FaceAngry"} == set(add_names)


@pytest.mark.parametrize(("drive", "driven"), [
    (("head",), {"FaceAngleX", "FaceAngleY", "FaceAngleZ", "FacePositionX", "FacePositionY",
                 "FacePositionZ"}),
    (("eyes",), {"EyeOpenLeft", "EyeOpenRight", "EyeLeftX", "EyeLeftY", "EyeRightX",
                 "EyeRightY"}),
    (("mouth",), {"MouthOpen"}),
    (DRIVE_PARTS, TRACKER_OWNED),
])
def test_drive_puts_a_part_back_in_set_mode(drive: tuple[str, ...], driven: set[str]) -> None:
    set_names, add_names = layering(load_rig("vts"), drive)
    assert set(set_names) == driven
    assert "MouthSmile" in add_names and not driven & set(add_names)


def test_a_users_file_inherits_the_tags_and_may_ask_for_a_part() -> None:
    # A file of its own (not extending vts) that names tracker inputs afresh.
    rig = parse_rig({"rig": {"name": "mine", "drive": ["mouth"]}, "parameters": {
        "FaceAngleX": {"range": [-30, 30], "inputs": {"head.yaw": 1.0}},
        "MouthOpen": {"inputs": {"AU26": 1.0}},
        "MouthSmile": {"rest": 0.5, "inputs": {"AU12": 0.5}}}}, "mine.toml")
    assert rig.drive == ("mouth",)
    assert layering(rig) == (("MouthOpen",), ("MouthSmile",))
    assert layering(rig, ()) == ((), ("MouthSmile",))  # the flag wins over the file


def test_drive_and_tracking_checks_are_one_line() -> None:
    check = SPEC.section.option("drive").check
    assert check("head,eyes", "--vts-drive") == ("head", "eyes")
    assert check("none", "--vts-drive") == ()
    assert check(["mouth"], "outputs.vts.drive") == ("mouth",)
    with pytest.raises(ConfigError, match="--vts-drive must be one of head, eyes, mouth, "
                                          "not 'blink'"):
        check("head,blink", "--vts-drive")
    with pytest.raises(ConfigError, match=r"rig\.drive must be one of"):
        parse_rig({"rig": {"drive": ["tail"]}, "parameters": {"X": {}}}, "t")
    with pytest.raises(ConfigError, match="tracking must be one of head, eyes, blink, mouth"):
        parse_rig({"parameters": {"X": {"tracking": "hair"}}}, "t")


# -- the protocol core ------------------------------------------------------------------------
def test_offsets_are_value_minus_rest() -> None:
    assert vts.offsets({"MouthSmile": 0.8, "FaceAngry": 0.0}, {"MouthSmile": 0.5}) == \
        pytest.approx({"MouthSmile": 0.3, "FaceAngry": 0.0})


def test_set_and_add_go_in_requests_of_their_own() -> None:
    client = ready_client(names=("FaceAngleX", "MouthSmile"), additive=("MouthSmile",))
    client.update({"FaceAngleX": 10.0, "MouthSmile": 0.3}, 1.0)
    modes = {m["data"]["mode"]: m["data"]["parameterValues"] for m in injects(sent(client))}
    assert modes == {"set": [{"id": "FaceAngleX", "value": 10.0}],
                     "add": [{"id": "MouthSmile", "value": 0.3}]}
    assert client.counters.adds == 1 and client.counters.injects == 2


def test_at_rest_an_add_only_plugin_sends_zeros_for_a_second_then_nothing() -> None:
    client = ready_client(names=("MouthSmile", "Brows"), additive=("MouthSmile", "Brows"),
                          max_in_flight=10_000)
    assert client.update({"MouthSmile": 0.0, "Brows": 0.0}, 1.0) is False  # rest from start
    assert sent(client) == []
    client.update({"MouthSmile": 0.4, "Brows": 0.0}, 2.0)
    assert [m["data"]["mode"] for m in injects(sent(client))] == ["add"]
    tail = []
    for i in range(1, 180):  # three seconds at rest after the smile
        t = 2.0 + i / 60
        client.update({"MouthSmile": 0.0, "Brows": 0.0}, t)
        client.poll(t)
        tail += [(t, m["data"]["parameterValues"]) for m in injects(sent(client))]
    assert tail and all(v["value"] == 0.0 for _, values in tail for v in values)
    assert max(t for t, _ in tail) <= 2.0 + vts.REVERT_AFTER + 1e-9
    # ... and past that second, neither frames nor the keepalive send anything.
    assert client.update({"MouthSmile": 0.0, "Brows": 0.0}, 6.0) is False
    client.poll(6.5)
    assert sent(client) == []


def test_inject_replies_still_free_their_slots_with_two_modes() -> None:
    client = ready_client(names=("FaceAngleX", "MouthSmile"), additive=("MouthSmile",),
                          max_in_flight=2)
    assert client.update({"FaceAngleX": 1.0, "MouthSmile": 0.2}, 1.0)
    assert not client.update({"FaceAngleX": 1.0, "MouthSmile": 0.2}, 1.1)
    for message in injects(sent(client)):
        client.receive(reply(message, {}), 1.15)
    assert client.update({"FaceAngleX": 1.0, "MouthSmile": 0.2}, 1.2)
    assert client.counters.skipped == 1


# -- against the peer ---------------------------------------------------------------------------
async def test_a_smile_from_chat_lifts_the_tracked_mouth_and_tracking_keeps_the_rest() -> None:
    async with VtsPeer() as peer, running(peer.url) as out:
        peer.tracked.update(MouthSmile=0.55, MouthOpen=0.3, FaceAngleX=-7.0, EyeOpenLeft=0.9)
        await until(lambda: out.client.ready)
        await pump(out, 20, smile=0.8, blink=0.5, yaw=20.0, talk=1.0)
        await until(lambda: len(peer.injected) >= 5)
        assert peer.sent("set") == set()
        assert peer.sent("add") == {"MouthSmile", "Brows", "BrowLeftY", "BrowRightY",
                                    "FaceAngry"}
        offset = load_rig("vts").evaluate(face(0, smile=0.8, talk=1.0))["MouthSmile"] - 0.5
        assert offset > 0.3
        assert peer.value("MouthSmile") == pytest.approx(0.55 + offset)  # lifted, not set
        # Tracking's own values are untouched although the frames turned, blinked, talked.
        assert [peer.value(n) for n in ("MouthOpen", "FaceAngleX", "EyeOpenLeft")] == \
            [0.3, -7.0, 0.9]
        assert all(r["data"]["faceFound"] is False for s in peer.sessions for r in s.requests
                   if r["messageType"] == "InjectParameterDataRequest")
        assert "adding to 5 tracked inputs" in out.describe()


async def test_a_neutral_face_sends_nothing_that_changes_the_model() -> None:
    async with VtsPeer() as peer, running(peer.url) as out:
        peer.tracked["MouthSmile"] = 0.4
        await until(lambda: out.client.ready)
        await pump(out, 30)  # half a second of a resting face
        await asyncio.sleep(0.6)  # and the keepalive's turn
        assert peer.injected == []
        assert peer.value("MouthSmile") == 0.4


async def test_drive_head_replaces_the_tracked_head_in_set_mode() -> None:
    async with VtsPeer() as peer, running(peer.url, drive=("head",)) as out:
        peer.tracked.update(FaceAngleX=-7.0, MouthOpen=0.3)
        await until(lambda: out.client.ready)
        await pump(out, 10, yaw=20.0, talk=1.0)
        await until(lambda: bool(peer.sent("set")))
        assert peer.sent("set") == {"FaceAngleX", "FaceAngleY", "FaceAngleZ",
                                    "FacePositionX", "FacePositionY", "FacePositionZ"}
        assert peer.value("FaceAngleX") == pytest.approx(20.0)
        assert peer.value("MouthOpen") == 0.3  # not driven: still the tracker's
        assert any(r["data"]["faceFound"] is True for r in peer.sessions[0].requests
                   if r["messageType"] == "InjectParameterDataRequest")
