"""A space build's progress on stderr, on any output: never silent for more than a moment.

A build takes tens of seconds (a first start after install), in a few steps of very unequal
length, some of them one long library call (the eigendecomposition) that reports nothing.
So a ticker thread writes the state every :data:`INTERVAL` seconds, whatever the step:
``kansei: building the default word space (first start only, about 15 s): 40 % (densified
rows), 9 s``. On a terminal the line is rewritten in place; elsewhere (a log, a pipe, a
service manager) each is a plain line of its own. The percentage counts finished steps by
their measured share of the build's time.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Sequence
from types import TracebackType
from typing import Final, TextIO

__all__ = ["INTERVAL", "BuildProgress"]

#: Seconds between two lines while a step runs.
INTERVAL: Final = 2.0


class BuildProgress:
    """Progress of one build in ``steps`` (name, share of the build's time); use as a
    context manager and call :meth:`step` as each step begins."""

    def __init__(self, what: str, steps: Sequence[tuple[str, float]], *, estimate: str,
                 enabled: bool = True, stream: TextIO | None = None,
                 interval: float = INTERVAL) -> None:
        self.what = what
        self.estimate = estimate
        self.enabled = enabled
        self._stream = stream
        self._interval = interval
        total = sum(share for _name, share in steps) or 1.0
        self._done_before: dict[str, float] = {}
        done = 0.0
        for name, share in steps:
            self._done_before[name] = done / total
            done += share
        self._step = ""
        self._start = 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None
        self._tty = False

    @property
    def stream(self) -> TextIO:
        return self._stream if self._stream is not None else sys.stderr

    def __enter__(self) -> BuildProgress:
        self._start = time.monotonic()
        if self.enabled:
            isatty = getattr(self.stream, "isatty", None)
            self._tty = bool(isatty and isatty())
            self._ticker = threading.Thread(target=self._tick, name="kansei-build-progress",
                                            daemon=True)
            self._ticker.start()
        return self

    def step(self, name: str) -> None:
        """Step ``name`` (one of the ``steps``) begins."""
        with self._lock:
            self._step = name
        self._write()

    def line(self, finished: bool = False) -> str:
        elapsed = time.monotonic() - self._start
        head = f"kansei: building the {self.what} (first start only, {self.estimate})"
        if finished:
            return f"{head}: done in {elapsed:.0f} s"
        with self._lock:
            name = self._step
        percent = round(100 * self._done_before.get(name, 0.0))
        return f"{head}: {percent} % ({name or 'starting'}), {elapsed:.0f} s"

    def _write(self, finished: bool = False) -> None:
        if not self.enabled:
            return
        text = self.line(finished)
        try:
            if self._tty:
                self.stream.write(f"\r{text}\x1b[K" + ("\n" if finished else ""))
            else:
                self.stream.write(text + "\n")
            self.stream.flush()
        except (OSError, ValueError):  # a closed or broken stderr must not stop the build
            pass

    def _tick(self) -> None:
        while not self._stop.wait(self._interval):
            self._write()

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join()
        if kind is None:
            self._write(finished=True)
        elif self._tty:
            with contextlib.suppress(OSError, ValueError):
                self.stream.write("\n")
