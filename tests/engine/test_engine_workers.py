"""Where analysis runs: the frame budget of a thread worker, a process worker, and the
engine resting while nobody watches."""

from __future__ import annotations

import asyncio
import functools
import os
import pickle
from collections.abc import Callable
from typing import Any

import pytest
from fixtures.doubles import KeywordAnalyser, ListOutput, WarmingAnalyser, WhereAnalyser, warmed

from streamer.animation import AnimationConfig
from streamer.contract.frame import TextEvent
from streamer.contract.ports import Audience
from streamer.engine import Engine, FakeClock
from streamer.engine.analysis import SHORT_TEXT, FrameBudget, ProcessWorker
from streamer.engine.clock import FrameClock, FrameSchedule, Tick
from streamer.errors import ConfigError
from streamer.pipeline import Pipeline

PERIOD = 1 / 60


def test_budget_starts_the_first_text_of_a_window_then_only_what_fits() -> None:
    budget = FrameBudget(0.5, PERIOD)
    assert budget.allows(10_000, 0.0, running=0), "before any frame: the queue still moves"
    budget.started()
    assert budget.allows(10, 0.0, running=1) is False, "no frames ticking: one at a time"
    budget.open(next_deadline=1.0)  # window ends at 1.0 - PERIOD / 2
    budget.finished(936, 0.003)  # 3 ms for 936 + 64 characters: 3 us per character
    assert budget.cost(1000 - 64) == pytest.approx(0.003)
    start = 1.0 - PERIOD
    assert budget.allows(1000 - 64, start, running=0)
    budget.started()
    assert budget.allows(1000 - 64, start + 0.003, running=1), "3 + 3 ms < 8.3 ms"
    assert not budget.allows(1000 - 64, start + 0.006, running=1), "6 + 3 ms > 8.3 ms"
    assert not budget.allows(100_000, start, running=0), "the first slot is used already"
    budget.open(next_deadline=1.0 + PERIOD)
    assert budget.allows(100_000, 1.0, running=0), "a new window: one text, however long"


def test_budget_holds_a_burst_that_arrives_just_before_a_frame() -> None:
    """The frame is near: a long text waits for it, even as the window's first (it would
    hold the interpreter lock through the frame); a chat line does not."""
    budget = FrameBudget(0.6, PERIOD)
    budget.open(next_deadline=1.0)  # window: until 1.0 - 0.4 * PERIOD
    budget.finished(1000 - 64, 0.007)  # 7 us per character
    assert not budget.allows(1000, 1.0 - 0.3 * PERIOD, running=0), "after the window"
    assert budget.allows(SHORT_TEXT, 1.0 - 0.05 * PERIOD, running=0), "a chat line: at once"
    assert not budget.allows(36, 1.0 - 0.05 * PERIOD, running=1), "one at a time"
    assert not budget.allows(SHORT_TEXT + 1, 1.0 - 0.05 * PERIOD, running=0), "longer: waits"
    budget.finished(36, 0.05)  # a busy loop inflates the estimate: a line still starts
    assert budget.allows(36, 1.0 - 0.05 * PERIOD, running=0)
    assert not budget.allows(1000, 1.0 + 0.5 * PERIOD, running=0), "the frame is late"
    assert budget.allows(1000, 1.0 + 1.5 * PERIOD, running=0), "no frame for a period: rest"
    assert not budget.allows(1000, 1.0 + 1.5 * PERIOD, running=1), "resting: one at a time"
    budget.open(next_deadline=1.0 + PERIOD)
    assert budget.allows(1000, 1.0 + 0.01 * PERIOD, running=0), "the frame opened the window"


def test_budget_learns_smoothly_and_ignores_nonsense() -> None:
    budget = FrameBudget(0.6, PERIOD)
    budget.finished(936, 0.001)
    budget.finished(936, 0.002)
    assert 0.001 < budget.cost(936) < 0.002
    before = budget.per_char
    budget.finished(936, float("nan"))
    budget.finished(936, -1.0)
    assert budget.per_char == before
    with pytest.raises(ConfigError):
        FrameBudget(0.0, PERIOD)


