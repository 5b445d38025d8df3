"""Corrections over a real loopback WebSocket: ``correct``, ``corrections``,
``undo_correction``, and the ``correction`` message every client hears."""

from __future__ import annotations

import asyncio
import json
import socket
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fixtures.doubles import ListOutput
from fixtures.schemas import recording_validator
from test_adapters_controls import _Instant, _osc
from websockets.asyncio.client import ClientConnection, connect

from adapters.osc_in import OscInput
from adapters.recorder import Recorder
from adapters.ws_server import WebSocketServer, WsConfig
from streamer.animation import AnimationConfig
from streamer.contract.frame import TextEvent
from streamer.corrections.files import CorrectionFiles
from streamer.engine import Engine, FakeClock
from streamer.engine.analysis import InlineWorker
from streamer.engine.replay import Player
from streamer.pipeline import Pipeline
from streamer.vocab import EMOTIONS
from streamer.wire.recording import RecordingReader, read_recording

DOOR = "don't open that door don't open that door"


@asynccontextmanager
async def _serving(analyser: Any, folder: Path | None) -> AsyncIterator[WebSocketServer]:
    engine = Engine(analyser, fps=60, animation=AnimationConfig(seed=1),
                    corrections=None if folder is None else CorrectionFiles(folder))
    server = WebSocketServer(WsConfig(host="127.0.0.1", port=0), control=engine)
    await server.start(engine.info)
    engine.outputs.append(server)
    task = asyncio.create_task(engine.run())
    try:
        yield server
    finally:
        engine.stop()
        await task
        await server.close()


async def _until(ws: ClientConnection, wanted: Callable[[dict[str, Any]], bool],
                 seconds: float = 5.0) -> dict[str, Any]:
    async with asyncio.timeout(seconds):
        while True:
            msg = json.loads(await ws.recv())
            if wanted(msg):
                return msg


def _kind(kind: str) -> Callable[[dict[str, Any]], bool]:
    return lambda m: m["type"] == kind


def _top(analysis: dict[str, Any]) -> str:
    return max(EMOTIONS, key=lambda e: analysis["em"][e])


async def test_a_correction_from_a_client_changes_the_next_reading_and_can_be_undone(
        pipeline: Pipeline, tmp_path: Path) -> None:
    async with _serving(pipeline, tmp_path) as server, \
            connect(server.ws_url) as page, connect(server.ws_url) as viewer:
        await page.send(json.dumps({"type": "text", "text": DOOR}))
        first = await _until(page, _kind("analysis"))
        assert _top(first) != "surprise" and "corrected" not in first
        await page.send(json.dumps({"type": "correct", "id": first["id"], "emotion": "surprise"}))
        told = await _until(viewer, _kind("correction"))
        assert told["action"] == "added" and told["source"] == "ws"
        assert told["correction"]["label"] == "surprise" and told["correction"]["text"] == DOOR
        assert told["correction"]["channel"] == "local"
        await page.send(json.dumps({"type": "text", "text": DOOR}))
        again = await _until(page, _kind("analysis"))
        assert _top(again) == "surprise" and again["corrected"]["label"] == "surprise"
        await page.send(json.dumps({"type": "corrections"}))
        listed = await _until(page, _kind("corrections"))
        assert [c["label"] for c in listed["corrections"]] == ["surprise"]
        await page.send(json.dumps({"type": "undo_correction", "channel": "local"}))
        undone = await _until(viewer, _kind("correction"))
        assert undone["action"] == "undone" and undone["correction"]["number"] == 1
        await page.send(json.dumps({"type": "text", "text": DOOR}))
        after = await _until(page, _kind("analysis"))
        assert "corrected" not in after and _top(after) == _top(first)
    assert not CorrectionFiles(tmp_path).table("local").corrections


