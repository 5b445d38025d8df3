"""Issue 12, rows 5, 11 and 12: servers started for one attack each — an open-file limit of
256, a recording onto a disk that fills up, a frame rate of one frame in three hours."""

from __future__ import annotations

import asyncio
import errno
import json
import os
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from attack.battery import attacks as attack
from fixtures.doubles import KeywordAnalyser

from streamer.pipeline import Pipeline
from streamer.wire.recording import read_recording


def _clean_stop(srv: attack.Server) -> dict[str, Any]:
    ended = srv.stop()
    assert ended["exit"] == 0 and ended["stopped_line"] and not ended["traceback"], (
        ended, srv.log_text()[-2000:])
    assert ended["stop_s"] is not None and ended["stop_s"] < 5
    return ended


@pytest.mark.skipif(os.name != "posix", reason="RLIMIT_NOFILE is a Unix limit")
def test_5_out_of_file_descriptors_newcomers_still_get_in_and_the_log_stays_small(
        pipeline: Pipeline, tmp_path: Path) -> None:
    srv = attack.Server(tmp_path, (), nofile=256)
    try:
        log0 = srv.log_size()
        result = attack.fd_exhaustion(attack.Context(srv, 2.0, tmp_path))
        assert result["idle_connections"] == 300
        assert result["new_client"] == "ok", "the cap evicts idle handshakes for newcomers"
        assert srv.alive()
        assert srv.log_size() - log0 < 4096, srv.log_text()[-2000:]
        assert "open-file limit is 256" in srv.log_text(), "the lowered cap is said once"
        _clean_stop(srv)
    finally:
        srv.kill()


def test_12_a_tiny_frame_rate_still_stops_at_once(pipeline: Pipeline, tmp_path: Path) -> None:
    srv = attack.Server(tmp_path, ("--fps", "0.0001"), watch=False)
    try:
        time.sleep(0.5)
        ended = _clean_stop(srv)
        assert ended["stop_s"] < 2
    finally:
        srv.kill()


@pytest.fixture
def tiny_disk(tmp_path: Path) -> Iterator[Path]:
    """A 64 KiB file system (tmpfs): a recording fills it in about three seconds."""
    mount = tmp_path / "tiny-fs"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
                          capture_output=True, check=False)
    if done.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (not root); "
                    "test_11_a_failing_writer_is_reported_once covers the same path")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], capture_output=True, check=False)


def test_11_a_full_disk_stops_the_recording_once_and_the_rest_goes_on(
        pipeline: Pipeline, tmp_path: Path, tiny_disk: Path) -> None:
    record = tiny_disk / "session.jsonl"
    srv = attack.Server(tmp_path, ("--record", str(record)))
    try:
        t0 = time.monotonic()
        sender = attack.RawWs(srv.port)
        for i in range(30):  # texts keep coming while the disk fills up
            sender.queue_text(json.dumps({"type": "text", "text": f"so happy {i}"}))
            sender.read_messages()
            time.sleep(0.2)
        sender.close()
        fps, worst, _lag, _bad = srv.frames_between(t0 + 0.5, time.monotonic())
        assert fps > 30 and worst > 5, (fps, worst)
        log = srv.log_text()
        assert log.count("recording stopped") == 1, log[-2000:]
        assert "No space left on device" in log
        assert srv.alive()
        _clean_stop(srv)
    finally:
        srv.kill()
    rec = read_recording(record)  # what was written stays readable (a torn line dropped)
    assert not rec.complete and len(rec.frames) > 60


class _FillingFile:
    """A text file that takes ``room`` characters, then fails as a full disk does."""

    def __init__(self, inner: Any, room: int) -> None:
        self._inner = inner
        self._room = room

    def write(self, text: str) -> int:
        if len(text) > self._room:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self._room -= len(text)
        return int(self._inner.write(text))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


async def test_11_a_failing_writer_is_reported_once(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """The same path without root: the recorder's file fails with ENOSPC after 20 KB."""
    from adapters.recorder import Recorder
    from streamer.contract.frame import TextEvent
    from streamer.engine.clock import FakeClock
    from streamer.engine.engine import Engine
    clock = FakeClock()
    engine = Engine(KeywordAnalyser(), clock=clock, fps=60)
    recorder = Recorder(tmp_path / "r.jsonl")
    await recorder.start(engine.info)
    assert recorder._file is not None
    recorder._file = _FillingFile(recorder._file, 20_000)  # type: ignore[assignment]
    engine.outputs.append(recorder)
    task = asyncio.create_task(engine.run())
    for i in range(600):  # ten seconds of frames
        if i % 60 == 0:
            engine.submit(TextEvent("so happy", None, "test", "c"))
        await clock.step()
    engine.stop()
    await task
    await recorder.close()  # no exception: shutdown stays clean
    assert engine.frame_count >= 590, "the engine kept its frames"
    stops = [r for r in caplog.records if "recording stopped" in r.getMessage()]
    assert len(stops) == 1 and "No space left" in stops[0].getMessage()
    assert recorder.failure is not None
    rec = read_recording(tmp_path / "r.jsonl")
    assert rec.torn or not rec.complete
    assert 40 < len(rec.frames) < 100
