"""``--record FILE``: append the AU timeline to a JSON Lines recording as the engine runs.

Format: :mod:`streamer.wire.recording`. Every line is handed to the OS at least once per
second of frame time (``flush``), so a killed process loses at most the last second; an
``fsync`` follows in a worker thread so a power loss loses at most about a second too,
without the tick ever waiting for the disk.

A recording that cannot be written on (disk full, the drive unplugged) is reported once —
what was recorded up to then stays readable, a torn last line included — and the recorder
stops; the engine and every other output go on, and shutdown is clean. Failing to open or
start the file is an error at start-up instead.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Final, TextIO

from streamer import checks
from streamer.contract.frame import (
    AcceptedEvent,
    ControlsEvent,
    CorrectionEvent,
    Frame,
    ParamsEvent,
    TriggerEvent,
)
from streamer.contract.ports import EngineInfo
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.errors import RecordingError
from streamer.options import Option, Section
from streamer.wire import recording

__all__ = ["SPEC", "Recorder"]

log = logging.getLogger(__name__)


class Recorder:
    def __init__(self, path: Path, flush_interval: float = 1.0) -> None:
        self.path = path
        self.flush_interval = flush_interval
        self._file: TextIO | None = None
        self._info: EngineInfo | None = None
        self._last_flush = 0.0
        self._last_seq: int | None = None
        self._fsync: asyncio.Future[None] | None = None
        self.frames = 0
        self.skipped = 0
        #: why the recording stopped early (None while it is being written)
        self.failure: str | None = None

    async def start(self, info: EngineInfo) -> None:
        try:
            self._file = self.path.open("w", encoding="utf-8", newline="\n")
            self._info = info
            self._file.write(recording.encode_header(info) + "\n")
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as exc:
            self._discard()
            raise RecordingError(f"cannot write {self.path}: {exc.strerror or exc}") from None

    def _write(self, line: str) -> None:
        if self._file is None:
            return
        try:
            self._file.write(line + "\n")
        except OSError as exc:
            self._fail(exc)

    def _fail(self, exc: BaseException) -> None:
        """Stop recording: say so once, keep what was written."""
        reason = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
        self.failure = f"writing {self.path}: {reason}"
        log.error("recording stopped: %s (%d frames recorded; the engine goes on)",
                  self.failure, self.frames)
        self._discard()

    def _discard(self) -> None:
        file, self._file = self._file, None
        if file is not None:
            with contextlib.suppress(OSError):
                file.close()

    def _flush(self) -> None:
        assert self._file is not None
        if self._fsync is not None and self._fsync.done():
            exc = self._fsync.exception()
            self._fsync = None
            if exc is not None:
                self._fail(exc)
                return
        try:
            self._file.flush()
        except OSError as exc:
            self._fail(exc)
            return
        if self._fsync is None:
            loop = asyncio.get_running_loop()
            self._fsync = loop.run_in_executor(None, os.fsync, self._file.fileno())

    def send_frame(self, frame: Frame) -> None:
        if self._file is None or self._info is None:
            return
        if self._last_seq is not None and frame.seq > self._last_seq + 1:
            self.skipped += frame.seq - self._last_seq - 1
        self._last_seq = frame.seq
        self._write(recording.encode_frame(frame, self._info))
        self.frames += 1
        if self._file is not None and frame.t - self._last_flush >= self.flush_interval:
            self._last_flush = frame.t
            self._flush()

    def send_event(self, event: AcceptedEvent) -> None:
        self._write(recording.encode_event(event))

    def send_params(self, event: ParamsEvent) -> None:
        self._write(recording.encode_params(event))

    def send_controls(self, event: ControlsEvent) -> None:
        self._write(recording.encode_controls(event))

    def send_trigger(self, event: TriggerEvent) -> None:
        self._write(recording.encode_trigger(event))

    def send_correction(self, event: CorrectionEvent) -> None:
        self._write(recording.encode_correction(event))

    async def close(self) -> None:
        if self._fsync is not None:
            try:
                await self._fsync
            except OSError as exc:
                if self._file is not None:
                    self._fail(exc)
            self._fsync = None
        if self._file is None:
            return
        self._write(recording.encode_end(self.frames, self.skipped))
        if self._file is None:
            return
        try:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
        except OSError as exc:
            self._fail(exc)
            return
        self._file = None
        log.info("recorded %d frames to %s", self.frames, self.path)


def _build(values: Mapping[str, Any], ctx: BuildContext) -> Recorder:
    return Recorder(values["path"])


SPEC: Final = AdapterSpec(
    name="record",
    role="output",
    section=Section("outputs.record", "recording", (
        Option("path", checks.path,
               "record the timeline (frames, texts, params) to this JSON Lines file; in a "
               "config file, relative to the file", None, flag="--record", metavar="FILE",
               relative_path=True),
    ), primary="path"),
    build=_build,
    describe=lambda rec: f"recording: {rec.path}",
    commands=("serve", "replay"),
    order=20,
)
