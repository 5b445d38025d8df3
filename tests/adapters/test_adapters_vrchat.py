"""VRChat OSC out: golden datagrams, the on-change <= 10 Hz + refresh pacing (pure, on frame
time), a mapping file with int/bool/head parameters, and liblo's ``oscdump`` as receiver."""

from __future__ import annotations

import asyncio
import itertools
import shutil
import socket
import struct
from pathlib import Path
from types import MappingProxyType

import pytest
from pythonosc.osc_message import OscMessage

from adapters.vrchat import SPEC, VrchatOutput
from streamer.contract.frame import Frame
from streamer.contract.ports import EngineInfo
from streamer.endpoint import Endpoint
from streamer.errors import ConfigError
from streamer.rigs import load_rig
from streamer.vocab import AU_NAMES, EMOTIONS, GAZE_AXES, HEAD_AXES, VISEMES
from streamer.wire.pacing import ChangePacer, RateGate
from streamer.wire.vrchat import encode_parameter

OSCDUMP = shutil.which("oscdump") or "/usr/bin/oscdump"
FPS = 60


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _frame(seq: int, emotions: dict[str, float] | None = None,
           head: dict[str, float] | None = None) -> Frame:
    def full(names: tuple[str, ...], given: dict[str, float] | None) -> MappingProxyType[
            str, float]:
        values = dict.fromkeys(names, 0.0)
        values.update(given or {})
        return MappingProxyType(values)

    return Frame(seq, seq / FPS, full(AU_NAMES, None), full(EMOTIONS, emotions), 0,
                 full(HEAD_AXES, head), full(GAZE_AXES, None), full(VISEMES, None))


def test_golden_datagrams_for_float_int_and_bool() -> None:
    assert encode_parameter("Kansei/Happiness", 0.5) == (
        b"/avatar/parameters/Kansei/Happiness\x00" + b",f\x00\x00" + struct.pack(">f", 0.5))
    assert encode_parameter("Kansei/Emotion", 4.0, "int") == (
        b"/avatar/parameters/Kansei/Emotion\x00\x00\x00" + b",i\x00\x00" + struct.pack(">i", 4))
    assert encode_parameter("Smiling", 1.0, "bool") == (
        b"/avatar/parameters/Smiling\x00\x00" + b",T\x00\x00")
    assert encode_parameter("Smiling", 0.0, "bool") == (
        b"/avatar/parameters/Smiling\x00\x00" + b",F\x00\x00")


# -- pacing (pure) -------------------------------------------------------------------------

def test_a_parameter_changing_every_frame_goes_out_at_most_10_times_a_second() -> None:
    pacer = ChangePacer(["x"], min_interval=0.1, refresh=3.0)
    sent = [seq / FPS for seq in range(10 * FPS)
            if pacer.due(seq / FPS, {"x": seq / (10 * FPS)})]
    assert 99 <= len(sent) <= 100
    gaps = [b - a for a, b in itertools.pairwise(sent)]
    assert min(gaps) >= 0.1 - 1e-9


def test_an_unchanged_parameter_is_refreshed_and_a_change_goes_out_at_once() -> None:
    pacer = ChangePacer(["x", "y"], min_interval=0.1, refresh=3.0)
    sent: list[tuple[float, str, float]] = []
    for seq in range(8 * FPS):
        t = seq / FPS
        y = 1.0 if t >= 4.5 else 0.0
        sent += [(t, n, v) for n, v in pacer.due(t, {"x": 0.25, "y": y})]
    xs = [t for t, n, _ in sent if n == "x"]
    assert xs == pytest.approx([0.0, 3.0, 6.0])
    ys = [(t, v) for t, n, v in sent if n == "y"]
    assert ys == [(0.0, 0.0), (3.0, 0.0), (4.5, 1.0), (pytest.approx(7.5), 1.0)]


def test_small_changes_wait_for_the_refresh_and_forget_resends_everything() -> None:
    pacer = ChangePacer(["x"], min_interval=0.1, refresh=2.0, epsilon=0.01)
    assert pacer.due(0.0, {"x": 0.5}) == [("x", 0.5)]
    assert pacer.due(0.5, {"x": 0.505}) == []
    assert pacer.due(0.6, {"x": 0.52}) == [("x", 0.52)]
    assert pacer.due(1.0, {"x": 0.521}) == []
    assert pacer.due(2.6, {"x": 0.521}) == [("x", 0.521)]
    pacer.forget()
    assert pacer.due(2.7, {"x": 0.521}) == [("x", 0.521)]


def test_rate_gate_keeps_a_grid_and_does_not_burst_after_a_stall() -> None:
    gate = RateGate(30)
    due = [seq for seq in range(60) if gate.due(seq / 60)]
    assert due == list(range(0, 60, 2))
    assert gate.due(10.0) and not gate.due(10.0 + 1 / 60) and gate.due(10.0 + 2 / 60)
    every = RateGate(30)  # at the frame rate, frames with rounded times all pass
    assert all(every.due(round(seq / 30, 3)) for seq in range(300))
    with pytest.raises(ConfigError):
        RateGate(0)


# -- the output ----------------------------------------------------------------------------

def _tags(message: OscMessage) -> str:
    dgram = bytes(message.dgram)
    start = dgram.index(b",", len(message.address))
    return dgram[start:dgram.index(b"\x00", start)].decode()


