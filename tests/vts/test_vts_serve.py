"""VTube Studio in real ``kansei serve`` / ``kansei replay`` processes, against the test peer:
together with VMC, VRChat and the viewer; a denied or absent VTS leaves the others alone;
a replay feeds it; its config-file section."""

from __future__ import annotations

import asyncio
import json
import os
import re
import signal
import socket
import sys
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from pathlib import Path

import pytest
from conftest import ROOT
from fixtures.vts_peer import VtsPeer
from fixtures.waiting import until as _until
from websockets.asyncio.client import connect

from adapters.registry import for_command
from streamer.contract.frame import Frame
from streamer.contract.ports import EngineInfo
from streamer.engine.settings import load_settings
from streamer.errors import ConfigError
from streamer.pipeline import Pipeline
from streamer.vocab import AU_NAMES, EMOTIONS
from streamer.wire import recording

KANSEI = [sys.executable, "-m", "streamer"]


def until(condition: Callable[[], bool], timeout: float = 20.0) -> Awaitable[None]:
    return _until(condition, timeout, poll=0.02)


@pytest.fixture(scope="module")
def _space_cached(pipeline: Pipeline) -> None:
    """The default model's space is in KANSEI_CACHE_DIR before a subprocess needs it."""


class UdpSink(asyncio.DatagramProtocol):
    """Counts the datagrams an output sends (VMC, VRChat) while VTS is busy or gone."""

    def __init__(self) -> None:
        self.count = 0

    def datagram_received(self, data: bytes, addr: object) -> None:
        self.count += 1


@asynccontextmanager
async def udp_sink() -> AsyncIterator[tuple[UdpSink, int]]:
    loop = asyncio.get_running_loop()
    transport, sink = await loop.create_datagram_endpoint(UdpSink, local_addr=("127.0.0.1", 0))
    try:
        yield sink, transport.get_extra_info("sockname")[1]
    finally:
        transport.close()


class Serve:
    def __init__(self, proc: asyncio.subprocess.Process) -> None:
        self.proc = proc
        self.said: dict[str, str] = {}
        self.lines: list[str] = []

    async def read_lines(self) -> None:
        assert self.proc.stderr is not None
        while line := (await self.proc.stderr.readline()).decode():
            self.lines.append(line)
            if line.startswith("kansei: "):
                key, _, rest = line.removeprefix("kansei: ").partition(": ")
                self.said.setdefault(key, rest.strip())

    @property
    def ws_url(self) -> str:
        match = re.match(r"(ws://\S+/ws)", self.said["listening"])
        assert match
        return match.group(1)


@asynccontextmanager
async def serve(config_dir: Path, *args: str, command: str = "serve") -> AsyncIterator[Serve]:
    extra = ["--ws", "127.0.0.1:0"] if command == "serve" else []
    proc = await asyncio.create_subprocess_exec(
        *KANSEI, command, *extra, *args, cwd=ROOT, stdin=asyncio.subprocess.DEVNULL,
        stderr=asyncio.subprocess.PIPE,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "KANSEI_CONFIG_DIR": str(config_dir)})
    run = Serve(proc)
    reader = asyncio.create_task(run.read_lines())
    try:
        if command == "serve":
            # Every start-up line: outputs in registry order, the viewer's among them; and
            # the meaning model, loaded after listening.
            await until(lambda: ({"listening", "vts out"} <= set(run.said)
                                 and any(k.startswith("meaning model ready") for k in run.said))
                        or proc.returncode is not None, timeout=120)
            assert proc.returncode is None, "".join(run.lines)
        yield run
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
        await reader


async def frames_for(ws_url: str, seconds: float, text: str | None = None) -> int:
    count = 0
    async with connect(ws_url) as ws:
        await ws.recv()  # hello
        if text is not None:
            await ws.send(json.dumps({"type": "text", "text": text}))
        loop = asyncio.get_running_loop()
        end = loop.time() + seconds
        while loop.time() < end:
            try:
                message = json.loads(await asyncio.wait_for(ws.recv(), end - loop.time()))
            except TimeoutError:
                break
            count += message["type"] == "frame"
    return count


@pytest.mark.usefixtures("_space_cached")
async def test_serve_drives_vts_vmc_and_vrchat_with_the_viewer(tmp_path: Path) -> None:
    async with VtsPeer() as peer, udp_sink() as (vmc, vmc_port), \
            udp_sink() as (vrchat, vrchat_port), serve(tmp_path, "--fps", "30", "--vts", peer.url,
                     "--vmc", f"127.0.0.1:{vmc_port}",
                     "--vrchat", f"127.0.0.1:{vrchat_port}") as run:
        assert run.said["vts out"].startswith(f"{peer.url} (VTube Studio plugin "
                                              "'Kansei Face': vts, adding to 5 tracked "
                                              "inputs")
        assert "click Allow" in run.said["vts out"]
        assert "vmc out" in run.said and "vrchat out" in run.said
        await until(lambda: any("adding to 5 inputs" in line for line in run.lines))
        smile_before = peer.value("MouthSmile")
        frames = await frames_for(run.ws_url, 2.0, "so happy and delighted")
        assert peer.value("MouthSmile") > smile_before + 0.1
        assert frames >= 45, "the viewer keeps its 30 fps beside three avatar outputs"
        assert vmc.count >= 45 and vrchat.count >= 5
        injects = peer.injects()
        run.proc.send_signal(signal.SIGTERM)
        assert await asyncio.wait_for(run.proc.wait(), 15) == 0
    window = [t for t in injects if t >= injects[-1] - 2.0]
    assert len(window) >= 45  # every frame at 30 fps, give or take a loaded machine
    assert (tmp_path / "vts-token.secret").is_file()
    token = (tmp_path / "vts-token.secret").read_text().strip()
    assert token not in "".join(run.lines)
    assert peer.sent("set") == set()  # the streamer's tracking keeps head, eyes and mouth


