"""Batch input read line by line with a bound: ``kansei au`` and ``kansei emotions`` read
their standard input or file this way, so one endless line never sits in memory whole."""

from __future__ import annotations

from collections.abc import Iterator
from typing import IO

__all__ = ["bounded_lines"]


def bounded_lines(stream: IO[bytes], max_bytes: int) -> Iterator[bytes | None]:
    """Each line of ``stream`` without its line end, or None for a line longer than
    ``max_bytes`` (the rest of it skipped, never more than ``max_bytes`` read at once)."""
    while True:
        chunk = stream.readline(max_bytes + 1)
        if not chunk:
            return
        if len(chunk) > max_bytes and not chunk.endswith(b"\n"):
            while chunk and not chunk.endswith(b"\n"):  # skip the rest of the long line
                chunk = stream.readline(max_bytes)
            yield None
            continue
        yield chunk.rstrip(b"\r\n")
