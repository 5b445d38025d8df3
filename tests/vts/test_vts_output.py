"""The VTube Studio output (adapters/vts.py) against the test VTS peer, over real sockets.

The peer (tests/fixtures/vts_peer.py) is the public spec implemented on its own and proven
by pyvts and npm vtubestudio (test_vts_peer.py). Here Kansei Face's plugin meets it: the
Allow pop-up and the token file, reuse of the token, injects at least every second while
idle (the peer reverts anything older), reconnects when the peer drops or is not there
yet, denial, APIErrors and nonsense — while frames keep flowing and never wait.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
import time
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import pytest
from fixtures.vts_peer import VtsPeer
from fixtures.waiting import until

from adapters.vts import TOKEN_SECRET, VtsOutput, face_icon, icon_base64, vts_url
from streamer.contract.frame import Frame
from streamer.contract.ports import EngineInfo
from streamer.errors import ConfigError
from streamer.rigs import load_rig, parse_rig
from streamer.vocab import AU_NAMES, EMOTIONS
from streamer.wire.vts import PluginInfo

FAST = (0.02, 0.2)  # reconnect backoff in tests: first, cap (seconds)


@pytest.fixture(autouse=True)
def _config_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "config"
    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(folder))
    return folder


def frame(seq: int, *, smile: float = 0.8, yaw: float = 10.0,
          emotion: str = "happiness") -> Frame:
    au = dict.fromkeys(AU_NAMES, 0.0)
    au["AU12"] = smile
    emotions = dict.fromkeys(EMOTIONS, 0.0)
    emotions[emotion] = 0.9
    return Frame(seq, seq / 60, au, emotions, 1,
                 head={"yaw": yaw, "pitch": 0.0, "roll": 0.0})


class Pump:
    """Sends frames at 60 fps like the engine's tick, timing every send_frame call."""

    def __init__(self, output: VtsOutput, **frame_kwargs: Any) -> None:
        self.output = output
        self.kwargs = frame_kwargs
        self.seq = 0
        self.slowest = 0.0
        self._task: asyncio.Task[None] | None = None

    async def _run(self) -> None:
        while True:
            started = time.perf_counter()
            self.output.send_frame(frame(self.seq, **self.kwargs))
            self.slowest = max(self.slowest, time.perf_counter() - started)
            self.seq += 1
            await asyncio.sleep(1 / 60)

    async def __aenter__(self) -> Pump:
        self._task = asyncio.create_task(self._run())
        return self

    async def __aexit__(self, *exc: object) -> None:
        assert self._task is not None
        self._task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await self._task


@contextlib.asynccontextmanager
async def running(url: str, rig: Any = None, **kwargs: Any) -> AsyncIterator[VtsOutput]:
    kwargs.setdefault("backoff", FAST)
    output = VtsOutput(url, rig or load_rig("vts"), **kwargs)
    await output.start(EngineInfo(fps=60))
    try:
        yield output
    finally:
        await output.close()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


# -- token flow ---------------------------------------------------------------------------
async def test_first_run_waits_for_allow_then_keeps_the_token_and_drives_the_face(
        _config_dir: Path, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger="adapters.vts")
    caplog.set_level(logging.INFO, logger="kansei.status")
    async with VtsPeer(decision="wait") as peer, running(peer.url) as out:
        peer.tracked.update(MouthSmile=0.5, FaceAngleX=-4.0)  # the streamer's own tracking
        assert "first run: click Allow" in out.describe()
        assert peer.url in out.describe()
        async with Pump(out):
            await asyncio.wait_for(peer.popup_shown.wait(), 5)
            await until(lambda: "click Allow" in caplog.text)
            assert peer.injects() == []  # nothing moves before the user allows it
            peer.allow()
            await until(lambda: len(peer.injects()) >= 10)
        token = (_config_dir / f"{TOKEN_SECRET}.secret").read_text().strip()
        assert token in peer.tokens
        assert peer.tokens[token] == ("Kansei Face", "Kansei Face contributors")
        # The smile (AU12 0.8) was added to the tracked mouth; the head (turned 10 degrees
        # in the frames) stayed the tracker's.
        rig = load_rig("vts").evaluate(frame(0))
        assert peer.value("MouthSmile") == pytest.approx(rig["MouthSmile"])
        assert rig["MouthSmile"] > 0.8
        assert peer.value("FaceAngleX") == -4.0
        assert "FaceAngleX" not in peer.sent("set") | peer.sent("add")
        assert token not in caplog.text  # a token is never logged
        assert "token kept in" in caplog.text