class _Worker:
    """A thread-like worker (it has a frame share) that the test finishes by hand."""

    capacity = 1
    frame_share = 0.5

    def __init__(self) -> None:
        self.jobs: list[tuple[str, Callable[[Any], None], Any]] = []

    def start(self) -> None:
        pass

    def run(self, analyser: Any, text: str, done: Callable[[Any], None]) -> None:
        self.jobs.append((text, done, analyser))

    def hold(self) -> None:
        pass

    def release(self, seconds: float) -> None:
        pass

    def close(self) -> None:
        pass

    def finish(self) -> None:
        text, done, analyser = self.jobs.pop(0)
        done(analyser.analyse(text))


async def test_engine_starts_texts_only_in_the_window_after_a_frame() -> None:
    clock, out, worker = FakeClock(), ListOutput(), _Worker()
    engine = Engine(KeywordAnalyser(), clock=clock, outputs=[out], worker=worker,
                    animation=AnimationConfig(idle=False))
    task = asyncio.create_task(engine.run())
    await clock.step()  # frame 0: the window runs to half a period before frame 1
    for i in range(3):
        engine.submit(TextEvent(f"happy {i}", source="osc", client=str(i)))
    assert [job[0] for job in worker.jobs] == ["happy 0"]
    await clock.advance(0.004)  # 4 ms later the first one is done: it cost 4 ms
    worker.finish()
    assert [job[0] for job in worker.jobs] == ["happy 1"], "4 + 4 ms <= 8.3 ms: fits"
    await clock.advance(0.004)
    worker.finish()
    assert worker.jobs == [], "8 + 4 ms > 8.3 ms: waits for the next frame"
    assert engine.backlog == 1
    await clock.step()  # frame 1 opens the next window
    assert [job[0] for job in worker.jobs] == ["happy 2"]
    worker.finish()
    assert [e.event.text for e in out.events] == ["happy 0", "happy 1", "happy 2"]
    engine.stop()
    await clock.step()
    await task


class _Closing(_Worker):
    """A hand-finished worker that counts the jobs it is given after it was closed (a real
    one raises: its pool is gone)."""

    def __init__(self) -> None:
        super().__init__()
        self.closed = False
        self.after_close: list[str] = []

    def run(self, analyser: Any, text: str, done: Callable[[Any], None]) -> None:
        if self.closed:
            self.after_close.append(text)
        super().run(analyser, text, done)

    def close(self) -> None:
        self.closed = True


async def test_an_analysis_that_finishes_after_the_engine_stopped_starts_no_other() -> None:
    """Stopping, the engine closes its worker; an analysis still running hands its result
    back after that (the thread finishes it), and the texts waiting behind it are not
    given to the closed worker (measured: "ThreadWorker.run before start" and its traceback
    at a Ctrl-C on a busy machine)."""
    clock, out, worker = FakeClock(), ListOutput(), _Closing()
    engine = Engine(KeywordAnalyser(), clock=clock, outputs=[out], worker=worker,
                    animation=AnimationConfig(idle=False))
    task = asyncio.create_task(engine.run())
    await clock.step()
    for i in range(2):
        engine.submit(TextEvent(f"happy {i}", source="osc", client=str(i)))
    assert [job[0] for job in worker.jobs] == ["happy 0"], "one at a time: one waits"
    engine.stop()
    await clock.step()
    await task
    assert worker.closed
    worker.finish()  # the running analysis ends after the close
    assert worker.after_close == [], "a text was given to the closed worker"


async def test_process_worker_analyses_in_a_child_with_the_engines_params() -> None:
    worker = ProcessWorker(functools.partial(WhereAnalyser))
    clock, out = FakeClock(), ListOutput()
    engine = Engine(WhereAnalyser(), clock=clock, outputs=[out], worker=worker,
                    animation=AnimationConfig(idle=False))
    task = asyncio.create_task(engine.run())
    await clock.step()
    assert worker.ready is not None
    assert await asyncio.wrap_future(worker.ready)
    child = await asyncio.wrap_future(worker.submit(os.getpid))
    assert child != os.getpid()

    async def accepted(text: str) -> str:
        count = len(out.events)
        engine.submit(TextEvent(text, source="osc", client=text))
        for _ in range(500):
            if len(out.events) > count:
                return str(out.events[-1].analysis["text"])
            await asyncio.sleep(0.01)
        raise AssertionError(f"{text!r} never came back")

    assert await accepted("so happy") == f"{child} k=10.0 so happy"
    engine.set_params({"k": 4.0})
    await clock.advance(0.2)  # params apply at the next frame
    assert await accepted("happy again") == f"{child} k=4.0 happy again"
    assert out.frames[-1].au["AU12"] == 0 or out.events[-1].id > 0
    engine.stop()
    await clock.step()
    await task


