"""VMC out: golden datagrams, bundle limits, Unity rotations, and real receivers — liblo's
``oscdump`` and the ``vmcp`` package (a VMC Marionette implementation)."""

from __future__ import annotations

import asyncio
import contextlib
import json
import shutil
import socket
import struct
import sys
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pytest
from conftest import ROOT
from pythonosc import osc_bundle_builder, osc_message_builder
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage
from scipy.spatial.transform import Rotation

from adapters.vmc import (
    DRIVE_PARTS,
    SHAPE_RIGS,
    SPEC,
    VmcOutput,
    driven_shapes,
    load_shapes,
    shapes_spec,
)
from streamer.contract.frame import Frame
from streamer.contract.ports import EngineInfo
from streamer.endpoint import Endpoint
from streamer.errors import ConfigError
from streamer.rigs import load_rig
from streamer.rigs.mapping import parse_rig
from streamer.vocab import AU_NAMES, EMOTIONS, GAZE_AXES, HEAD_AXES, VISEMES
from streamer.wire import vmc

OSCDUMP = shutil.which("oscdump") or "/usr/bin/oscdump"
RECEIVER = ROOT / "tests" / "fixtures" / "vmcp_receiver.py"


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _frame(seq: int = 0, *, emotions: dict[str, float] | None = None,
           au: dict[str, float] | None = None, head: dict[str, float] | None = None,
           gaze: dict[str, float] | None = None, visemes: dict[str, float] | None = None,
           fps: float = 60.0) -> Frame:
    def full(names: tuple[str, ...], given: dict[str, float] | None) -> MappingProxyType[
            str, float]:
        values = dict.fromkeys(names, 0.0)
        values.update(given or {})
        return MappingProxyType(values)

    return Frame(seq, seq / fps, full(AU_NAMES, au), full(EMOTIONS, emotions), 1,
                 full(HEAD_AXES, head), full(GAZE_AXES, gaze), full(VISEMES, visemes))


def _elements(bundle: bytes) -> list[OscMessage]:
    parsed = OscBundle(bundle)
    return [m for m in parsed]  # type: ignore[misc]


# -- wire format ---------------------------------------------------------------------------

def test_golden_datagram_of_a_small_frame() -> None:
    """The exact bytes of one frame (one shape, the head bone), spelled out by hand from OSC
    1.0 so the encoder cannot drift from the spec unnoticed."""
    encoder = vmc.VmcEncoder(["Joy"], ["Head"])
    bundles = encoder.encode(0.5, {"Joy": 0.25}, {"yaw": 0.0, "pitch": 0.0, "roll": 0.0}, {})
    ok = b"/VMC/Ext/OK\x00" + b",i\x00\x00" + struct.pack(">i", 1)
    t = b"/VMC/Ext/T\x00\x00" + b",f\x00\x00" + struct.pack(">f", 0.5)
    bone = (b"/VMC/Ext/Bone/Pos\x00\x00\x00" + b",sfffffff\x00\x00\x00" + b"Head\x00\x00\x00\x00"
            + struct.pack(">7f", 0.0, 0.08, 0.0, 0.0, 0.0, 0.0, 1.0))
    val = (b"/VMC/Ext/Blend/Val\x00\x00" + b",sf\x00" + b"Joy\x00" + struct.pack(">f", 0.25))
    apply = b"/VMC/Ext/Blend/Apply\x00\x00\x00\x00" + b",\x00\x00\x00"
    body = b"".join(struct.pack(">i", len(m)) + m for m in (ok, t, bone, val, apply))
    assert bundles == [b"#bundle\x00" + b"\x00" * 7 + b"\x01" + body]