async def test_a_stored_token_is_reused_without_asking(_config_dir: Path) -> None:
    async with VtsPeer() as peer:
        async with running(peer.url) as out, Pump(out):
            await until(lambda: len(peer.injects()) >= 3)
        assert peer.token_requests == 1
        async with running(peer.url) as out:
            assert f"token from {_config_dir}" in out.describe()
            async with Pump(out):
                await until(lambda: len(peer.sessions) == 2
                            and len(peer.sessions[1].inject_times) >= 3)
        assert peer.token_requests == 1


async def test_a_rejected_token_is_replaced(_config_dir: Path,
                                            caplog: pytest.LogCaptureFixture) -> None:
    _config_dir.mkdir(parents=True)
    (_config_dir / f"{TOKEN_SECRET}.secret").write_text("revoked-long-ago\n")
    async with VtsPeer() as peer, running(peer.url) as out, Pump(out):
        await until(lambda: len(peer.injects()) >= 3)
    assert "refused the stored token" in caplog.text
    stored = (_config_dir / f"{TOKEN_SECRET}.secret").read_text().strip()
    assert stored != "revoked-long-ago" and stored in peer.tokens


async def test_a_peer_refusing_every_token_is_given_up_after_three_with_the_fix(
        _config_dir: Path, caplog: pytest.LogCaptureFixture,
        monkeypatch: pytest.MonkeyPatch) -> None:
    import streamer.userconfig as userconfig

    writes: list[str] = []
    real_replace = userconfig.os.replace

    def counting_replace(src: Any, dst: Any) -> None:
        writes.append(str(dst))
        real_replace(src, dst)

    monkeypatch.setattr(userconfig.os, "replace", counting_replace)
    _config_dir.mkdir(parents=True)
    path = _config_dir / f"{TOKEN_SECRET}.secret"
    path.write_text("stored-token\n")
    async with VtsPeer(fault="reject_tokens") as peer, running(peer.url) as out:
        async with Pump(out) as pump:
            await until(lambda: "tokens in a row" in caplog.text)
            await asyncio.sleep(1.0)  # many backoff periods: nothing more is tried
            assert pump.slowest < 0.05
        # The stored token and two fresh ones: three refusals, two pop-ups, then silence.
        assert peer.auth_requests == 3
        assert peer.token_requests == 2
        assert len(peer.sessions) == 1
        assert out.client.stopped
    assert len(writes) == 2  # each fresh token once; never a rewrite of the same content
    lines = [r.getMessage() for r in caplog.records if "tokens in a row" in r.getMessage()]
    assert len(lines) == 1
    assert str(path) in lines[0] and "Settings > Plugins" in lines[0]
    assert len(caplog.records) <= 8


def test_a_secret_is_written_only_when_it_changes(_config_dir: Path) -> None:
    from streamer.userconfig import write_secret

    path = write_secret("vts-token", "abc")
    first = path.stat().st_mtime_ns
    inode = path.stat().st_ino
    time.sleep(0.01)
    assert write_secret("vts-token", "abc") == path
    assert (path.stat().st_mtime_ns, path.stat().st_ino) == (first, inode)
    write_secret("vts-token", "abd")
    assert path.read_text().strip() == "abd"


async def test_access_revoked_mid_session_asks_again(caplog: pytest.LogCaptureFixture) -> None:
    async with VtsPeer() as peer, running(peer.url) as out, Pump(out):
        await until(lambda: len(peer.injects()) >= 3)
        peer.revoke()  # VTS now answers 8 (needs authentication) to every inject
        await until(lambda: peer.token_requests == 2)
        await until(lambda: len(peer.tokens) == 1 and bool(peer.sessions[-1].authenticated))
        count = len(peer.injects())
        await until(lambda: len(peer.injects()) > count + 3)


