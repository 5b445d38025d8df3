"""Ticks that take longer than the frame period (a huge rig, a slow output, a busy machine):
the frame loop still yields to the event loop between two ticks, so other tasks, clients and
Ctrl-C are served, and it skips to the latest due frame instead of catching up in a burst.

These use the real clock on purpose: the defect was the real clock's ``sleep_until``
returning without awaiting once its deadline had passed (the fake clock always yields)."""

from __future__ import annotations

import asyncio
import itertools
import json
import time

from fixtures.doubles import KeywordAnalyser, ListOutput
from websockets.asyncio.client import connect

from adapters.ws_server import WebSocketServer, WsConfig
from streamer.animation import AnimationConfig
from streamer.contract.frame import Frame
from streamer.engine import Engine
from streamer.engine.clock import FrameClock, MonotonicClock, Tick

#: A safety net: the tick stops the clock itself after this many, so a loop that never
#: yields ends the test (failing it) instead of hanging it.
_SAFETY = 200


def _busy(seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


async def test_overrun_ticks_yield_between_them_and_a_stop_from_another_task_is_served() -> None:
    frames = FrameClock(MonotonicClock(), fps=200)  # 5 ms a frame
    ticks: list[Tick] = []
    seen: list[int] = []  # how often the other task had run when each tick began

    def on_tick(tick: Tick) -> None:
        ticks.append(tick)
        seen.append(turns)
        _busy(0.012)  # more than two periods
        if len(ticks) >= _SAFETY:
            frames.stop()

    turns = 0

    async def other() -> None:
        nonlocal turns
        while turns < 10:
            turns += 1
            await asyncio.sleep(0)
        frames.stop()

    other_task = asyncio.create_task(other())
    await asyncio.wait_for(frames.run(on_tick), 10)
    await other_task
    assert len(ticks) < _SAFETY, "the other task's stop() was served"
    assert all(b > a for a, b in itertools.pairwise(seen)), \
        "the other task ran between every two ticks"
    gaps = [b.index - a.index for a, b in itertools.pairwise(ticks)]
    assert min(gaps) >= 2, "an overrun skips ahead to the latest due frame, never a burst"
    assert all(t.skipped == g - 1 for t, g in zip(ticks[1:], gaps, strict=True))


class _SlowOutput(ListOutput):
    """An output that takes longer than a frame (a rig with thousands of parameters)."""

    def __init__(self, engine: Engine) -> None:
        super().__init__()
        self.engine = engine

    def send_frame(self, frame: Frame) -> None:
        super().send_frame(frame)
        _busy(0.025)
        if len(self.frames) >= _SAFETY:
            self.engine.stop()


async def test_a_websocket_client_is_served_while_every_tick_overruns() -> None:
    engine = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(idle=False))
    slow = _SlowOutput(engine)
    server = WebSocketServer(WsConfig(host="127.0.0.1", port=0, ping_interval=None),
                             control=engine)
    await server.start(engine.info)
    engine.outputs += [slow, server]
    task = asyncio.create_task(engine.run())
    try:
        async with connect(server.ws_url, compression=None, open_timeout=5) as ws:
            await asyncio.wait_for(ws.recv(), 5)  # hello
            frame = json.loads(await asyncio.wait_for(ws.recv(), 5))
            assert frame["type"] == "frame"
        assert len(slow.frames) < _SAFETY, "served long before the safety net"
        started = time.monotonic()
        engine.stop()
        await asyncio.wait_for(task, 2)
        assert time.monotonic() - started < 2
    finally:
        engine.stop()
        await task
        await server.close()
    assert engine.skipped > 0