def test_every_template_equals_what_python_osc_builds() -> None:
    rig = load_rig("arkit")
    encoder = vmc.VmcEncoder(rig.names)
    frame = _frame(emotions={"happiness": 0.7}, au={"AU12": 0.6, "AU45": 0.3},
                   head={"yaw": 12.0, "pitch": -5.0, "roll": 3.0}, gaze={"yaw": -8.0})
    values = rig.evaluate(frame)
    messages = encoder.messages(1.25, values, frame.head, frame.gaze)
    F = osc_message_builder.OscMessageBuilder.ARG_TYPE_FLOAT

    def built(address: str, *args: Any) -> bytes:
        b = osc_message_builder.OscMessageBuilder(address)
        for a in args:
            b.add_arg(a, F) if isinstance(a, float) else b.add_arg(a)
        return bytes(b.build().dgram)

    expected = [built("/VMC/Ext/OK", 1), built("/VMC/Ext/T", 1.25)]
    for bone in vmc.BONES:
        angles = frame.head if bone == "Head" else {**frame.gaze, "roll": 0.0}
        q = vmc.unity_quaternion(angles["yaw"], angles["pitch"], angles["roll"])
        expected.append(built("/VMC/Ext/Bone/Pos", bone,
                              *[float(x) for x in (*vmc.REST_POSITIONS[bone], *q)]))
    expected += [built("/VMC/Ext/Blend/Val", name, float(values[name])) for name in rig.names]
    expected.append(built("/VMC/Ext/Blend/Apply"))
    assert messages == expected


def test_a_perfect_sync_frame_fits_bundles_of_1500_bytes_with_apply_last() -> None:
    rig = load_rig("arkit")
    encoder = vmc.VmcEncoder(rig.names)
    bundles = encoder.encode(3.0, rig.evaluate(_frame()), {}, {})
    assert len(bundles) >= 2  # 52 shapes + bones do not fit one datagram
    assert all(len(b) <= vmc.MAX_BUNDLE_BYTES for b in bundles)
    addresses = [[m.address for m in _elements(b)] for b in bundles]
    flat = [a for group in addresses for a in group]
    assert flat[:2] == ["/VMC/Ext/OK", "/VMC/Ext/T"]
    assert flat.count("/VMC/Ext/Blend/Val") == 52
    assert flat[-1] == "/VMC/Ext/Blend/Apply" and flat.count("/VMC/Ext/Blend/Apply") == 1
    assert addresses[-1][-1] == "/VMC/Ext/Blend/Apply"
    small = vmc.VmcEncoder(rig.names, max_bytes=400).encode(3.0, {}, {}, {})
    assert all(len(b) <= 400 for b in small) and len(small) > len(bundles)


@pytest.mark.parametrize(("yaw", "pitch", "roll"), [
    (0, 0, 0), (30, 0, 0), (0, 20, 0), (0, 0, 15), (25, -10, 8), (-40, 15, -20)])
def test_head_angles_become_unity_quaternions(yaw: float, pitch: float, roll: float) -> None:
    q = vmc.unity_quaternion(yaw, pitch, roll)
    # Unity's Euler(x, y, z) applies z, then x, then y: intrinsic Y-X-Z.
    expected = Rotation.from_euler("YXZ", [-yaw, -pitch, roll], degrees=True).as_quat()
    if np.dot(q, expected) < 0:
        expected = -expected
    assert np.allclose(q, expected, atol=1e-9)


def test_rotation_signs_follow_the_avatar() -> None:
    """In Unity the avatar faces +Z with +X on its right: turning to its left swings the
    nose towards -X, looking up lifts it towards +Y, tilting left drops the top of the head
    towards -X."""
    forward, up = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])

    def rotate(q: tuple[float, float, float, float], v: np.ndarray) -> np.ndarray:
        return Rotation.from_quat(q).apply(v)

    assert rotate(vmc.unity_quaternion(30, 0, 0), forward)[0] < -0.4
    assert rotate(vmc.unity_quaternion(0, 20, 0), forward)[1] > 0.3
    assert rotate(vmc.unity_quaternion(0, 0, 15), up)[0] < -0.2


def test_drive_option() -> None:
    check = SPEC.section.option("drive").check
    assert check("head,eyes", "--vmc-drive") == ("head", "eyes")
    assert check("none", "--vmc-drive") == ()
    assert check(["blink"], "outputs.vmc.drive") == ("blink",)
    with pytest.raises(ConfigError, match="--vmc-drive must be one of blink, mouth, head, "
                                          "eyes, not 'tail'"):
        check("head,tail", "--vmc-drive")
    with pytest.raises(ConfigError, match="not 'none'"):
        check("none,head", "--vmc-drive")