async def test_denial_is_one_line_and_nothing_more_is_asked(
        caplog: pytest.LogCaptureFixture, _config_dir: Path) -> None:
    async with VtsPeer(decision="deny") as peer, running(peer.url) as out:
        async with Pump(out) as pump:
            await until(lambda: "access denied" in caplog.text)
            seen = pump.seq
            await asyncio.sleep(0.5)  # several backoff periods: it must not come back
            assert pump.seq > seen + 5 and pump.slowest < 0.05  # frames went on
        assert [r.getMessage() for r in caplog.records].count(
            next(r.getMessage() for r in caplog.records if "access denied" in r.getMessage())
        ) == 1
        assert peer.token_requests == 1 and len(peer.sessions) == 1
        assert not (_config_dir / f"{TOKEN_SECRET}.secret").exists()
        assert peer.injects() == []


async def test_head_gaze_and_visemes_reach_their_vts_inputs() -> None:
    """issue 14 on VTS: head -> FaceAngleX/Y/Z, gaze -> EyeLeft/RightX/Y, visemes -> the
    mouth (VTS has no MouthForm input: the shape goes through MouthSmile and MouthOpen)."""
    au = dict.fromkeys(AU_NAMES, 0.0)
    emotions = dict.fromkeys(EMOTIONS, 0.0)
    rest = dict.fromkeys(("A", "I", "U", "E", "O"), 0.0)
    talking = Frame(1, 1.0, au, emotions, 1, head={"yaw": 12.0, "pitch": -5.0, "roll": 8.0},
                    gaze={"yaw": 15.0, "pitch": -6.0}, visemes=rest | {"A": 1.0})
    rounded = Frame(2, 2.0, au, emotions, 1, visemes=rest | {"U": 1.0})
    spread = Frame(3, 3.0, au, emotions, 1, visemes=rest | {"I": 1.0})
    async with VtsPeer() as peer, running(peer.url, drive=("head", "eyes", "mouth")) as out:
        peer.tracked["MouthSmile"] = 0.5  # the mouth's form is added to the tracked one
        await until(lambda: out.client.ready)
        out.send_frame(talking)
        await until(lambda: len(peer.injects()) >= 1)
        assert [peer.value(n) for n in ("FaceAngleX", "FaceAngleY", "FaceAngleZ")] == \
            pytest.approx([12.0, -5.0, 8.0])
        for name in ("EyeLeftX", "EyeRightX"):
            assert peer.value(name) == pytest.approx(0.5, abs=1e-4)  # 15 deg of 30
        for name in ("EyeLeftY", "EyeRightY"):
            assert peer.value(name) == pytest.approx(-0.2, abs=1e-4)
        assert peer.value("MouthOpen") == pytest.approx(1.0)  # an open "A"
        smiles = []
        for shape in (rounded, spread):
            count = len(peer.injects())
            out.send_frame(shape)
            await until(lambda c=count: len(peer.injects()) > c)
            smiles.append(peer.value("MouthSmile"))
        assert smiles[0] < 0.5 < smiles[1]  # round narrows, spread widens the mouth


# -- the one-second rule --------------------------------------------------------------------
async def test_idle_output_keeps_every_parameter_alive() -> None:
    async with VtsPeer() as peer, running(peer.url) as out:
        async with Pump(out):
            await until(lambda: len(peer.injects()) >= 5)
        # No frames at all now (a paused replay); VTS would let go after 1 s.
        idle_from = time.monotonic()
        await asyncio.sleep(2.5)
        times = [t for t in peer.injects() if t >= idle_from]
        gaps = [b - a for a, b in zip([idle_from, *times], times, strict=False)]
        assert len(times) >= 3 and max(gaps) < 1.0, gaps
        smile = load_rig("vts").evaluate(frame(0))["MouthSmile"]
        assert peer.value("MouthSmile") == pytest.approx(smile - 0.5)  # not reverted