def _drain(rx: socket.socket) -> list[OscMessage]:
    out = []
    while True:
        try:
            out.append(OscMessage(rx.recv(2048)))
        except BlockingIOError:
            return out


async def test_default_map_sends_emotions_and_the_dominant_emotion_paced() -> None:
    port = _free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        rx.bind(("127.0.0.1", port))
        rx.setblocking(False)
        out = VrchatOutput("127.0.0.1", port, load_rig("vrchat"))
        await out.start(EngineInfo(fps=FPS))
        for seq in range(2 * FPS):  # two seconds, anger rising then fading
            level = min(1.0, seq / FPS)
            out.send_frame(_frame(seq, {"anger": level, "sadness": 0.2}))
        during = _drain(rx)
        await out.close()
        after = _drain(rx)
    names = [m.address.removeprefix("/avatar/parameters/") for m in during]
    assert names[:7] == list(load_rig("vrchat").names)  # the first frame sends everything
    for name in set(names):
        assert names.count(name) <= 2 * 10 + 1, name  # <= 10 Hz each
    anger = [m.params[0] for m in during if m.address.endswith("Kansei/Anger")]
    assert anger[0] == 0.0 and anger[-1] == pytest.approx(1.0) and len(anger) >= 10
    emotion = [m for m in during if m.address.endswith("Kansei/Emotion")]
    assert [m.params[0] for m in emotion] == [0, 4]
    assert all(_tags(m) == ",i" for m in emotion)
    assert names.count("Kansei/Sadness") == 1  # constant: sent once, not refreshed yet
    rest = {m.address.removeprefix("/avatar/parameters/"): m.params[0] for m in after}
    assert rest["Kansei/Anger"] == 0.0 and rest["Kansei/Emotion"] == 0


async def test_a_mapping_file_with_head_and_bool_parameters(tmp_path: Path) -> None:
    path = tmp_path / "avatar.toml"
    path.write_text("""
[rig]
extends = "vrchat"

[parameters."Kansei/HeadYaw"]
range = [-1.0, 1.0]
inputs = { "head.yaw" = 0.022222 }
comment = "head turn, 1 at 45 deg"

[parameters."Kansei/Happy"]
type = "bool"
inputs = { happiness = 1.0 }
comment = "on above 0.5"
""", encoding="utf-8")
    values = SPEC.settings({"target": Endpoint("127.0.0.1", _free_udp_port()), "map": path})
    out = SPEC.build(values, None)  # type: ignore[arg-type]
    assert isinstance(out, VrchatOutput)
    port = out.port
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        rx.bind(("127.0.0.1", port))
        rx.setblocking(False)
        await out.start(EngineInfo(fps=FPS))
        out.send_frame(_frame(0, {"happiness": 0.8}, {"yaw": 90.0}))
        got = {m.address: m for m in _drain(rx)}
        await out.close()
    yaw = got["/avatar/parameters/Kansei/HeadYaw"]
    assert _tags(yaw) == ",f" and yaw.params == [1.0]
    assert _tags(got["/avatar/parameters/Kansei/Happy"]) == ",T"
    assert got["/avatar/parameters/Kansei/Emotion"].params == [1]


async def test_oscdump_receives_vrchat_parameters() -> None:
    port = _free_udp_port()
    proc = await asyncio.create_subprocess_exec(
        OSCDUMP, "-L", str(port), stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.PIPE)
    out = VrchatOutput("127.0.0.1", port, load_rig("vrchat"))
    await out.start(EngineInfo(fps=FPS))
    lines: list[str] = []
    try:
        assert proc.stdout is not None
        for seq in range(400):  # oscdump prints nothing when ready: refresh until it shows
            out.pacer.forget()
            out.send_frame(_frame(seq, {"happiness": 0.75}))
            try:
                lines.append((await asyncio.wait_for(proc.stdout.readline(), 0.05)).decode())
                break
            except TimeoutError:
                continue
        assert lines, "oscdump printed nothing"
        out.pacer.forget()
        out.send_frame(_frame(seq + 1, {"happiness": 0.75}))  # one whole frame after ready
        while len(lines) < 8:
            lines.append((await asyncio.wait_for(proc.stdout.readline(), 5)).decode())
    finally:
        await out.close()
        proc.terminate()
        await proc.wait()
    # "<time> <address> <types> <args>"
    parsed = {p[1]: p[2:] for p in (line.split() for line in lines)}
    assert parsed["/avatar/parameters/Kansei/Happiness"][0] == "f"
    assert float(parsed["/avatar/parameters/Kansei/Happiness"][1]) == 0.75
    assert parsed["/avatar/parameters/Kansei/Emotion"] == ["i", "1"]


async def test_nobody_listening_is_counted_not_raised() -> None:
    out = VrchatOutput("127.0.0.1", _free_udp_port(), load_rig("vrchat"))
    await out.start(EngineInfo(fps=FPS))
    for seq in range(3 * FPS):
        out.send_frame(_frame(seq, {"fear": (seq % 30) / 30}))
        if seq % 20 == 0:
            await asyncio.sleep(0.001)
    assert out.messages > 7 and out.udp.dropped > 0
    await out.close()