#: The clips and shapes a receiver's own tracking drives, per shipped rig.
TRACKED = {
    "vrm0": {"Blink", "A", "I", "U", "E", "O", "LookUp", "LookDown", "LookLeft", "LookRight"},
    "vrm1": {"blink", "aa", "ih", "ou", "ee", "oh", "lookUp", "lookDown", "lookLeft",
             "lookRight"},
    "arkit": {"EyeBlinkLeft", "EyeBlinkRight", "JawOpen"} | {
        f"EyeLook{d}{s}" for d in ("Down", "In", "Out", "Up") for s in ("Left", "Right")},
}


@pytest.mark.parametrize("name", SHAPE_RIGS)
def test_by_default_only_the_expression_clips_go_out(name: str) -> None:
    rig = load_rig(name)
    assert set(driven_shapes(rig)) == set(rig.names) - TRACKED[name]
    assert set(driven_shapes(rig, DRIVE_PARTS)) == set(rig.names)
    out = VmcOutput("127.0.0.1", 39539, rig)
    assert out.encoder.bones == ()


def test_drive_parts_bring_back_their_clips_and_bones() -> None:
    rig = load_rig("vrm0")
    assert set(driven_shapes(rig, ("blink",))) - set(driven_shapes(rig)) == {"Blink"}
    assert set(driven_shapes(rig, ("mouth",))) - set(driven_shapes(rig)) == set("AIUEO")
    assert VmcOutput("127.0.0.1", 39539, rig, drive=("head",)).encoder.bones == ("Head",)
    assert VmcOutput("127.0.0.1", 39539, rig, drive=("eyes",)).encoder.bones == (
        "LeftEye", "RightEye")
    # A file of one's own naming tracked clips afresh inherits their tags; its drive applies.
    mine = parse_rig({"rig": {"drive": ["blink"]}, "parameters": {
        "Joy": {"inputs": {"happiness": 1.0}}, "Blink": {"inputs": {"AU45": 1.0}},
        "A": {"inputs": {"viseme.A": 1.0}}}}, "mine.toml")
    assert driven_shapes(mine) == ("Joy", "Blink")