@pytest.mark.usefixtures("_space_cached")
async def test_denied_vts_is_one_line_and_the_other_outputs_go_on(tmp_path: Path) -> None:
    async with VtsPeer(decision="deny") as peer, udp_sink() as (vmc, vmc_port):
        async with serve(tmp_path, "--fps", "30", "--vts", peer.url,
                         "--vmc", f"127.0.0.1:{vmc_port}") as run:
            await until(lambda: any("access denied" in line for line in run.lines))
            before = vmc.count
            frames = await frames_for(run.ws_url, 1.5)
            assert frames >= 30 and vmc.count >= before + 30
            run.proc.send_signal(signal.SIGTERM)
            assert await asyncio.wait_for(run.proc.wait(), 15) == 0
        assert peer.token_requests == 1 and len(peer.sessions) == 1
    assert sum("access denied" in line for line in run.lines) == 1
    assert "Traceback" not in "".join(run.lines)


@pytest.mark.usefixtures("_space_cached")
async def test_vts_not_running_never_holds_up_serve(tmp_path: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    async with serve(tmp_path, "--fps", "30", "--vts", f"127.0.0.1:{port}") as run:
        assert run.said["vts out"].startswith(f"ws://127.0.0.1:{port} ")
        assert await frames_for(run.ws_url, 1.5) >= 30
        assert any("not reachable" in line for line in run.lines)
        # VTS starts after all: it is found without restarting serve.
        async with VtsPeer(port=port) as peer:
            await until(lambda: len(peer.injects()) >= 5)
        run.proc.send_signal(signal.SIGTERM)
        assert await asyncio.wait_for(run.proc.wait(), 15) == 0


def _recording(path: Path, seconds: float = 3.0, fps: int = 30) -> None:
    info = EngineInfo(fps=fps)
    lines = [recording.encode_header(info)]
    for seq in range(int(seconds * fps)):
        au = dict.fromkeys(AU_NAMES, 0.0) | {"AU12": 0.9}
        emotions = dict.fromkeys(EMOTIONS, 0.0) | {"happiness": 0.9}
        lines.append(recording.encode_frame(Frame(seq, seq / fps, au, emotions), info))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


async def test_replay_feeds_vts(tmp_path: Path) -> None:
    rec = tmp_path / "smile.jsonl"
    _recording(rec)
    async with VtsPeer() as peer:
        async with serve(tmp_path, str(rec), "--vts", peer.url, command="replay") as run:
            assert await asyncio.wait_for(run.proc.wait(), 60) == 0
        assert len(peer.injects()) >= 30
        last = peer.sessions[0].requests[-1]
        values = {v["id"]: v["value"] for v in last["data"]["parameterValues"]}
        # AU12 0.9 smiles on the default map: 0.45 above the tracked mouth's rest.
        assert last["data"]["mode"] == "add" and values["MouthSmile"] > 0.4
    assert any("vts out" in line for line in run.lines)


def test_config_file_section(tmp_path: Path) -> None:
    (tmp_path / "rigs").mkdir()
    (tmp_path / "rigs" / "model.toml").write_text('[rig]\nextends = "vts"\n',
                                                  encoding="utf-8")
    config = tmp_path / "serve.toml"
    config.write_text("""
[outputs.vts]
url = "127.0.0.1:8002"
rate = 30
map = "rigs/model.toml"
developer = "Some Streamer"
face_found = false
drive = ["head", "mouth"]
""", encoding="utf-8")
    settings = load_settings(config, None, for_command("serve"), "serve")
    vts = settings.adapters["vts"]
    assert vts["drive"] == ("head", "mouth")
    assert vts["url"] == "ws://127.0.0.1:8002"
    assert vts["rate"] == 30 and vts["face_found"] is False
    assert vts["map"] == tmp_path / "rigs" / "model.toml"
    assert vts["developer"] == "Some Streamer"
    short = tmp_path / "short.toml"
    short.write_text('[outputs]\nvts = "ws://127.0.0.1:8001"\n', encoding="utf-8")
    defaults = load_settings(short, None, for_command("serve"), "serve").adapters["vts"]
    assert defaults["map"] == "vts" and defaults["drive"] is None  # the mapping file's: none
    bad = tmp_path / "bad.toml"
    bad.write_text('[outputs.vts]\nurl = "ws://127.0.0.1:8001"\ndeveloper = "ab"\n',
                   encoding="utf-8")
    with pytest.raises(ConfigError, match="3-32 characters"):
        load_settings(bad, None, for_command("serve"), "serve")


async def test_a_bad_custom_parameter_name_is_one_line_at_start(tmp_path: Path) -> None:
    rig = tmp_path / "model.toml"
    rig.write_text('[rig]\nextends = "vts"\n[parameters."Kansei Joy"]\ncustom = true\n'
                   'inputs = { happiness = 1.0 }\n', encoding="utf-8")
    proc = await asyncio.create_subprocess_exec(
        *KANSEI, "serve", "--ws", "127.0.0.1:0", "--vts", "--vts-map", str(rig), cwd=ROOT,
        stdin=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.PIPE,
        env={**os.environ, "KANSEI_CONFIG_DIR": str(tmp_path)})
    _, err = await asyncio.wait_for(proc.communicate(), 120)
    assert proc.returncode == 1
    assert err.decode().strip().splitlines()[-1] == (
        "kansei: error: VTube Studio custom parameter 'Kansei Joy': a name is 4-32 letters "
        "or digits (no spaces or symbols)")