async def test_a_bad_correction_is_one_clear_error_reply(pipeline: Pipeline,
                                                         tmp_path: Path) -> None:
    bad = [
        ({"type": "correct", "id": 5, "text": "x", "emotion": "surprise"}, "'id'"),
        ({"type": "correct", "id": 99, "emotion": "surprise"}, "not among the last"),
        ({"type": "correct", "text": "hi", "emotion": "hungry"}, "unknown emotion"),
        ({"type": "correct", "text": "hi", "emotion": "surprise", "why": 1}, "unknown field"),
        ({"type": "correct", "id": True, "emotion": "surprise"}, "whole number"),
        ({"type": "undo_correction", "number": 3}, "no corrections to undo"),
        ({"type": "corrections", "channel": 7}, "'channel'"),
    ]
    async with _serving(pipeline, tmp_path) as server, connect(server.ws_url) as page:
        for message, says in bad:
            await page.send(json.dumps(message))
            reply = await _until(page, _kind("error"))
            assert reply["error"] == "bad_correction" and says in reply["message"], reply
        await page.send(json.dumps({"type": "text", "text": "still reading"}))
        assert (await _until(page, _kind("analysis")))["text"] == "still reading"


async def test_without_corrections_as_under_paper_mode_they_are_refused(
        pipeline: Pipeline) -> None:
    async with _serving(pipeline, None) as server, connect(server.ws_url) as page:
        await page.send(json.dumps({"type": "correct", "text": DOOR, "emotion": "surprise"}))
        reply = await _until(page, _kind("error"))
    assert reply["error"] == "bad_correction" and "--mode paper" in reply["message"]


async def test_corrections_are_recorded_and_a_replay_tells_them(pipeline: Pipeline,
                                                                tmp_path: Path) -> None:
    path = tmp_path / "session.jsonl"
    recorder = Recorder(path)
    engine = Engine(pipeline, clock=FakeClock(), worker=InlineWorker(), outputs=[recorder],
                    corrections=CorrectionFiles(tmp_path / "corrections"))
    await recorder.start(engine.info)
    first = engine.submit(TextEvent(DOOR))
    assert first is not None and engine.corrections is not None
    engine.corrections.correct("surprise", line=first.id, source="ws", user="page")
    engine.submit(TextEvent(DOOR))
    engine.corrections.undo(source="cli")
    await recorder.close()
    for line in path.read_text().splitlines():
        recording_validator().validate(json.loads(line))
    rec = read_recording(path)
    assert [(c.action, c.correction["label"], c.source) for c in rec.corrections] == [
        ("added", "surprise", "ws"), ("undone", "surprise", "cli")]
    assert rec.events[1].analysis["corrected"]["label"] == "surprise"
    out = ListOutput()
    with RecordingReader(path) as reader:
        await Player(reader, [out], _Instant()).run()
    assert [c.action for c in out.corrections] == ["added", "undone"]


async def test_osc_corrects_the_newest_local_line_or_a_line_by_id(pipeline: Pipeline,
                                                                 tmp_path: Path) -> None:
    engine = Engine(pipeline, fps=60, outputs=[out := ListOutput()],
                    corrections=CorrectionFiles(tmp_path))
    osc = OscInput("127.0.0.1", 0, control=engine)
    await osc.start(engine.submit)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.sendto(_osc("/kansei/text", DOOR), ("127.0.0.1", osc.port))
            await _settle(lambda: len(out.events) >= 1)
            sock.sendto(_osc("/kansei/text", "so tense right now"), ("127.0.0.1", osc.port))
            await _settle(lambda: len(out.events) >= 2)
            for dgram in (_osc("/kansei/correct", "calm"),
                          _osc("/kansei/correct", "surprise", out.events[0].id),
                          _osc("/kansei/correct", "surprise", 0),
                          _osc("/kansei/correct", "hungry")):
                sock.sendto(dgram, ("127.0.0.1", osc.port))
            await _settle(lambda: osc.rejected >= 2)
    finally:
        await osc.close()
    assert engine.corrections is not None
    assert [(c["text"], c["label"], c["source"]) for c in engine.corrections.listed()] == [
        ("so tense right now", "neutral", "osc"), (DOOR, "surprise", "osc")]
    assert osc.rejected == 2, "the id 0 and the unknown emotion were refused, and counted"


async def _settle(check: Callable[[], bool]) -> None:
    for _ in range(500):
        if check():
            return
        await asyncio.sleep(0.01)
    raise AssertionError("timed out")