async def test_a_process_workers_child_warms_its_pipeline_before_the_first_text() -> None:
    # As serve warms its own pipeline: a speller built on the first typo instead took
    # seconds on a busy machine, with every text queued behind it.
    worker = ProcessWorker(WarmingAnalyser)
    worker.start()
    try:
        assert worker.ready is not None and await asyncio.wrap_future(worker.ready)
        assert await asyncio.wrap_future(worker.submit(warmed)) is True
        assert not warmed(), "in the child, not here"
    finally:
        worker.close()


def test_expressions_survive_pickling(paper_pipeline: Pipeline) -> None:
    for text in ("so happy", "the table is brown", "xyzzy"):
        expr = paper_pipeline.analyse(text)
        again = pickle.loads(pickle.dumps(expr))
        assert again.to_dict() == expr.to_dict() and again.gain == expr.gain
        with pytest.raises(TypeError):
            again.em["happiness"] = 1.0  # type: ignore[index]  # still read-only


def test_schedule_resume_counts_rested_frames_apart_from_skipped() -> None:
    s = FrameSchedule(60, start=0.0)
    s.wake(0.0)
    s.resume(10.5 / 60)
    assert s.next_index == 10 and s.rested_total == 9 and s.skipped_total == 0
    tick = s.wake(10.5 / 60)
    assert tick is not None and tick.index == 10 and tick.skipped == 0


async def test_frame_clock_rests_without_waking_until_woken() -> None:
    clock = FakeClock(start=0.0)
    frames = FrameClock(clock, 60)
    ticks: list[Tick] = []
    resting = [False]
    task = asyncio.create_task(frames.run(ticks.append, 0.0, resting=lambda: resting[0]))
    while len(ticks) < 2:
        await clock.step()
    resting[0] = True
    await clock.step()  # frame 2, then rest
    assert clock.next_deadline is None, "resting: no deadline to wake for"
    await clock.advance(1.0)
    assert [t.index for t in ticks] == [0, 1, 2]
    resting[0] = False
    frames.wake()
    for _ in range(10):
        if len(ticks) == 4:
            break
        await clock.step()
    assert ticks[-1].index == 62 and ticks[-1].skipped == 0 and frames.rested == 59
    frames.stop()
    await asyncio.wait_for(task, 5)


async def test_a_stop_before_run_is_not_lost() -> None:
    frames = FrameClock(FakeClock(), 60)
    frames.stop()  # Ctrl-C while serve is still starting
    await asyncio.wait_for(frames.run(lambda tick: None), 5)
    assert frames.schedule is not None and frames.schedule.next_index == 0


class _Screen(ListOutput):
    """An output with an audience that comes and goes."""

    def __init__(self) -> None:
        super().__init__()
        self.viewers = 0
        self.wake: Callable[[], None] | None = None

    @property
    def watched(self) -> bool:
        return self.viewers > 0

    def on_watched(self, wake: Callable[[], None]) -> None:
        self.wake = wake


async def test_engine_rests_while_no_output_is_watched() -> None:
    clock, screen = FakeClock(), _Screen()
    assert isinstance(screen, Audience)
    engine = Engine(KeywordAnalyser(), clock=clock, outputs=[screen], rest=True,
                    animation=AnimationConfig(idle=False))
    task = asyncio.create_task(engine.run())
    await clock.step()
    await clock.advance(2.0)
    assert screen.frames == [], "nobody watching: not one frame"
    screen.viewers = 1
    assert screen.wake is not None
    screen.wake()
    for _ in range(10):
        if len(screen.frames) == 3:
            break
        await clock.step()
    assert len(screen.frames) == 3 and engine.skipped == 0 and engine.rested >= 100
    assert screen.frames[-1].t == pytest.approx(screen.frames[-1].seq / 60)
    engine.stop()
    await clock.step()
    await task


