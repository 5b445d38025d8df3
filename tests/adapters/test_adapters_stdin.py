"""stdin input over a real pipe: one event per non-blank line, refused lines reported."""

from __future__ import annotations

import asyncio
import os

import pytest

from adapters.stdin_in import StdinInput
from streamer.engine import AcceptedEvent, TextEvent
from streamer.errors import InputError


async def test_lines_from_a_pipe_become_events(capsys: pytest.CaptureFixture[str]) -> None:
    seen: list[TextEvent] = []

    def sink(event: TextEvent) -> AcceptedEvent | None:
        if event.text == "too long":
            raise InputError("text over the size limit")
        seen.append(event)
        return None

    read_fd, write_fd = os.pipe()
    with os.fdopen(read_fd, "r", encoding="utf-8") as reader:
        source = StdinInput(reader)
        await source.start(sink)
        with os.fdopen(write_fd, "w", encoding="utf-8") as writer:
            writer.write("so happy\n\n   \ntoo long\nvery sad\r\n")
        await asyncio.wait_for(source.eof.wait(), 5)
        await asyncio.sleep(0)
        await source.close()
    assert [(e.text, e.source) for e in seen] == [("so happy", "stdin"), ("very sad", "stdin")]
    assert "line 2: text over the size limit" in capsys.readouterr().err
