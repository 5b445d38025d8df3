"""Long texts are analysed in bounded pieces, and a thread worker's analysis waits between
pieces while the frame loop sends a frame (issue 19, row 12b: 50 speakers of
10,000-character texts).

The pieces are counted, not timed: the Python and C calls the analysis makes between two
:func:`streamer.pieces.checkpoint` s, read with :func:`sys.setprofile`."""

from __future__ import annotations

import asyncio
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any, Final

import pytest
from fixtures.doubles import KeywordAnalyser, ListOutput

from streamer import pieces
from streamer.animation import AnimationConfig
from streamer.engine import Engine, FakeClock
from streamer.engine.analysis import BUDGET_SHARE, HOLD_LIMIT, MIN_WINDOW, ThreadWorker
from streamer.pipeline import Pipeline

#: Calls between two checkpoints, at most: a piece of ~8 tokens is 500–1,000 calls.
PIECE_CALLS = 1_500
_WORDS = ("happy", "wonderful", "stream", "tonight", "amazing", "really", "thanks",
          "everyone", "for", "coming")


def _text(chars: int) -> str:
    return " ".join(_WORDS[k % len(_WORDS)] for k in range(chars // 6))[:chars]


@contextmanager
def _pieces() -> Iterator[list[int]]:
    """The sizes (calls made) of the pieces of work done inside the block."""
    sizes = [0]
    mark = pieces.checkpoint.__code__

    def count(frame: FrameType, event: str, arg: Any) -> None:
        if event == "call" and frame.f_code is mark:
            sizes.append(0)
        elif event in ("call", "c_call"):
            sizes[-1] += 1

    sys.setprofile(count)
    try:
        yield sizes
    finally:
        sys.setprofile(None)


@pytest.mark.parametrize("chars", [2_000, 10_000])
def test_a_long_text_is_analysed_in_pieces_that_do_not_grow_with_it(
        pipeline: Pipeline, chars: int) -> None:
    text = _text(chars)
    pipeline.analyse(text)  # once: lazily loaded tables are not a text's work
    with _pieces() as sizes:
        expression = pipeline.analyse(text)
    assert expression.words, "the text was read"
    assert len(sizes) > chars // 100, "checkpoints all along the text"
    assert max(sizes) <= PIECE_CALLS, sorted(sizes)[-5:]


class _Stepper:
    """An analyser whose work is ``steps`` pieces; it says how far it got."""

    def __init__(self, steps: int) -> None:
        self.params: dict[str, Any] = {}
        self.steps = steps
        self.done = 0
        self.at_first = threading.Event()

    def check(self, text: str) -> None:
        return None

    def with_params(self, **changes: Any) -> _Stepper:
        return self

    def analyse(self, text: str) -> Any:
        for _ in range(self.steps):
            self.at_first.set()
            pieces.checkpoint()
            self.done += 1
        return self.done


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


async def _finished(future: asyncio.Future[Any]) -> Any:
    return await asyncio.wait_for(future, 10)


#: A wait that only a release ends in the test's time: with HOLD_LIMIT (50 ms of real time)
#: a loaded machine could end it before the test looks (the held job then ran on).
HELD: Final = 60.0


async def test_a_held_thread_worker_waits_at_a_checkpoint_until_released() -> None:
    clock = _Clock()
    worker = ThreadWorker(now=clock, hold_limit=HELD)
    worker.start()
    try:
        analyser = _Stepper(5)
        done: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        worker.hold()
        worker.run(analyser, "x", done.set_result)
        assert await asyncio.to_thread(analyser.at_first.wait, 10)
        await asyncio.to_thread(_until, lambda: worker.waits == 1)
        assert analyser.done == 0, "held: no piece ran past the first checkpoint"
        worker.release(0.010)
        assert await _finished(done) == 5, "released: the rest ran within the window"
        assert worker.waits == 1
    finally:
        worker.close()


async def test_past_the_window_the_analysis_waits_for_the_next_frame() -> None:
    clock = _Clock()
    worker = ThreadWorker(now=clock, hold_limit=HELD)
    worker.start()
    try:
        analyser = _Stepper(3)
        done: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        worker.hold()
        worker.release(0.005)
        clock.t = 0.006  # the window has ended before the job starts
        worker.run(analyser, "x", done.set_result)
        await asyncio.to_thread(_until, lambda: worker.waits == 1)
        assert analyser.done == 0
        worker.hold()  # the next frame
        worker.release(0.005)
        assert await _finished(done) == 3
    finally:
        worker.close()


async def test_a_release_after_the_window_still_lets_the_analysis_go_a_little() -> None:
    clock = _Clock()
    worker = ThreadWorker(now=clock, hold_limit=HELD)
    worker.start()
    try:
        analyser = _Stepper(3)
        done: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        worker.hold()
        worker.run(analyser, "x", done.set_result)
        await asyncio.to_thread(_until, lambda: worker.waits == 1)
        worker.release(0.0)  # the tick ended past its window: no time left in this period
        assert await _finished(done) == 3
        assert worker.waits == 1, f"the rest ran in the MIN_WINDOW ({MIN_WINDOW} s) given"
    finally:
        worker.close()


async def test_without_frames_a_wait_ends_after_the_hold_limit_and_the_gate_stays_open(
) -> None:
    worker = ThreadWorker(now=_Clock())
    worker.start()
    try:
        analyser = _Stepper(200)
        done: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        worker.hold()  # and no release: the engine stopped mid-tick, or rests
        worker.run(analyser, "x", done.set_result)
        assert await asyncio.wait_for(done, 10 + HOLD_LIMIT) == 200
        assert worker.waits == 1, "one wait of at most HOLD_LIMIT, not one per checkpoint"
    finally:
        worker.close()


def _until(condition: Any, limit: float = 10.0) -> None:
    event = threading.Event()
    for _ in range(int(limit / 0.001)):
        if condition():
            return
        event.wait(0.001)
    raise AssertionError("condition not met")


class _Recording(ThreadWorker):
    """A thread worker (frame share) that records the engine's holds and releases."""

    def __init__(self, calls: list[tuple[str, float]]) -> None:
        super().__init__(switch_interval=None)
        self.calls = calls

    def hold(self) -> None:
        self.calls.append(("hold", 0.0))

    def release(self, seconds: float) -> None:
        self.calls.append(("release", seconds))


class _Output(ListOutput):
    def __init__(self, calls: list[tuple[str, float]]) -> None:
        super().__init__()
        self.calls = calls

    def send_frame(self, frame: Any) -> None:
        self.calls.append(("frame", frame.t))
        super().send_frame(frame)


async def test_the_engine_holds_the_worker_while_it_sends_a_frame_then_opens_the_window(
) -> None:
    calls: list[tuple[str, float]] = []
    clock = FakeClock()
    engine = Engine(KeywordAnalyser(), clock=clock, outputs=[_Output(calls)],
                    worker=_Recording(calls), animation=AnimationConfig(idle=False))
    task = asyncio.create_task(engine.run())
    await clock.step()
    await clock.step()
    engine.stop()
    await clock.step()
    await task
    names = [name for name, _ in calls]
    assert names[:3] == ["hold", "frame", "release"], names
    assert names == ["hold", "frame", "release"] * (len(names) // 3), "every frame held"
    period = 1 / 60
    assert calls[2][1] == pytest.approx(BUDGET_SHARE * period), "the window after frame 0"
