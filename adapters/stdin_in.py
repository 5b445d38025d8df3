"""Standard input: each line is one text event.

Lines are read in a daemon thread (portable: works for pipes, files and terminals alike)
and handed to the event loop with ``call_soon_threadsafe``; the engine never blocks on it.

A line is read at most ``max_chars`` (``--max-text-chars``, the limit of every text) at a
time: a longer one is skipped in :data:`CHUNK`-character pieces, never held whole (a
300 MB line costs no more memory than a short one), and dropped — counted, and logged the
first few times, then one in 10,000, like every refused line. Dropped rather than cut: the
start of a text is not what its sender meant, and a WebSocket client's over-long text is
refused too.
"""

from __future__ import annotations

import asyncio
import logging
import sys
import threading
from collections.abc import Iterator, Mapping
from typing import Any, Final, TextIO

from streamer import checks
from streamer.contract.frame import TextEvent
from streamer.contract.ports import EventSink
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.errors import KanseiError
from streamer.logs import RateLimitedLog
from streamer.options import Option, Section
from streamer.text.analysis import DEFAULT_MAX_CHARS

__all__ = ["CHUNK", "SPEC", "StdinInput", "bounded_lines"]

log = logging.getLogger(__name__)

#: Characters read at a time while skipping the rest of an over-long line.
CHUNK: Final = 64 * 1024


def bounded_lines(stream: TextIO, max_chars: int) -> Iterator[str | None]:
    """Each line of ``stream`` without its line end, or None for a line longer than
    ``max_chars``; never more than ``max_chars`` (or :data:`CHUNK`) characters read at once."""
    size = max_chars + 2  # room for "\r\n"
    while True:
        line = stream.readline(size)
        if not line:
            return
        if line.endswith("\n") or len(line) < size:  # a whole line (the last may lack "\n")
            text = line.rstrip("\r\n")
            yield text if len(text) <= max_chars else None
            continue
        while True:  # over-long: skip to its end
            rest = stream.readline(CHUNK)
            if not rest or rest.endswith("\n"):
                break
        yield None


class StdinInput:
    def __init__(self, stream: TextIO | None = None, *,
                 max_chars: int = DEFAULT_MAX_CHARS) -> None:
        self._stream = stream
        self.max_chars = max_chars
        self._sink: EventSink | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self.eof = asyncio.Event()
        self.lines = 0
        self.overlong = 0  # lines dropped for their length
        self.refused = 0  # lines the engine refused
        self._overlong_log = RateLimitedLog(
            log, f"stdin: lines over {max_chars} characters (--max-text-chars) dropped",
            first=3, every=10_000)
        self._refused_log = RateLimitedLog(log, "stdin: lines refused", first=3, every=10_000)

    async def start(self, sink: EventSink) -> None:
        self._sink = sink
        self._loop = asyncio.get_running_loop()
        self._thread = threading.Thread(target=self._read, name="kansei-stdin", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        stream = self._stream or sys.stdin
        loop = self._loop
        assert loop is not None
        try:
            for line in bounded_lines(stream, self.max_chars):
                loop.call_soon_threadsafe(self._deliver, line)
        except (UnicodeDecodeError, OSError, ValueError) as exc:
            loop.call_soon_threadsafe(log.warning, "stdin stopped: %s", exc)
        finally:
            if not loop.is_closed():
                loop.call_soon_threadsafe(self.eof.set)

    def _deliver(self, line: str | None) -> None:
        if self._sink is None or (line is not None and not line.strip()):
            return
        self.lines += 1
        if line is None:
            self.overlong += 1
            self._overlong_log("line %d", self.lines)
            return
        try:
            self._sink(TextEvent(line, None, "stdin"))
        except KanseiError as exc:
            self.refused += 1
            self._refused_log("line %d: %s", self.lines, exc)

    async def close(self) -> None:
        self._sink = None  # the daemon thread may still be blocked in readline


def _build(values: Mapping[str, Any], ctx: BuildContext) -> StdinInput:
    return StdinInput(ctx.stdin, max_chars=ctx.core.get("max_text_chars",
                                                        DEFAULT_MAX_CHARS))


SPEC: Final = AdapterSpec(
    name="stdin",
    role="input",
    section=Section("inputs.stdin", "standard input", (
        Option("enabled", checks.boolean, "read one text event per line of standard input",
               False, flag="--stdin", takes="switch", toml="boolean"),
    ), primary="enabled"),
    build=_build,
    describe=lambda src: "stdin: one text per line",
    order=10,
)
