"""The avatar outputs in real ``kansei serve`` / ``kansei replay`` processes: VMC and VRChat
together with the viewer's WebSocket, each received by liblo's ``oscdump``; config-file
sections; a bad mapping file is one line at start; a replay feeds the same outputs."""

from __future__ import annotations

import asyncio
import json
import os
import re
import shutil
import signal
import socket
from pathlib import Path

import pytest
from conftest import ROOT
from fixtures.serve_process import KANSEI, start_serve
from pythonosc.osc_bundle import OscBundle
from websockets.asyncio.client import connect

from adapters.registry import for_command
from streamer.cli import main
from streamer.contract.frame import Frame
from streamer.contract.ports import EngineInfo
from streamer.engine.settings import load_settings
from streamer.pipeline import Pipeline
from streamer.rigs import load_rig
from streamer.vocab import AU_NAMES, EMOTIONS
from streamer.wire import recording

OSCDUMP = shutil.which("oscdump") or "/usr/bin/oscdump"
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}


@pytest.fixture(scope="module")
def _space_cached(pipeline: Pipeline) -> None:
    """The default model's space is in KANSEI_CACHE_DIR before a subprocess needs it."""


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Dump:
    """An ``oscdump`` process and the lines it printed, read in the background."""

    def __init__(self, proc: asyncio.subprocess.Process) -> None:
        self.proc = proc
        self.lines: list[list[str]] = []
        assert proc.stdout is not None
        self._task = asyncio.create_task(self._read(proc.stdout))

    @classmethod
    async def start(cls, port: int) -> Dump:
        proc = await asyncio.create_subprocess_exec(
            OSCDUMP, "-L", str(port), stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.DEVNULL)
        return cls(proc)

    async def _read(self, stream: asyncio.StreamReader) -> None:
        while line := await stream.readline():
            self.lines.append(line.decode().split())  # "<time> <address> <types> <args>"

    def values(self, address: str, arg: int = 0) -> list[str]:
        return [p[3 + arg] for p in self.lines if len(p) > 3 + arg and p[1] == address]

    async def stop(self) -> None:
        if self.proc.returncode is None:
            self.proc.terminate()
            await self.proc.wait()
        self._task.cancel()


async def _serve(*args: str) -> tuple[asyncio.subprocess.Process, dict[str, str]]:
    return await start_serve(*args, stdin=asyncio.subprocess.DEVNULL)


@pytest.mark.usefixtures("_space_cached")
async def test_serve_drives_vmc_and_vrchat_with_the_viewer() -> None:
    vmc_port, vrc_port = _free_udp_port(), _free_udp_port()
    vmc_dump, vrc_dump = await Dump.start(vmc_port), await Dump.start(vrc_port)
    proc, said = await _serve("--fps", "30", "--vmc", f"127.0.0.1:{vmc_port}",
                              "--vrchat", f"127.0.0.1:{vrc_port}")
    try:
        assert said["vmc out"].startswith(f"udp://127.0.0.1:{vmc_port} (vrm0: 4 shapes, "
                                          "10 left to your tracking")
        assert said["vrchat out"].startswith(f"udp://127.0.0.1:{vrc_port} /avatar/parameters/")
        url = re.match(r"(ws://\S+/ws)", said["listening"])
        assert url
        async with connect(url.group(1)) as ws:
            hello = json.loads(await ws.recv())
            assert hello["fps"] == 30
            await ws.send(json.dumps({"type": "text", "text": "so happy and delighted"}))
            frames = 0
            loop = asyncio.get_running_loop()
            end = loop.time() + 2.0
            while loop.time() < end:
                try:
                    msg = json.loads(await asyncio.wait_for(ws.recv(), end - loop.time()))
                except TimeoutError:
                    break
                frames += msg["type"] == "frame"
        proc.send_signal(signal.SIGTERM)
        assert await asyncio.wait_for(proc.wait(), 15) == 0
        await asyncio.sleep(0.2)  # let oscdump print the last datagrams
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
        await vmc_dump.stop()
        await vrc_dump.stop()
    assert frames >= 45, "the viewer keeps its 30 fps next to the avatar outputs"
    joy = [float(v) for p, v in zip(vmc_dump.values("/VMC/Ext/Blend/Val"),
                                    vmc_dump.values("/VMC/Ext/Blend/Val", 1), strict=True)
           if p == '"Joy"']
    assert len(joy) >= 45 and max(joy) > 0.3
    assert joy[-1] == 0.0, "stopping leaves the avatar at rest"
    applies = sum(1 for p in vmc_dump.lines if p[1:2] == ["/VMC/Ext/Blend/Apply"])
    assert applies == len(joy)
    happiness = [float(v) for v in vrc_dump.values("/avatar/parameters/Kansei/Happiness")]
    assert max(happiness) > 0.3 and len(happiness) <= 2 * 10 + 3
    assert "1" in vrc_dump.values("/avatar/parameters/Kansei/Emotion")


async def test_a_bad_mapping_file_is_one_line_at_start(tmp_path: Path) -> None:
    bad = tmp_path / "model.toml"
    bad.write_text("[parameters.Joy]\ninputs = { AU12 = 1.0 }\nrange = [1, 0]\n",
                   encoding="utf-8")
    proc = await asyncio.create_subprocess_exec(
        *KANSEI, "serve", "--ws", "127.0.0.1:0", "--vmc", "127.0.0.1:39539",
        "--vmc-shapes", str(bad), cwd=ROOT, env=ENV, stdin=asyncio.subprocess.DEVNULL,
        stderr=asyncio.subprocess.PIPE)
    _, err = await asyncio.wait_for(proc.communicate(), 120)
    assert proc.returncode == 1
    lines = err.decode().strip().splitlines()
    assert lines[-1] == (f"kansei: error: rig {bad}: parameter 'Joy': range [1, 0] is "
                         "impossible (the minimum must be below the maximum)")
    assert "Traceback" not in err.decode()


