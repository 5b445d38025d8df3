"""stdin input over a real pipe: one event per non-blank line, refused lines reported,
over-long lines dropped without ever being held whole."""

from __future__ import annotations

import asyncio
import io
import logging
import os
import threading
import tracemalloc
from collections.abc import Callable

import pytest

from adapters.stdin_in import CHUNK, StdinInput, bounded_lines
from streamer.contract.frame import AcceptedEvent, TextEvent
from streamer.errors import InputError

Sink = Callable[[TextEvent], AcceptedEvent | None]


def _sink(seen: list[TextEvent]) -> Sink:
    def sink(event: TextEvent) -> AcceptedEvent | None:
        if event.text == "too long":
            raise InputError("text over the size limit")
        seen.append(event)
        return None
    return sink


async def _feed(source: StdinInput, sink: Sink, write: Callable[[io.BufferedWriter], None],
                read_fd: int, write_fd: int) -> None:
    """Start ``source`` on the pipe's reading end and ``write`` the other end from a thread
    (a pipe holds 64 KiB: the writer must not block the loop the reader reports to)."""
    await source.start(sink)

    def writer() -> None:
        with os.fdopen(write_fd, "wb") as out:
            write(out)

    thread = threading.Thread(target=writer, daemon=True)
    thread.start()
    await asyncio.wait_for(source.eof.wait(), 60)
    await asyncio.sleep(0)
    await source.close()
    thread.join(5)


async def test_lines_from_a_pipe_become_events(caplog: pytest.LogCaptureFixture) -> None:
    seen: list[TextEvent] = []
    read_fd, write_fd = os.pipe()
    with os.fdopen(read_fd, "r", encoding="utf-8") as reader, \
            caplog.at_level(logging.WARNING, logger="adapters.stdin_in"):
        source = StdinInput(reader)
        await _feed(source, _sink(seen), lambda out: out.write(
            b"so happy\n\n   \ntoo long\nvery sad\r\n"), read_fd, write_fd)
    assert [(e.text, e.source) for e in seen] == [("so happy", "stdin"), ("very sad", "stdin")]
    assert source.refused == 1
    assert "line 2: text over the size limit" in caplog.text


@pytest.mark.parametrize(("text", "lines"), [
    ("a\nbb\r\nccc\n", ["a", "bb", "ccc"]),
    ("12345\n123456\n1234\n", ["12345", None, "1234"]),
    ("12345\r\n", ["12345"]),
    ("123456", [None]),  # the last line, without its newline
    ("1234567", [None]),
    ("ok\nlast", ["ok", "last"]),
    ("x" * 50_000 + "\nafter\n", [None, "after"]),
    ("x" * (3 * CHUNK + 7) + "\n" + "y" * 6, [None, None]),
    ("\n\n", ["", ""]),
])
def test_bounded_lines_cut_at_the_limit_and_resume_after_the_line(
    text: str, lines: list[str | None],
) -> None:
    assert list(bounded_lines(io.StringIO(text), 5)) == lines


async def test_over_long_lines_are_dropped_counted_and_logged_a_handful_of_times(
    caplog: pytest.LogCaptureFixture,
) -> None:
    # issue 19, row 6: 20,000 over-long lines wrote 4 MB of log
    seen: list[TextEvent] = []
    read_fd, write_fd = os.pipe()
    long = b"x" * 101 + b"\n"

    def write(out: io.BufferedWriter) -> None:
        out.write(b"first\n")
        out.write(long * 20_000)
        out.write(b"too long\n" * 20_000)  # and 20,000 the engine refuses
        out.write(b"last\n")

    with os.fdopen(read_fd, "r", encoding="utf-8") as reader, \
            caplog.at_level(logging.WARNING, logger="adapters.stdin_in"):
        source = StdinInput(reader, max_chars=100)
        await _feed(source, _sink(seen), write, read_fd, write_fd)
    assert [e.text for e in seen] == ["first", "last"]
    assert source.overlong == 20_000 and source.refused == 20_000
    records = [r for r in caplog.records if r.name == "adapters.stdin_in"]
    assert len(records) <= 10, "a handful of lines, each with its running count"
    assert "lines over 100 characters (--max-text-chars) dropped (3 so far" in caplog.text


async def test_a_huge_line_is_never_held_whole() -> None:
    # issue 19, row 6: a 300 MB line raised the server's memory by 633 MB. Here 64 MB (the
    # reading is the same at any size); the reader's allocations stay within a few chunks.
    seen: list[TextEvent] = []
    read_fd, write_fd = os.pipe()
    block = b"y" * (1 << 20)

    def write(out: io.BufferedWriter) -> None:
        for _ in range(64):
            out.write(block)
        out.write(b"\nafter it\n")

    tracemalloc.start()
    try:
        with os.fdopen(read_fd, "r", encoding="utf-8") as reader:
            source = StdinInput(reader)
            tracemalloc.reset_peak()
            await _feed(source, _sink(seen), write, read_fd, write_fd)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert [e.text for e in seen] == ["after it"]
    assert source.overlong == 1
    assert peak < 4 * (1 << 20), f"peak {peak / 2**20:.1f} MiB while reading a 64 MiB line"
