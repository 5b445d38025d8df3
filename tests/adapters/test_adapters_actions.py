"""Trigger actions in the outputs over real sockets: a VTS hotkey against the test VTS peer, a
VRChat parameter set and set back, a VMC clip held for its hold — and the pure Held table."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest
from fixtures.vts_peer import VtsPeer
from fixtures.waiting import until
from pythonosc.osc_message import OscMessage
from test_adapters_vmc import _elements, _frame
from test_adapters_vrchat import _drain, _tags
from vts.test_vts_output import FAST, Pump

from adapters.vmc import VmcOutput
from adapters.vrchat import VrchatOutput
from adapters.vts import VtsOutput
from streamer.contract.frame import ActionEvent
from streamer.contract.ports import EngineInfo
from streamer.rigs import load_rig
from streamer.triggers.held import MAX_HELD, Held
from streamer.wire.vts import ExpressionSwitch, PluginInfo, VtsClient


@pytest.fixture(autouse=True)
def _config_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "config"
    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(folder))
    return folder


def test_held_values_end_on_time_and_the_table_is_bounded() -> None:
    held = Held()
    held.hold("Joy", 1.0, 10.0, 2.0)
    held.hold("Fun", 0.5, 10.0, 0.0)  # no hold: until replaced
    assert held.due(11.9) == [] and held.values == {"Joy": 1.0, "Fun": 0.5}
    assert held.due(12.0) == ["Joy"] and held.values == {"Fun": 0.5}
    gone = [name for i in range(MAX_HELD + 3) for name in held.hold(f"c{i}", 1.0, 0.0, 1.0)]
    assert len(held) == MAX_HELD and gone[0] == "Fun"


async def test_a_hotkey_action_runs_the_models_hotkey(caplog: pytest.LogCaptureFixture
                                                      ) -> None:
    async with VtsPeer() as peer:
        output = VtsOutput(peer.url, load_rig("vts"), backoff=FAST)
        with caplog.at_level("INFO", logger="adapters.vts"):
            output.send_action(ActionEvent(0.0, "vts_hotkey", "Smile", trigger="early"))
        assert "not connected" in caplog.text and "trigger early" in caplog.text
        await output.start(EngineInfo(fps=60))
        try:
            async with Pump(output):
                await until(lambda: output.client.ready)
                output.send_action(ActionEvent(1.0, "vts_hotkey", "Tears", trigger="cry"))
                output.send_action(ActionEvent(1.0, "vrchat", "Hug"))  # not VTS's: ignored
                await until(lambda: peer.triggered == ["Tears"])
        finally:
            await output.close()


def test_an_expression_action_asks_vts_to_switch_it_on_and_off() -> None:
    client = VtsClient(PluginInfo(), ("FaceAngleX",))
    on, off = ExpressionSwitch("Blush.exp3.json", True), ExpressionSwitch("Blush.exp3.json", False)
    assert not client.switch_expression(on, 0.0), "not ready yet"
    client.phase = type(client.phase).READY
    assert client.switch_expression(on, 0.0)
    assert client.switch_expression(off, 3.0)
    sent = [json.loads(m) for m in client.data_to_send()]
    assert [(m["messageType"], m["data"]) for m in sent] == [
        ("ExpressionActivationRequest", {"expressionFile": "Blush.exp3.json", "active": True,
                                         "fadeTime": 0.0}),
        ("ExpressionActivationRequest", {"expressionFile": "Blush.exp3.json",
                                         "active": False})]


async def test_a_vrchat_action_sets_the_parameter_typed_and_sets_it_back() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        rx.bind(("127.0.0.1", 0))
        rx.setblocking(False)
        out = VrchatOutput("127.0.0.1", rx.getsockname()[1], load_rig("vrchat"))
        await out.start(EngineInfo(fps=60))
        out.send_frame(_frame(0))
        _drain(rx)
        out.send_action(ActionEvent(0.0, "vrchat", "Hug", 1.0, hold=0.5, value_type="bool"))
        set_now = _drain(rx)
        for seq in range(1, 60):
            out.send_frame(_frame(seq))
        later = [m for m in _drain(rx) if m.address.endswith("/Hug")]
        await out.close()
    [on] = set_now
    assert on.address == "/avatar/parameters/Hug" and _tags(on) == ",T"
    [off] = later
    assert _tags(off) == ",F", "set back once its hold ended"


async def test_a_vmc_action_holds_a_clip_of_the_rig() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        rx.bind(("127.0.0.1", 0))
        rx.setblocking(False)
        out = VmcOutput("127.0.0.1", rx.getsockname()[1], load_rig("vrm0"), drive=())
        await out.start(EngineInfo(fps=60))
        out.send_action(ActionEvent(0.0, "vmc", "Joy", 0.7, hold=0.5))
        out.send_action(ActionEvent(0.0, "vmc", "NotAClip", 1.0, hold=0.5))
        joy: list[float] = []
        for seq in range(60):
            out.send_frame(_frame(seq))
            while True:
                try:
                    data = rx.recv(65536)
                except BlockingIOError:
                    break
                joy += [float(m.params[1]) for m in _elements(data)
                        if isinstance(m, OscMessage) and m.address == "/VMC/Ext/Blend/Val"
                        and m.params[0] == "Joy"]
        await out.close()
    assert joy[0] == pytest.approx(0.7) and joy[29] == pytest.approx(0.7)
    assert joy[31:60] == [0.0] * 29, "back to the face's own value after the hold"