_OUTPUT_OF = {"--vmc-shapes": ("--vmc", "127.0.0.1:39539"),
              "--vrchat-map": ("--vrchat", "127.0.0.1:9000"), "--vts-map": ("--vts",)}


@pytest.mark.parametrize("flag", sorted(_OUTPUT_OF))
def test_a_bad_mapping_file_is_reported_before_the_model_loads(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        flag: str) -> None:
    """On a first run the model takes a minute to build: a broken rig file must not wait
    for it. The loader fails the test if it is reached at all."""
    import streamer.pipeline

    def no_model(*args: object, **kwargs: object) -> None:
        pytest.fail("the meaning model was loaded before the mapping file was checked")

    monkeypatch.setattr(streamer.pipeline, "load_pipeline", no_model)
    bad = tmp_path / "model.toml"
    bad.write_text("[parameters.Joy]\ninputs = { AU12 = 1.0 }\nrange = [1, 0]\n",
                   encoding="utf-8")
    argv = ["serve", "--ws", "127.0.0.1:0", *_OUTPUT_OF[flag], flag, str(bad)]
    assert main(argv) == 1
    assert capsys.readouterr().err == (
        f"kansei: error: rig {bad}: parameter 'Joy': range [1, 0] is impossible (the "
        "minimum must be below the maximum)\n")
    argv = ["serve", "--ws", "127.0.0.1:0", "--vmc", "127.0.0.1:39539", "--vmc-shapes", "vts"]
    assert main(argv) == 1  # the VTS rig is no set of VMC blendshapes
    err = capsys.readouterr().err
    assert err.startswith("kansei: error: --vmc-shapes must be vrm0, vrm1, arkit")
    assert len(err.splitlines()) == 1


def test_config_file_sections_and_relative_mapping_files(tmp_path: Path) -> None:
    (tmp_path / "rigs").mkdir()
    (tmp_path / "rigs" / "model.toml").write_text(
        '[rig]\nextends = "arkit"\n', encoding="utf-8")
    config = tmp_path / "serve.toml"
    config.write_text("""
[outputs]
vrchat = "127.0.0.1:9000"

[outputs.vmc]
target = "127.0.0.1:39539"
shapes = "rigs/model.toml"
rate = 30
drive = ["head", "blink"]
""", encoding="utf-8")
    settings = load_settings(config, None, for_command("serve"), "serve")
    vmc = settings.adapters["vmc"]
    assert vmc["shapes"] == tmp_path / "rigs" / "model.toml"
    assert vmc["rate"] == 30 and vmc["drive"] == ("head", "blink")
    assert load_rig(vmc["shapes"]).name == "arkit"
    assert settings.adapters["vrchat"]["map"] == "vrchat"
    assert settings.adapters["vrchat"]["target"].port == 9000


def _recording(path: Path) -> None:
    info = EngineInfo(fps=30)
    lines = [recording.encode_header(info)]
    for seq in range(30):
        level = seq / 29
        emotions = dict.fromkeys(EMOTIONS, 0.0) | {"sadness": level}
        lines.append(recording.encode_frame(
            Frame(seq, seq / 30, dict.fromkeys(AU_NAMES, 0.0), emotions), info))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


async def test_replay_feeds_vmc_and_vrchat(tmp_path: Path) -> None:
    rec = tmp_path / "sad.jsonl"
    _recording(rec)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vmc_rx, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vrc_rx:
        vmc_rx.bind(("127.0.0.1", 0))
        vrc_rx.bind(("127.0.0.1", 0))
        proc = await asyncio.create_subprocess_exec(
            *KANSEI, "replay", str(rec), "--speed", "4",
            "--vmc", f"127.0.0.1:{vmc_rx.getsockname()[1]}", "--vmc-shapes", "vrm1",
            "--vrchat", f"127.0.0.1:{vrc_rx.getsockname()[1]}", cwd=ROOT, env=ENV,
            stderr=asyncio.subprocess.PIPE)
        _, err = await asyncio.wait_for(proc.communicate(), 60)
        assert proc.returncode == 0, err.decode()
        vmc_rx.setblocking(False)
        vrc_rx.setblocking(False)
        bundles, params = [], []
        while True:
            try:
                bundles.append(OscBundle(vmc_rx.recv(4096)))
            except BlockingIOError:
                break
        while True:
            try:
                params.append(vrc_rx.recv(4096))
            except BlockingIOError:
                break
    assert "vmc out" in err.decode() and "vrchat out" in err.decode()
    sad = [m.params[1] for b in bundles for m in b  # type: ignore[attr-defined]
           if m.address == "/VMC/Ext/Blend/Val" and m.params[0] == "sad"]
    assert len(sad) == 31  # 30 frames, then the rest frame
    assert sad[-2] == pytest.approx(1.0) and sad[-1] == 0.0
    assert any(b"Kansei/Sadness" in p for p in params)
    assert any(b"Kansei/Emotion" in p and p.endswith(b"\x00\x00\x00\x06") for p in params)