async def test_a_set_rate_is_kept() -> None:
    async with VtsPeer() as peer, running(peer.url, rate=10.0) as out:
        async with Pump(out):
            await until(lambda: len(peer.injects()) >= 1)
            start = len(peer.injects())
            await asyncio.sleep(2.0)
            count = len(peer.injects()) - start
        assert 14 <= count <= 22, count  # 10/s with a loaded machine's slack


# -- reconnecting ---------------------------------------------------------------------------
async def test_reconnects_when_vts_drops_the_connection() -> None:
    async with VtsPeer() as peer, running(peer.url) as out, Pump(out):
        await until(lambda: len(peer.injects()) >= 3)
        await peer.drop_connections()
        await until(lambda: len(peer.sessions) == 2 and len(peer.sessions[1].inject_times) >= 3)
        assert out.connections == 2 and peer.token_requests == 1


async def test_vts_not_running_yet_then_started_then_restarted(
        caplog: pytest.LogCaptureFixture) -> None:
    port = _free_port()
    async with running(f"ws://127.0.0.1:{port}") as out, Pump(out) as pump:
        await until(lambda: "not reachable" in caplog.text)
        await asyncio.sleep(0.3)
        assert pump.seq > 10 and pump.slowest < 0.05  # frames never waited for VTS
        async with VtsPeer(port=port) as peer:
            await until(lambda: len(peer.injects()) >= 3)
        # VTS quits and comes back (same install: the token still holds).
        async with VtsPeer(port=port) as again:
            again.tokens.update(peer.tokens)
            await until(lambda: len(again.injects()) >= 3)
            assert again.token_requests == 0
    lines = [r for r in caplog.records if "not reachable" in r.getMessage()]
    assert 1 <= len(lines) <= 3  # rate-limited, not one per attempt


async def test_nonsense_answers_back_off_and_never_stall_frames(
        caplog: pytest.LogCaptureFixture) -> None:
    async with VtsPeer(fault="nonsense") as peer, running(peer.url,
                                                          reply_timeout=0.3) as out:
        async with Pump(out) as pump:
            await until(lambda: "unexpected" in caplog.text)
            await asyncio.sleep(1.5)
        assert pump.slowest < 0.05
        # Garbage is dropped; the unanswered request ends the session after the reply
        # timeout, and reconnecting backs off: a few connections, not a tight loop.
        assert 2 <= len(peer.sessions) <= 8, len(peer.sessions)
        assert out.client.counters.bad >= 2


