"""``!kansei correct`` and ``!kansei uncorrect`` from a real (loopback) IRC server's chat:
moderators and the broadcaster only, behind ``control_commands``, for their own channel."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator, Iterable
from contextlib import asynccontextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from fixtures.doubles import ListOutput
from test_chat_servers import FAST, reading

from adapters.chat import ChatSettings
from streamer.animation import AnimationConfig
from streamer.bench.chat_server import ReplayServer, chat
from streamer.chat.commands import CorrectionCommand, parse_correction
from streamer.corrections.files import CorrectionFiles
from streamer.engine import Engine
from streamer.errors import ConfigError
from streamer.pipeline import Pipeline
from streamer.vocab import EMOTIONS

DOOR = "don't open that door don't open that door"
ON = replace(FAST, control_commands=True)


@asynccontextmanager
async def _live(pipeline: Pipeline, script: Iterable[str], folder: Path,
                settings: ChatSettings = ON) -> AsyncIterator[tuple[Engine, ListOutput, str]]:
    gate = asyncio.Event()
    lines = list(script)
    server = ReplayServer(lambda: lines, gate=gate)
    out = ListOutput()
    engine = Engine(pipeline, fps=60, animation=AnimationConfig(idle=False), outputs=[out],
                    corrections=CorrectionFiles(folder))
    async with server:
        run = asyncio.create_task(engine.run())
        try:
            async with reading(f"irc://127.0.0.1:{server.port}/#kanseitest",
                               settings=settings, control=engine) as (_, _, reports):
                await reports.wait_for("joined")
                gate.set()
                yield engine, out, f"irc:127.0.0.1:{server.port}/#kanseitest"
        finally:
            engine.stop()
            await run


async def _until(check: Any, timeout: float = 10.0) -> None:
    for _ in range(int(timeout / 0.02)):
        if check():
            return
        await asyncio.sleep(0.02)
    raise AssertionError("timed out")


def _top(analysis: Any) -> str:
    return max(EMOTIONS, key=lambda e: analysis["em"][e])


def test_the_commands_parse_and_a_bad_one_says_its_usage() -> None:
    assert parse_correction("!kansei correct surprise", "!kansei") == CorrectionCommand("surprise")
    assert parse_correction("!KANSEI correct calm 12", "!kansei") == CorrectionCommand(
        "calm", 12)
    assert parse_correction("!kansei uncorrect", "!kansei") == CorrectionCommand(undo=True)
    assert parse_correction("!kansei pause", "!kansei") is None
    assert parse_correction("correct surprise", "!kansei") is None
    with pytest.raises(ConfigError, match="expected correct EMOTION"):
        parse_correction("!kansei correct", "!kansei")
    with pytest.raises(ConfigError, match="not a line id"):
        parse_correction("!kansei correct surprise 1e9", "!kansei")


async def test_a_moderator_corrects_the_last_line_and_the_next_one_reads_so(
        pipeline: Pipeline, tmp_path: Path) -> None:
    script = [chat("viewer", DOOR),
              chat("viewer", "!kansei correct anger"),
              chat("mod", "!kansei correct surprise", badges="moderator/1")]
    async with _live(pipeline, script, tmp_path) as (engine, out, channel):
        await _until(lambda: len(out.dropped) >= 2)
        assert engine.corrections is not None
        [made] = engine.corrections.listed(channel)
        assert (made["label"], made["text"], made["source"], made["user"]) == (
            "surprise", DOOR, "chat", "mod")
        assert [e.action for e in out.corrections] == ["added"]
    assert _top(out.events[0].analysis) != "surprise"
    assert [d.reason for d in out.dropped] == ["command", "command"]


async def test_the_same_channel_reads_the_correction_at_once_and_uncorrect_takes_it_back(
        pipeline: Pipeline, tmp_path: Path) -> None:
    script = [chat("viewer", DOOR),
              chat("mod", "!kansei correct surprise", badges="moderator/1"),
              chat("viewer2", DOOR),
              chat("streamer", "!kansei uncorrect", badges="broadcaster/1"),
              chat("viewer3", DOOR),
              chat("mod", "!kansei correct surprise 99999", badges="moderator/1")]
    async with _live(pipeline, script, tmp_path) as (engine, out, channel):
        await _until(lambda: len(out.events) >= 3 and len(out.dropped) >= 3)
        assert engine.corrections is not None
        assert not engine.corrections.listed(channel)
        assert engine.corrections.refused == 1
    first, corrected, after = (e.analysis for e in out.events[:3])
    assert _top(corrected) == "surprise" and corrected["corrected"]["label"] == "surprise"
    assert "corrected" not in after and _top(after) == _top(first)
    assert [e.action for e in out.corrections] == ["added", "undone"]


async def test_without_control_commands_a_correction_is_just_a_command(
        pipeline: Pipeline, tmp_path: Path) -> None:
    script = [chat("viewer", DOOR), chat("mod", "!kansei correct surprise", badges="moderator/1"),
              chat("viewer", "so happy")]
    async with _live(pipeline, script, tmp_path, settings=FAST) as (engine, out, channel):
        await _until(lambda: len(out.events) >= 2)
        assert engine.corrections is not None and not engine.corrections.listed(channel)
    assert not out.corrections