async def test_an_output_without_an_audience_keeps_the_engine_ticking() -> None:
    clock, screen, plain = FakeClock(), _Screen(), ListOutput()
    engine = Engine(KeywordAnalyser(), clock=clock, outputs=[screen, plain], rest=True,
                    animation=AnimationConfig(idle=False))
    task = asyncio.create_task(engine.run())
    for _ in range(10):
        await clock.step()
    assert len(plain.frames) >= 9 and engine.rested == 0 and screen.frames == plain.frames
    engine.stop()
    await clock.step()
    await task


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _identifier_loaded() -> bool:
    from streamer.text.latin import shared_identifier

    return shared_identifier().loaded


async def test_serve_with_analysis_in_a_process_loads_the_model_only_in_the_child() -> None:
    import dataclasses
    import json

    from websockets.asyncio.client import connect

    from adapters.registry import for_command
    from streamer.cli.serve_cmd import analysis, serve
    from streamer.endpoint import Endpoint
    from streamer.engine.settings import load_settings
    from streamer.expression.synthesis import SynthesisParams
    from streamer.pipeline import ParamsOnly

    settings = load_settings(None, None, for_command("serve"), overrides={"analysis": "process"})
    port = _free_port()
    ws = {**settings.adapters["ws"], "listen": Endpoint("127.0.0.1", port)}
    settings = dataclasses.replace(settings, adapters={"ws": ws})
    analyser, worker = analysis(settings, SynthesisParams(k=4.0))
    assert isinstance(analyser, ParamsOnly) and isinstance(worker, ProcessWorker)
    with pytest.raises(RuntimeError):
        analyser.analyse("the parent has no model")
    server = asyncio.create_task(serve(settings, analyser, worker=worker))
    try:
        for _ in range(200):
            try:
                client = connect(f"ws://127.0.0.1:{port}/ws", compression=None)
                ws_client = await client
                break
            except OSError:
                await asyncio.sleep(0.05)
        else:
            raise AssertionError("serve never listened")
        async with ws_client:
            assert json.loads(await ws_client.recv())["params"]["k"] == 4.0
            await ws_client.send(json.dumps({"type": "text", "text": "so happy"}))
            while True:
                msg = json.loads(await asyncio.wait_for(ws_client.recv(), 60))
                if msg["type"] == "analysis":
                    break
        assert msg["words"] == ["happy"] and msg["params"]["k"] == 4.0
        assert msg["intensity"]["AU12"] > 0
        # The child loaded what serve's own thread loads with the model: the first line
        # that needs the language identifier does not wait for it.
        assert await asyncio.wrap_future(worker.submit(_identifier_loaded)) is True
    finally:
        server.cancel()
        with pytest.raises(asyncio.CancelledError):
            await server


async def test_a_dead_analysis_process_is_replaced_by_the_next_text() -> None:
    import signal

    worker = ProcessWorker(functools.partial(WhereAnalyser))
    clock, out = FakeClock(), ListOutput()
    engine = Engine(WhereAnalyser(), clock=clock, outputs=[out], worker=worker,
                    animation=AnimationConfig(idle=False))
    task = asyncio.create_task(engine.run())
    await clock.step()
    assert worker.ready is not None and await asyncio.wrap_future(worker.ready)
    first = await asyncio.wrap_future(worker.submit(os.getpid))
    os.kill(first, signal.SIGKILL)  # the out-of-memory killer, say

    async def shown(text: str) -> str | None:
        count = len(out.events)
        engine.submit(TextEvent(text, source="osc", client=text))
        for _ in range(500):
            if len(out.events) > count:
                return str(out.events[-1].analysis["text"])
            if engine.backlog == 0:
                return None  # failed and dropped (logged)
            await asyncio.sleep(0.01)
        raise AssertionError(f"{text!r} neither shown nor dropped")

    results = [await shown(f"happy {i}") for i in range(3)]
    assert results[-1] is not None, results
    second = int(results[-1].split()[0])
    assert second != first and worker.restarted == 1
    engine.stop()
    await clock.step()
    await task