async def test_a_flooding_peer_is_held_to_the_inbound_budget(
        caplog: pytest.LogCaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    from streamer.wire.vts import VtsClient

    handled: list[float] = []
    real = VtsClient.receive

    def counting(self: VtsClient, text: str, now: float) -> Any:
        handled.append(now)
        return real(self, text, now)

    monkeypatch.setattr(VtsClient, "receive", counting)
    async with VtsPeer(fault="flood") as peer, running(peer.url, inbound=(200, 0.05)) as out:
        async with Pump(out) as pump:
            await until(lambda: peer.flooded > 2000 and out.inbound.dropped > 0)
            started = asyncio.get_running_loop().time()
            await asyncio.sleep(2.0)
            assert pump.slowest < 0.05
        window = [t for t in handled if t >= started]
    # At most the budget per one-second window (three windows touch the two seconds).
    assert len(window) <= 3 * 200, len(window)
    assert peer.flooded > 10 * len(window)
    lines = [r for r in caplog.records if "messages dropped" in r.getMessage()]
    assert len(lines) == 1 and "the excess is dropped unread" in lines[0].getMessage()


async def test_a_huge_message_is_one_line_and_a_backed_off_reconnect(
        caplog: pytest.LogCaptureFixture) -> None:
    async with VtsPeer(fault="huge", huge_size=2 * 2 ** 20) as peer, running(peer.url) as out:
        async with Pump(out):
            await until(lambda: len(peer.sessions) >= 3)
            await asyncio.sleep(1.0)
        sessions = len(peer.sessions)
    # Backoff 0.02 s doubling to 0.2 s: about eight in 1.2 s, never a tight loop.
    assert 3 <= sessions <= 12, sessions
    lines = [r.getMessage() for r in caplog.records if "over 1024 kB" in r.getMessage()]
    assert 1 <= len(lines) <= 2 and peer.url in lines[0]
    assert not [r for r in caplog.records if r.exc_info]
    assert out.connections == sessions


async def test_a_peer_flooding_pings_and_reading_nothing_is_dropped_at_the_write_limit(
        caplog: pytest.LogCaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    import adapters.vts

    limit = 256 * 1024  # lower, so the kernel buffers are not most of what the test fills
    monkeypatch.setattr(adapters.vts, "WRITE_LIMIT", limit)
    waiting: list[int] = []
    async with VtsPeer(fault="pings") as peer, running(peer.url, reply_timeout=30) as out, \
            Pump(out) as pump:
        def dropped() -> bool:
            conn = out._conn
            if conn is not None:
                waiting.append(conn.transport.get_write_buffer_size())
            return len(peer.sessions) >= 2
        await until(dropped, timeout=20)
        assert pump.slowest < 0.05
    assert peer.pinged > limit // 131, "the peer's pings outgrew the limit"
    assert max(waiting) <= limit + 2 ** 16, "the buffer stopped at the limit"
    lines = [r.getMessage() for r in caplog.records if "reads nothing" in r.getMessage()]
    assert 1 <= len(lines) <= 2 and peer.url in lines[0] and f"{limit // 1024} kB" in lines[0]
    assert not [r for r in caplog.records if r.exc_info]


async def test_a_silent_peer_is_dropped_after_the_reply_timeout(
        caplog: pytest.LogCaptureFixture) -> None:
    async with VtsPeer(fault="silent") as peer, running(peer.url, reply_timeout=0.3) as out:
        async with Pump(out):
            await until(lambda: len(peer.sessions) >= 2, timeout=5)
        assert "no answer to APIStateRequest" in caplog.text
        assert out.client.counters.injects == 0


async def test_wrong_request_ids_are_not_taken_as_answers(
        caplog: pytest.LogCaptureFixture) -> None:
    async with VtsPeer(fault="wrong_id") as peer, running(peer.url,
                                                          reply_timeout=0.3) as out:
        async with Pump(out):
            await until(lambda: "answers no request of ours" in caplog.text)
            await until(lambda: len(peer.sessions) >= 2)
        assert not out.client.ready and peer.injects() == []


async def test_a_bug_while_talking_is_logged_and_the_plugin_carries_on(
        caplog: pytest.LogCaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    from streamer.wire.vts import VtsClient

    real = VtsClient.receive
    calls = {"n": 0}

    def flaky(self: VtsClient, text: str, now: float) -> Any:
        calls["n"] += 1
        if calls["n"] == 2:
            raise RuntimeError("a bug in the middle of the handshake")
        return real(self, text, now)

    monkeypatch.setattr(VtsClient, "receive", flaky)
    async with VtsPeer() as peer, running(peer.url) as out, Pump(out):
        await until(lambda: len(peer.injects()) >= 3)
    assert "VTube Studio plugin error" in caplog.text
    assert "a bug in the middle of the handshake" in caplog.text  # with its traceback
    assert len(peer.sessions) == 2


# -- what the mapping asks --------------------------------------------------------------------
def _rig(text: dict[str, Any]) -> Any:
    return parse_rig(text, "test")


async def test_custom_parameters_missing_names_and_hotkeys(
        caplog: pytest.LogCaptureFixture) -> None:
    rig = _rig({
        "rig": {"extends": "vts", "dominant_threshold": 0.5},
        "hotkeys": {"happiness": "smile", "sadness": "No Such Hotkey"},
        "parameters": {
            "KanseiJoy": {"custom": True, "inputs": {"happiness": 1.0},
                          "comment": "happiness 0-1 for the model's own mapping"},
            "NotAVtsInput": {"inputs": {"AU12": 1.0}},
        }})
    async with VtsPeer() as peer, running(peer.url, rig) as out:
        async with Pump(out):
            await until(lambda: len(peer.injects()) >= 3 and peer.triggered == ["Smile"])
        assert peer.customs["KanseiJoy"].plugin == "Kansei Face"
        assert peer.customs["KanseiJoy"].explanation.startswith("happiness 0-1")
        assert peer.value("KanseiJoy") == pytest.approx(0.9)
        assert peer.value("MouthSmile") > 0.3  # the rest still moves (added to 0)
        assert "no input parameter(s) NotAVtsInput" in caplog.text
        # Sadness takes over: its hotkey does not exist in the model, VTS says so (202).
        async with Pump(out, emotion="sadness"):
            await until(lambda: "202" in caplog.text)
        assert "HOTKEY_ID_NOT_FOUND" in caplog.text and "No Such Hotkey" in caplog.text
        assert peer.triggered == ["Smile"]


async def test_a_parameter_another_plugin_drives_is_an_error_line(
        caplog: pytest.LogCaptureFixture) -> None:
    async with VtsPeer() as peer:
        # Another plugin holds FaceAngleX (set within the last second, mode "set").
        from fixtures.vts_peer import Control
        async with running(peer.url, drive=("head",)) as out, Pump(out):
            await until(lambda: out.client.ready)
            for _ in range(40):
                peer.controls["FaceAngleX"] = Control(99, "Other Plugin", 3.0,
                                                      time.monotonic())
                await asyncio.sleep(0.02)
        assert "454" in caplog.text and "another plugin" in caplog.text


# -- configuration ----------------------------------------------------------------------------
def test_url_check() -> None:
    assert vts_url("ws://127.0.0.1:8001", "--vts") == "ws://127.0.0.1:8001"
    assert vts_url("localhost:8002", "--vts") == "ws://localhost:8002"
    with pytest.raises(ConfigError, match="ws:// address"):
        vts_url("http://x:1", "--vts")


def test_icon_checks(tmp_path: Path) -> None:
    import base64

    import cv2
    import numpy as np

    good = tmp_path / "icon.png"
    cv2.imwrite(str(good), np.zeros((128, 128, 3), np.uint8))
    assert base64.b64decode(icon_base64(good)) == good.read_bytes()
    wrong = tmp_path / "wrong.png"
    cv2.imwrite(str(wrong), np.zeros((64, 128, 3), np.uint8))
    with pytest.raises(ConfigError, match="exactly 128x128"):
        icon_base64(wrong)
    text = tmp_path / "icon.txt"
    text.write_text("not an image")
    with pytest.raises(ConfigError, match="not a PNG or JPG"):
        icon_base64(text)
    with pytest.raises(ConfigError, match="icon"):
        icon_base64(tmp_path / "missing.png")
    drawn = face_icon()
    assert drawn is not None and base64.b64decode(drawn)[:8] == b"\x89PNG\r\n\x1a\n"


async def test_the_face_icon_passes_the_peers_check() -> None:
    icon = face_icon()
    async with VtsPeer() as peer, running(peer.url, plugin=PluginInfo(icon=icon)) as out:
        async with Pump(out):
            await until(lambda: len(peer.injects()) >= 1)
        request = next(r for r in peer.sessions[0].requests
                       if r["messageType"] == "AuthenticationTokenRequest")
        assert request["data"]["pluginIcon"] == icon


def test_the_example_mapping_loads_with_its_custom_parameters_and_hotkeys() -> None:
    from conftest import ROOT

    rig = load_rig(ROOT / "examples" / "vts-model.toml")
    out = VtsOutput("ws://127.0.0.1:8001", rig)
    assert [p.name for p in out.client.custom] == ["KanseiBlush", "KanseiSadness"]
    assert {h.emotion: h.hotkey for h in out.hotkeys} == {"happiness": "Smile",
                                                          "surprise": "Shock"}
    assert "MouthSmile" in out.client.parameters  # extends the default mapping
    assert "FaceAngleX" not in out.client.parameters  # the streamer's tracking has it
    assert "2 custom, 2 hotkeys" in out.describe()


class _Loaded:
    """The clocks of a loaded machine for the inbound budget: every handling of a VTS
    message looks 30 ms long on the wall clock (the thread was preempted: a busy streaming
    PC), and the ``spike``-th one also costs 40 ms of the thread's own CPU (a full garbage
    collection) — four times the work a tenth of a second may take."""

    def __init__(self, spike: int) -> None:
        self.spike = spike
        self.calls = 0
        self.wall_offset = 0.0
        self.cpu_offset = 0.0

    def wall(self) -> float:
        self.wall_offset += 0.015
        return time.perf_counter() + self.wall_offset

    def cpu(self) -> float:
        self.calls += 1
        if self.calls == 2 * self.spike:  # the end of the spike-th handling
            self.cpu_offset += 0.04
            self.wall_offset += 0.04
        return time.thread_time() + self.cpu_offset

    def install(self, monkeypatch: pytest.MonkeyPatch) -> None:
        import functools

        import adapters.vts as vts_module
        from adapters.limits import InboundBudget

        monkeypatch.setattr(vts_module, "InboundBudget",
                            functools.partial(InboundBudget, cpu=self.cpu, wall=self.wall))


async def test_a_loaded_machine_does_not_make_replies_look_like_a_flood(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # The budget charges the thread's own work, and one slow handling is taken from the
    # reserve, so VTS's answers to our own requests are all handled and the face is driven.
    _Loaded(spike=3).install(monkeypatch)
    async with VtsPeer() as peer, running(peer.url) as out:
        async with Pump(out):
            await until(lambda: len(peer.injects()) >= 20)
        assert out.inbound.dropped == 0


async def test_a_slow_handling_amid_the_token_flow_drops_none_of_the_answers(
        _config_dir: Path, caplog: pytest.LogCaptureFixture,
        monkeypatch: pytest.MonkeyPatch) -> None:
    # The flake this reproduces: a peer refusing every token answers within a tenth of a
    # second; one handling costing more than the tenth's 10 ms dropped the next refusal,
    # and the third never came. Every one of them must arrive.
    loaded = _Loaded(spike=2)
    loaded.install(monkeypatch)
    (_config_dir).mkdir(parents=True)
    (_config_dir / f"{TOKEN_SECRET}.secret").write_text("stored-token\n")
    async with VtsPeer(fault="reject_tokens") as peer, running(peer.url) as out:
        async with Pump(out):
            await until(lambda: "tokens in a row" in caplog.text)
        assert peer.auth_requests == 3 and peer.token_requests == 2
        assert out.inbound.dropped == 0 and loaded.calls >= 2 * loaded.spike


# -- the control page's view -----------------------------------------------------------------
async def test_status_says_where_the_plugin_stands() -> None:
    """authorising while the pop-up is open, connected once allowed, retrying in N s while VTS
    is away, stopped after a denial — the words the control page shows."""
    from streamer.contract.ports import LinkState, Reporting

    loop = asyncio.get_running_loop()

    def link() -> tuple[LinkState, str]:
        (only,) = out.status(loop.time())
        assert only.name == "vts"
        return only.state, only.detail

    port = _free_port()
    async with running(f"ws://127.0.0.1:{port}", backoff=(2.0, 2.0)) as out:
        assert isinstance(out, Reporting)
        await until(lambda: link()[0] is LinkState.RETRYING)
        assert link()[1] in ("retrying in 1 s", "retrying in 2 s")  # rounded up
    assert link() == (LinkState.STOPPED, "not running")
    async with VtsPeer(decision="wait") as peer, running(peer.url) as out:
        await asyncio.wait_for(peer.popup_shown.wait(), 5)
        assert link() == (LinkState.AUTHORISING, "click Allow in VTube Studio's pop-up")
        peer.allow()
        await until(lambda: link()[0] is LinkState.CONNECTED)
        assert link()[1].startswith("driving ") and link()[1].endswith(" parameters")
    async with VtsPeer(decision="deny") as peer, running(peer.url) as out:
        await until(lambda: link()[0] is LinkState.STOPPED)
        assert "access denied" in link()[1]
