"""Issue 20, done when: ``kansei serve --vts --vmc 127.0.0.1:39539 --chat twitch:CH`` with
the shipped defaults sends no input the streamer's own tracking owns.

A real ``kansei serve`` process reads a recorded Twitch session (the Twitch-dialect replay
server, over TLS) and drives the test VTube Studio peer (whose simulated face tracker shows
what the streamer would see) and ``oscdump`` as the VMC receiver. Chat moves the face; the
head, eyes, lids and mouth opening stay the tracker's on both.
"""

from __future__ import annotations

import asyncio
import os
import shutil
import signal
import socket
import ssl
import sys
from collections.abc import Awaitable, Callable
from pathlib import Path

import pytest
from chatpeers import make_certificate, twitch_chat
from conftest import ROOT
from fixtures.vts_peer import VtsPeer
from fixtures.waiting import until as _until

from streamer.bench.chat_server import ReplayServer
from streamer.pipeline import Pipeline

KANSEI = [sys.executable, "-m", "streamer"]
OSCDUMP = shutil.which("oscdump") or "/usr/bin/oscdump"

#: Every input VTube Studio's face tracker drives (the VTS wiki's parameter table).
VTS_TRACKED = frozenset({
    "FaceAngleX", "FaceAngleY", "FaceAngleZ", "FacePositionX", "FacePositionY",
    "FacePositionZ", "EyeOpenLeft", "EyeOpenRight", "EyeLeftX", "EyeLeftY", "EyeRightX",
    "EyeRightY", "MouthOpen"})
#: The VRM 0.x emotion presets: all that may reach a VMC receiver by default.
VRM0_EMOTIONS = frozenset({"Joy", "Angry", "Sorrow", "Fun", "Surprised"})


def until(condition: Callable[[], bool], timeout: float = 60.0) -> Awaitable[None]:
    return _until(condition, timeout, poll=0.05)


@pytest.fixture(scope="module")
def _space_cached(pipeline: Pipeline) -> None:
    """The default model's space is in KANSEI_CACHE_DIR before a subprocess needs it."""


async def _collect(stream: asyncio.StreamReader, into: list[str]) -> None:
    while line := (await stream.readline()).decode(errors="replace"):
        into.append(line)


@pytest.mark.usefixtures("_space_cached")
async def test_serve_with_shipped_defaults_sends_no_tracking_owned_input(
        tmp_path: Path) -> None:
    cert, key = make_certificate(tmp_path)
    context = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
    context.load_cert_chain(cert, key)
    vmc_port = _free_udp_port()
    dump = await asyncio.create_subprocess_exec(
        OSCDUMP, "-L", str(vmc_port), stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.PIPE)
    assert dump.stdout is not None
    osc: list[str] = []
    dump_reader = asyncio.create_task(_collect(dump.stdout, osc))
    server = ReplayServer(_chat_kept, ssl_context=context)
    lines: list[str] = []
    try:
        async with VtsPeer() as peer, server:
            peer.tracked.update(FaceAngleX=-6.0, EyeOpenLeft=0.8, MouthOpen=0.2,
                                MouthSmile=0.5)
            # The shipped defaults; only where Twitch is (the replay server) is ours.
            config = tmp_path / "serve.toml"
            config.write_text(f'[inputs.chat]\ntwitch_server = "127.0.0.1:{server.port}"\n'
                              f'ca_file = "{cert.as_posix()}"\n', encoding="utf-8")
            proc = await asyncio.create_subprocess_exec(
                *KANSEI, "serve", "--config", str(config), "--ws", "127.0.0.1:0",
                "--vts", peer.url, "--vmc", f"127.0.0.1:{vmc_port}",
                "--chat", "twitch:KanseiTest", cwd=ROOT, stdin=asyncio.subprocess.DEVNULL,
                stderr=asyncio.subprocess.PIPE,
                env={**os.environ, "PYTHONUNBUFFERED": "1",
                     "KANSEI_CONFIG_DIR": str(tmp_path / "config")})
            assert proc.stderr is not None
            reader = asyncio.create_task(_collect(proc.stderr, lines))
            try:
                await until(lambda: any("joined twitch #kanseitest" in line
                                        for line in lines))
                # The chat's smiles reach VTS as offsets on the tracked mouth.
                await until(lambda: peer.value("MouthSmile") > 0.55)
                await asyncio.sleep(2.0)
                proc.send_signal(signal.SIGTERM)
                assert await asyncio.wait_for(proc.wait(), 30) == 0
            finally:
                if proc.returncode is None:
                    proc.kill()
                    await proc.wait()
                await reader
    finally:
        dump.terminate()
        await dump.wait()
        await dump_reader
    said = "".join(lines)
    assert "Traceback" not in said, said
    assert "adding to 5 inputs" in said
    # VTube Studio: everything in "add" mode, nothing tracking owns, the tracker untouched.
    assert peer.sent("set") == set()
    assert peer.sent("add") and not peer.sent("add") & VTS_TRACKED
    assert all(i.mode == "add" for i in peer.injected)
    # VMC: the emotion clips only; no Blink, viseme, LookAt clip or bone.
    parsed = [line.split() for line in osc]
    clips = {p[3].strip('"') for p in parsed if len(p) > 3 and p[1] == "/VMC/Ext/Blend/Val"}
    assert clips and clips <= VRM0_EMOTIONS, clips
    assert not [p for p in parsed if len(p) > 1 and p[1] == "/VMC/Ext/Bone/Pos"]
    joy = [float(p[4]) for p in parsed if len(p) > 4 and p[1] == "/VMC/Ext/Blend/Val"
           and p[3].strip('"') == "Joy"]
    assert max(joy) > 0.1, "chat moved the VMC face too"


def _chat_kept() -> list[str]:
    """The recorded session without its closing CLEARCHAT of the whole channel: that arrives
    in the same read as the lines and takes back every one not yet shown (as it should),
    which would make this test a race between the analysis and the moderator."""
    return [line for line in twitch_chat()
            if not line.rstrip().endswith("CLEARCHAT #kanseitest")]


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