def test_build_loads_the_rig_and_refuses_a_bad_mapping_file(tmp_path: Path) -> None:
    values = SPEC.settings({"target": Endpoint("127.0.0.1", 39539)})
    out = SPEC.build(values, None)  # type: ignore[arg-type]
    assert isinstance(out, VmcOutput) and out.rig.name == "vrm0"
    bad = tmp_path / "model.toml"
    bad.write_text("[parameters.Joy]\ninputs = { glee = 1.0 }\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="unknown input 'glee'"):
        SPEC.build({**values, "shapes": bad}, None)  # type: ignore[arg-type]


def test_vmc_takes_blendshape_rigs_only(tmp_path: Path) -> None:
    """VMC values are blendshape weights 0..1: the VTS and VRChat rigs (FaceAngleX -30..30,
    an emotion index 0..6) and files with wider ranges are refused in one line."""
    for name in SHAPE_RIGS:
        rig = load_shapes(shapes_spec(name, "--vmc-shapes"))
        assert all(0.0 <= p.minimum < p.maximum <= 1.0 for p in rig.parameters), name
    for other in ("vts", "vrchat", "vrm2"):
        with pytest.raises(ConfigError, match="must be vrm0, vrm1, arkit or a rig file"):
            shapes_spec(other, "--vmc-shapes")
    wide = tmp_path / "wide.toml"
    wide.write_text('[rig]\nextends = "vts"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"'FaceAngleX' ranges over \[-30, 30\], but VMC"):
        load_shapes(shapes_spec(str(wide), "--vmc-shapes"))
    narrow = tmp_path / "narrow.toml"
    narrow.write_text('[rig]\nextends = "vrm0"\n[parameters.Joy]\nrange = [0.0, 0.7]\n',
                      encoding="utf-8")
    assert load_shapes(narrow).parameter("Joy").maximum == 0.7
    dominant = tmp_path / "dominant.toml"  # an int 0..2 is not a blendshape weight either
    dominant.write_text('[parameters.Mood]\nkind = "dominant"\n'
                        'inputs = { happiness = 1.0, sadness = 1.0 }\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="'Mood' ranges over \\[0, 2\\]"):
        SPEC.build({**SPEC.settings({"target": Endpoint("127.0.0.1", 39539)}),
                    "shapes": dominant}, None)  # type: ignore[arg-type]


# -- real peers ----------------------------------------------------------------------------

async def _read_lines(stream: asyncio.StreamReader, count: int, timeout: float) -> list[str]:
    lines: list[str] = []
    while len(lines) < count:
        line = await asyncio.wait_for(stream.readline(), timeout)
        if not line:
            break
        lines.append(line.decode())
    return lines


async def test_oscdump_receives_vmc_bundles() -> None:
    port = _free_udp_port()
    proc = await asyncio.create_subprocess_exec(
        OSCDUMP, "-L", str(port), stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.PIPE)
    out = VmcOutput("127.0.0.1", port, load_rig("vrm0"), drive=DRIVE_PARTS)
    await out.start(EngineInfo(fps=60))
    lines: list[str] = []
    try:
        assert proc.stdout is not None
        frame = _frame(emotions={"happiness": 0.8}, au={"AU45": 1.0}, head={"yaw": 10.0},
                       visemes={"A": 0.5})
        # oscdump prints nothing when ready: send until the first message shows up.
        for seq in range(100):
            out.send_frame(_frame(seq, emotions={"happiness": 0.8}, au={"AU45": 1.0},
                                  head={"yaw": 10.0}, visemes={"A": 0.5}))
            try:
                lines.append((await asyncio.wait_for(proc.stdout.readline(), 0.1)).decode())
                break
            except TimeoutError:
                continue
        assert lines, "oscdump printed nothing"
        per_frame = 2 + len(vmc.BONES) + len(out.rig.names) + 1
        for more in range(3):
            out.send_frame(_frame(seq + 1 + more, emotions={"happiness": 0.8}, au={"AU45": 1.0},
                                  head={"yaw": 10.0}, visemes={"A": 0.5}))
        lines += await _read_lines(proc.stdout, 2 * per_frame, 5)
    finally:
        await out.close()
        proc.terminate()
        await proc.wait()
    parsed = [line.split() for line in lines]  # "<timetag> <address> <types> <args...>"
    start = next(i for i, p in enumerate(parsed) if p[1] == "/VMC/Ext/OK")
    one = parsed[start:start + per_frame]
    assert [p[1] for p in one[:2]] == ["/VMC/Ext/OK", "/VMC/Ext/T"]
    assert one[0][2:] == ["i", "1"]
    # oscdump prints strings quoted
    bones = {p[3].strip('"'): [float(x) for x in p[4:]] for p in one
             if p[1] == "/VMC/Ext/Bone/Pos"}
    assert set(bones) == set(vmc.BONES) and all(p[2] == "sfffffff" for p in one[2:5])
    assert bones["Head"][3:] == pytest.approx(list(vmc.unity_quaternion(10, 0, 0)), abs=1e-6)
    shapes = {p[3].strip('"'): float(p[4]) for p in one if p[1] == "/VMC/Ext/Blend/Val"}
    assert list(shapes) == list(out.rig.names)
    assert shapes["Joy"] == pytest.approx(frame.emotions["happiness"])
    assert shapes["Blink"] == 1.0 and shapes["A"] == pytest.approx(0.5)
    assert one[-1][1] == "/VMC/Ext/Blend/Apply"


async def test_vmcp_marionette_parses_our_stream() -> None:
    port = _free_udp_port()
    proc = await asyncio.create_subprocess_exec(
        sys.executable, str(RECEIVER), str(port), "3", "20",
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE)
    assert proc.stdout is not None
    ready = await asyncio.wait_for(proc.stdout.readline(), 30)
    assert ready.strip() == b"ready", (ready, await proc.stderr.read() if proc.stderr else b"")
    out = VmcOutput("127.0.0.1", port, load_rig("arkit"), drive=("head", "eyes"))
    await out.start(EngineInfo(fps=30))
    try:
        for seq in range(200):
            out.send_frame(_frame(seq, fps=30, au={"AU12": 0.9}, head={"pitch": 12.0},
                                  gaze={"yaw": 15.0}))
            await asyncio.sleep(1 / 30)
            if proc.returncode is not None:
                break
        stdout, stderr = await asyncio.wait_for(proc.communicate(), 30)
    finally:
        await out.close()
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    assert proc.returncode == 0, stderr.decode()
    events = [json.loads(line) for line in stdout.decode().splitlines()]
    kinds = [e["type"] for e in events]
    assert kinds.count("apply") == 3
    assert {"state", "time", "bone", "blend"} <= set(kinds)
    assert all(e["loaded"] == 1 for e in events if e["type"] == "state")
    blends = {e["key"]: e["value"] for e in events if e["type"] == "blend"}
    assert set(blends) == set(out.rig.names) - {"EyeBlinkLeft", "EyeBlinkRight", "JawOpen"}
    assert blends["MouthSmileLeft"] == pytest.approx(0.9, abs=1e-6)
    assert blends["EyeLookOutLeft"] == pytest.approx(0.5, abs=1e-4)
    head = next(e for e in events if e["type"] == "bone" and e["joint"] == "Head")
    assert head["rotation"] == pytest.approx(list(vmc.unity_quaternion(0, 12, 0)), abs=1e-6)
    # Every Apply follows the shapes of its frame: the last frame's 49 values precede it.
    last_apply = len(kinds) - 1 - kinds[::-1].index("apply")
    assert kinds[last_apply - 49:last_apply] == ["blend"] * 49


async def _oscdump_frames(out: VmcOutput, frames: int) -> list[list[str]]:
    """What oscdump prints for ``frames`` frames of a smiling, blinking, talking, turning
    face: ``[address, types, args...]`` per message."""
    port = out.port
    proc = await asyncio.create_subprocess_exec(
        OSCDUMP, "-L", str(port), stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.PIPE)
    assert proc.stdout is not None
    await out.start(EngineInfo(fps=60))
    lines: list[str] = []
    try:
        for seq in range(400):  # oscdump says nothing when ready: send until it prints
            out.send_frame(_frame(seq, emotions={"happiness": 0.8}, au={"AU45": 1.0},
                                  head={"yaw": 10.0}, gaze={"yaw": 12.0},
                                  visemes={"A": 0.5}))
            with contextlib.suppress(TimeoutError):
                lines.append((await asyncio.wait_for(proc.stdout.readline(), 0.05)).decode())
                break
        assert lines, "oscdump printed nothing"
        per_frame = 2 + len(out.encoder.bones) + len(out.shapes) + 1
        for more in range(frames + 1):
            out.send_frame(_frame(400 + more, emotions={"happiness": 0.8}, au={"AU45": 1.0},
                                  head={"yaw": 10.0}, gaze={"yaw": 12.0}, visemes={"A": 0.5}))
        lines += await _read_lines(proc.stdout, frames * per_frame, 5)
    finally:
        await out.close()
        proc.terminate()
        await proc.wait()
    return [line.split()[1:] for line in lines]


@pytest.mark.parametrize(("shapes", "drive", "clips", "bones"), [
    ("vrm0", None, {"Joy", "Angry", "Sorrow", "Surprised"}, set()),
    ("vrm0", ("blink", "mouth"), {"Joy", "Angry", "Sorrow", "Surprised", "Blink", "A", "I",
                                  "U", "E", "O"}, set()),
    ("vrm0", ("head", "eyes"), {"Joy", "Angry", "Sorrow", "Surprised", "LookUp", "LookDown",
                                "LookLeft", "LookRight"}, {"Head", "LeftEye", "RightEye"}),
    ("vrm1", None, {"happy", "angry", "sad", "surprised"}, set()),
])
async def test_oscdump_sees_only_the_emotion_clips_unless_a_part_is_driven(
        shapes: str, drive: tuple[str, ...] | None, clips: set[str], bones: set[str]) -> None:
    out = VmcOutput("127.0.0.1", _free_udp_port(), load_rig(shapes), drive=drive)
    parsed = await _oscdump_frames(out, 3)
    seen = {p[2].strip('"') for p in parsed if p[0] == "/VMC/Ext/Blend/Val"}
    assert seen == clips
    assert {p[2].strip('"') for p in parsed if p[0] == "/VMC/Ext/Bone/Pos"} == bones
    if drive is None:  # the blink (AU45 1.0) and the "A" of the frames stayed home
        assert not any(name in seen for name in ("Blink", "A", "blink", "aa"))


@pytest.mark.parametrize(("drive", "bones"), [(None, set()), (("head",), {"Head"})])
async def test_vmcp_marionette_gets_no_tracking_owned_shape_or_bone_by_default(
        drive: tuple[str, ...] | None, bones: set[str]) -> None:
    port = _free_udp_port()
    proc = await asyncio.create_subprocess_exec(
        sys.executable, str(RECEIVER), str(port), "3", "20",
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE)
    assert proc.stdout is not None
    ready = await asyncio.wait_for(proc.stdout.readline(), 30)
    assert ready.strip() == b"ready", (ready, await proc.stderr.read() if proc.stderr else b"")
    out = VmcOutput("127.0.0.1", port, load_rig("arkit"), drive=drive)
    await out.start(EngineInfo(fps=30))
    try:
        for seq in range(200):
            out.send_frame(_frame(seq, fps=30, au={"AU12": 0.9, "AU45": 1.0, "AU26": 0.8},
                                  head={"pitch": 12.0}, gaze={"yaw": 15.0}))
            await asyncio.sleep(1 / 30)
            if proc.returncode is not None:
                break
        stdout, stderr = await asyncio.wait_for(proc.communicate(), 30)
    finally:
        await out.close()
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    assert proc.returncode == 0, stderr.decode()
    events = [json.loads(line) for line in stdout.decode().splitlines()]
    blends = {e["key"]: e["value"] for e in events if e["type"] == "blend"}
    assert not TRACKED["arkit"] & set(blends)
    assert blends["MouthSmileLeft"] == pytest.approx(0.9, abs=1e-6)  # the smile goes out
    assert {e["joint"] for e in events if e["type"] == "bone"} == bones


async def test_a_vanished_receiver_never_stalls_or_raises() -> None:
    port = _free_udp_port()  # nobody listens: ICMP port unreachable comes back
    out = VmcOutput("127.0.0.1", port, load_rig("arkit"))
    await out.start(EngineInfo(fps=60))
    for seq in range(120):
        out.send_frame(_frame(seq))
        if seq % 10 == 0:
            await asyncio.sleep(0.001)  # let the ICMP errors arrive
    assert out.frames == 120
    assert out.udp.dropped > 0 and out.udp.sent + out.udp.dropped == 120 * 2
    await out.close()


async def test_vmc_rate_sends_every_other_frame_and_close_leaves_the_avatar_at_rest() -> None:
    port = _free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        rx.bind(("127.0.0.1", port))
        rx.setblocking(False)
        rig = parse_rig({"parameters": {"Joy": {"inputs": {"happiness": 1.0}}}}, "test")
        out = VmcOutput("127.0.0.1", port, rig, rate=30)
        await out.start(EngineInfo(fps=60))
        for seq in range(60):
            out.send_frame(_frame(seq, emotions={"happiness": 0.9}))
        await out.close()
        datagrams = []
        while True:
            try:
                datagrams.append(rx.recv(2048))
            except BlockingIOError:
                break
    assert out.frames == 30
    assert len(datagrams) == 31  # one bundle a frame, then the rest frame
    last = {m.address: list(m.params) for m in _elements(datagrams[-1])}
    assert last["/VMC/Ext/Blend/Val"] == ["Joy", 0.0]
    assert _elements(datagrams[0])[2].params == ["Joy", pytest.approx(0.9)]


def test_bundle_builder_agrees_on_the_header() -> None:
    header = bytes(osc_bundle_builder.OscBundleBuilder(
        osc_bundle_builder.IMMEDIATELY).build().dgram)
    assert vmc.pack_bundles([b"x" * 8]) == [header + struct.pack(">i", 8) + b"x" * 8]
