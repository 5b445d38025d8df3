"""Engine -> Recorder, then Player -> Recorder + OSC, all on one fake clock: identical frames."""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path

import pytest
from pythonosc.osc_bundle import OscBundle

from adapters.osc_out import OscOutput
from adapters.recorder import Recorder
from streamer.animation import AnimationConfig
from streamer.contract.frame import TextEvent
from streamer.engine import Engine, FakeClock
from streamer.engine.replay import Player
from streamer.pipeline import Pipeline
from streamer.wire.recording import read_recording


async def test_recorded_session_replays_identically(pipeline: Pipeline, tmp_path: Path) -> None:
    clock = FakeClock()
    first = tmp_path / "first.jsonl"
    recorder = Recorder(first)
    engine = Engine(pipeline, clock=clock, fps=30, animation=AnimationConfig(seed=9),
                    outputs=[recorder])
    await recorder.start(engine.info)
    task = asyncio.create_task(engine.run())
    await asyncio.sleep(0)
    for step in range(90):
        if step == 10:
            engine.submit(TextEvent("so happy", source="test"))
        if step == 45:
            engine.submit(TextEvent("very sad", 0.5, source="test"))
        await clock.step()
    engine.stop()
    await clock.step()
    await task
    await recorder.close()
    original = read_recording(first)
    assert original.complete and len(original.frames) >= 90
    assert [e.event.text for e in original.events] == ["so happy", "very sad"]

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        rx.bind(("127.0.0.1", 0))
        rx.setblocking(False)
        again = tmp_path / "again.jsonl"
        outputs = [Recorder(again), OscOutput("127.0.0.1", rx.getsockname()[1])]
        replay_clock = FakeClock(start=5.0)
        player = Player(original, outputs, replay_clock, speed=2.0)
        for output in outputs:
            await output.start(original.info)
        play = asyncio.create_task(player.run())
        await asyncio.sleep(0)
        while not play.done():
            await replay_clock.step()
        assert await play == len(original.frames)
        # Half the recorded duration at speed 2.
        assert replay_clock.now() - 5.0 == pytest.approx(original.frames[-1].t / 2.0)
        for output in outputs:
            await output.close()
        bundles = []
        while True:
            try:
                bundles.append(OscBundle(rx.recv(2048)))
            except BlockingIOError:
                break
    replayed = read_recording(again)
    assert replayed.frames == original.frames
    assert replayed.events == original.events
    assert replayed.header == original.header
    assert len(bundles) == len(original.frames)
    peak = max(original.frames, key=lambda f: f.au["AU12"])
    assert peak.au["AU12"] > 0.3
