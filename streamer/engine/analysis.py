"""Where text is analysed: beside the frame loop, never inside it.

Analysing a line costs 0.1–2 ms, a 1,000-character text ~7.5 ms, a 10,000-character text
~70 ms; done inside the event loop it delays every frame behind it. A :class:`Worker` runs
each analysis elsewhere and hands the result back to the loop:

:class:`ThreadWorker` (``kansei serve``'s default)
    a thread of the same process. The analysis is mostly Python, so it holds the
    interpreter lock while it runs, and the frame clock, waking up, waits for it; the worker
    therefore lowers the switch interval to 0.5 ms, and the engine starts its texts only
    inside a :class:`FrameBudget` — a share of each frame period right after the frame — so
    the lock is free when the next frame is due. Measured (``kansei bench engine``): with
    the worker busy all the time this keeps frames several milliseconds closer to idle, for
    fewer texts analysed per second — a busy channel makes texts wait and coalesce (one per
    sender), not frames.
:class:`ProcessWorker` (``kansei serve --analysis process``)
    a child process holding the model: no lock shared with the frame loop and a second
    core for analysis, for the child's memory (~150 MB).
:class:`InlineWorker`
    runs the job at once in the caller — for core tests with a fake clock, and for tools
    that have no loop.

A worker has a ``capacity`` (jobs it runs at once); the engine keeps everything else waiting
in its own bounded, per-sender-coalesced queue, so a flood can only make texts wait or merge,
never pile up work.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import dataclasses
import functools
import logging
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Final, Protocol

from streamer import pieces
from streamer.animation.target import ExpressionLike
from streamer.errors import ConfigError

if TYPE_CHECKING:
    from multiprocessing.context import BaseContext

__all__ = [
    "BUDGET_SHARE",
    "HOLD_LIMIT",
    "MIN_WINDOW",
    "SHORT_TEXT",
    "WORKERS",
    "Analyser",
    "Expression",
    "FrameBudget",
    "InlineWorker",
    "Outcome",
    "ProcessWorker",
    "ThreadWorker",
    "Worker",
    "params_dict",
]

log = logging.getLogger(__name__)

#: A job's result, or the exception it raised.
Outcome = Any
#: Share of each frame period, after the frame, in which a thread worker may start texts.
BUDGET_SHARE: Final = 0.6
#: Worker kinds ``kansei serve --analysis`` offers.
WORKERS: Final = ("thread", "process")
#: A text's fixed cost, in characters' worth, in the budget's cost estimate.
_BASE_CHARS: Final = 64
#: Texts up to this many characters (a chat line, ~1–2 ms of analysis) start at once even
#: after a budget window; longer ones wait for the next. By length, not by the cost
#: estimate: that is learned from wall time, which a busy loop inflates several times for
#: short texts (measured: 4–12 ms estimated for 40-character lines while a viewer
#: connected) — and a chat line that waits is replaced by its sender's next one.
SHORT_TEXT: Final = 200
#: Longest an analysis thread waits at a checkpoint for the loop to release it, seconds
#: (three frame periods at 60 fps).
HOLD_LIMIT: Final = 0.05
#: Least a release lets the analysis run, seconds: a loop whose ticks all end past their
#: window (an overloaded machine, a huge rig) still gets its texts read, a little a frame.
MIN_WINDOW: Final = 0.001
#: Weight of the newest measurement in the per-character cost estimate.
_COST_SMOOTHING: Final = 0.2


class Expression(ExpressionLike, Protocol):
    def to_dict(self) -> dict[str, Any]: ...


class Analyser(Protocol):
    """What the engine needs of :class:`streamer.pipeline.Pipeline`."""

    @property
    def params(self) -> Any: ...
    def check(self, text: str) -> None:
        """:class:`~streamer.errors.InputError` for text :meth:`analyse` would refuse."""
    def analyse(self, text: str) -> Expression: ...
    def with_params(self, **changes: Any) -> Analyser: ...


def params_dict(params: Any) -> dict[str, Any]:
    """An analyser's parameters as a plain dict (they are a dataclass or a mapping)."""
    if dataclasses.is_dataclass(params) and not isinstance(params, type):
        return dataclasses.asdict(params)
    return dict(params) if isinstance(params, Mapping) else {}


class Worker(Protocol):
    @property
    def capacity(self) -> int:
        """Jobs it runs at once."""
    @property
    def frame_share(self) -> float | None:
        """Share of each frame period its jobs may start in (None: they do not compete
        with the frame loop, start them at any time)."""
    def start(self) -> None: ...
    def run(self, analyser: Analyser, text: str, done: Callable[[Outcome], None]) -> None:
        """Analyse ``text`` with ``analyser``; call ``done`` with the expression (or the
        exception) in the loop's thread."""
    def hold(self) -> None:
        """The loop is about to send a frame: jobs sharing its lock wait at their next
        :func:`~streamer.pieces.checkpoint` until :meth:`release`."""
    def release(self, seconds: float) -> None:
        """The frame is sent: jobs may go on for ``seconds`` (inf: until the next hold),
        then wait again for the next release."""
    def close(self) -> None: ...


class FrameBudget:
    """When a worker sharing the frame loop's lock may start the next text (pure: times are
    passed in, in engine clock seconds).

    After each frame the window opens until ``share`` of the period before the next one.
    A text starts if its estimated cost fits in what is left; the first text of a window
    always starts (so a text longer than any window still runs, and the queue moves). After
    the window only a chat line (:data:`SHORT_TEXT`) starts; a longer text waits for the
    window the next frame opens instead of holding the lock through that frame (measured:
    most frames the bursts made late were such texts, started late in a frame period).
    Where no frame has come for a whole period (before the first, or the engine resting)
    nothing competes for the lock, and texts start one at a time. The estimate is a cost per
    character (plus a fixed part) learned from the texts analysed.
    """

    def __init__(self, share: float, period: float) -> None:
        if not (0.0 < share <= 1.0 and math.isfinite(period) and period > 0.0):
            raise ConfigError(f"frame share must be in (0, 1], got {share}")
        self.share = share
        self.period = period
        self._end = -math.inf
        self._deadline = -math.inf
        self._started = 0
        self.per_char = 0.0  # seconds; 0 until measured: the first texts always fit

    def open(self, next_deadline: float) -> None:
        """A frame was sent; the next one is due at ``next_deadline``."""
        self._deadline = next_deadline
        self._end = next_deadline - (1.0 - self.share) * self.period
        self._started = 0

    def left(self, now: float) -> float:
        """Seconds of the current window left at ``now`` (0 past its end)."""
        return max(self._end - now, 0.0)

    def cost(self, chars: int) -> float:
        """Estimated seconds to analyse a text of ``chars`` characters."""
        return self.per_char * (chars + _BASE_CHARS)

    def allows(self, chars: int, now: float, running: int) -> bool:
        if now > self._deadline + self.period:
            return running == 0  # no frames ticking: one text at a time
        if now <= self._end:
            return (running == 0 and self._started == 0) or now + self.cost(chars) <= self._end
        # After the window: a chat line still starts at once; a longer text waits for the
        # window the next frame opens.
        return running == 0 and chars <= SHORT_TEXT

    def started(self) -> None:
        self._started += 1

    def finished(self, chars: int, seconds: float) -> None:
        if not (math.isfinite(seconds) and seconds >= 0.0):
            return
        measured = seconds / (chars + _BASE_CHARS)
        self.per_char = measured if self.per_char == 0.0 else (
            self.per_char + _COST_SMOOTHING * (measured - self.per_char))


class InlineWorker:
    """Runs the job at once, in the caller."""

    capacity = 1
    frame_share = None

    def start(self) -> None:
        return None

    def run(self, analyser: Analyser, text: str, done: Callable[[Outcome], None]) -> None:
        try:
            result: Outcome = analyser.analyse(text)
        except Exception as exc:  # handed to the engine, which reports it
            result = exc
        done(result)

    def hold(self) -> None:
        return None

    def release(self, seconds: float) -> None:
        return None

    def close(self) -> None:
        return None


def _hand_back(loop: asyncio.AbstractEventLoop,
               done: Callable[[Outcome], None]) -> Callable[[concurrent.futures.Future[Any]],
                                                           None]:
    """A future's done-callback (any thread) that calls ``done`` in ``loop``."""

    def finished(future: concurrent.futures.Future[Any]) -> None:
        if future.cancelled():
            return
        exc = future.exception()
        outcome: Outcome = future.result() if exc is None else exc
        if not loop.is_closed():
            loop.call_soon_threadsafe(done, outcome)

    return finished


class ThreadWorker:
    """Runs jobs in ``threads`` worker threads and hands results back to the loop.

    The analysis holds the interpreter lock while it runs; when the frame clock wakes it has
    to wait for the worker to let go. CPython lets go every ``sys.getswitchinterval()``
    seconds (5 ms by default) — a third of a frame at 60 fps — so the worker lowers the
    interval to ``switch_interval`` while it is running. With ``frame_share`` the engine
    starts its texts only in that share of each frame period (:class:`FrameBudget`).

    A long text still runs through several frames. While the loop sends one, every system
    call it makes (a write per viewer) gives the lock to the analysis for up to a switch
    interval; and on a busy machine the operating system may stop the analysis thread while
    it holds the lock, so the frame clock, waking, waits for the thread's next time slice
    (measured: 58 → 35 fps with 50 speakers of 10,000-character texts at load 8, the server
    using a third of a core). So the analysis runs only in the frame window: the engine
    :meth:`hold` s the worker while it makes and sends a frame and then :meth:`release` s
    it until the window's end; outside it the analysis thread waits at its next
    :func:`~streamer.pieces.checkpoint` (a few tokens away), without the lock. A wait
    lasts ``hold_limit`` (:data:`HOLD_LIMIT`) real seconds at most; after one that times out
    (no frames: the engine rests, or stopped) the gate stays open until the next
    :meth:`hold`.
    """

    def __init__(self, threads: int = 1, switch_interval: float | None = 0.0005,
                 frame_share: float | None = BUDGET_SHARE,
                 now: Callable[[], float] = time.perf_counter,
                 hold_limit: float = HOLD_LIMIT) -> None:
        self._threads = threads
        self._hold_limit = hold_limit
        self._switch_interval = switch_interval
        self.frame_share = frame_share
        self._previous_interval: float | None = None
        self._pool: concurrent.futures.ThreadPoolExecutor | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._now = now
        self._until = math.inf  # on self._now's clock: the analysis may go on until then
        self._released = threading.Event()
        #: Checkpoints at which an analysis thread waited for the loop (for tests, benches).
        self.waits = 0

    @property
    def capacity(self) -> int:
        return self._threads

    def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._pool = concurrent.futures.ThreadPoolExecutor(
            self._threads, thread_name_prefix="kansei-analysis",
            initializer=pieces.install, initargs=(self._gate,))
        if self._switch_interval is not None:
            self._previous_interval = sys.getswitchinterval()
            sys.setswitchinterval(self._switch_interval)

    def run(self, analyser: Analyser, text: str, done: Callable[[Outcome], None]) -> None:
        if self._pool is None or self._loop is None:
            raise RuntimeError("ThreadWorker.run before start")
        self._pool.submit(analyser.analyse, text).add_done_callback(
            _hand_back(self._loop, done))

    def _gate(self) -> None:
        """A checkpoint in the analysis thread (the fast path reads a clock, no lock)."""
        if self._now() < self._until:
            return
        self.waits += 1
        self._released.clear()
        if self._now() < self._until:
            return  # released between the two reads
        if not self._released.wait(self._hold_limit):
            self._until = math.inf  # no frames come: do not wait at every checkpoint

    def hold(self) -> None:
        self._until = -math.inf

    def release(self, seconds: float) -> None:
        self._until = self._now() + max(seconds, MIN_WINDOW)
        self._released.set()

    def close(self) -> None:
        self._until = math.inf
        self._released.set()
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
        if self._previous_interval is not None:
            sys.setswitchinterval(self._previous_interval)
            self._previous_interval = None


# -- the child side of ProcessWorker (module-level: what a child process runs must pickle) --
_child: dict[str, Any] = {}


def _child_start(load: Callable[[], Analyser]) -> None:
    # Ctrl-C reaches the whole terminal's process group: the parent stops cleanly and shuts
    # the child down; the child must not die first with a traceback of its own.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    base = load()
    # Warm as serve does in its own process: a pipeline builds its speller and emoji tree
    # now, not on the first typo (seconds on a busy machine, with texts queued behind it).
    warm = getattr(base, "warm", None)
    if callable(warm):
        warm()
    else:
        base.analyse("hello")
    _child["base"] = base
    _child["by_params"] = {}


def _child_analyse(params: Mapping[str, Any], text: str, adjust: Any = None) -> Expression:
    key = tuple(sorted(params.items(), key=lambda item: item[0]))
    by_params: dict[tuple[Any, ...], Analyser] = _child["by_params"]
    analyser = by_params.get(key)
    if analyser is None:
        if len(by_params) >= 16:  # params change rarely; keep the memory bounded anyway
            by_params.clear()
        base: Analyser = _child["base"]
        analyser = by_params[key] = base.with_params(**params) if params else base
    with_adjust = getattr(analyser, "with_adjust", None)
    if adjust is None or with_adjust is None:
        return analyser.analyse(text)
    # A channel's corrections (streamer.corrections.nearest.from_file: the same object
    # while the channel's file is unchanged), and the reading says which one moved it.
    from streamer.corrections.apply import with_nudge

    adjusted: dict[tuple[int, int], tuple[Any, Any, Any]] = _child.setdefault("adjusted", {})
    made = adjusted.get((id(analyser), id(adjust)))
    if made is None or made[1] is not analyser or made[2] is not adjust:
        if len(adjusted) >= 32:
            adjusted.clear()
        made = adjusted[(id(analyser), id(adjust))] = (with_adjust(adjust), analyser, adjust)
    expr: Expression = with_nudge(made[0].analyse(text), adjust)
    return expr


def _child_ready() -> bool:
    return "base" in _child


def _context() -> BaseContext:
    # forkserver where it exists: a fork of this process (threads running, the loop's
    # sockets open) is unsafe, and spawn (Windows, macOS) re-imports from scratch anyway.
    # Imported here: a thread-worker serve need not carry multiprocessing (~1 MB).
    import multiprocessing

    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


class ProcessWorker:
    """Runs analyses in ``processes`` child processes, each loading its own analyser with
    ``load`` (a picklable callable, e.g. a :func:`functools.partial` of
    :func:`streamer.pipeline.load_pipeline`).

    Each job sends the text and the engine analyser's current parameters; the child applies
    them to its own copy (``with_params``), so params changes reach it with the next text.
    An analyser's ``adjust`` (a channel's corrections, which pickle as their folder and
    channel) goes too, and the child reads with it (``with_adjust``).
    The child loads while the engine already ticks: texts sent meanwhile wait in the queue.
    A child that dies (killed, out of memory) fails the text it held; the next text starts
    a new one, up to ``restarts`` times, then texts fail with the broken pool's error.
    """

    frame_share = None
    restarts = 3

    def __init__(self, load: Callable[[], Analyser], processes: int = 1) -> None:
        self._load = load
        self._processes = processes
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.restarted = 0
        #: Done once the child has loaded (set by :meth:`start`).
        self.ready: concurrent.futures.Future[bool] | None = None

    @property
    def capacity(self) -> int:
        return self._processes

    def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        if self._pool is not None:
            return  # started before (under another loop): the children are kept
        self._pool = concurrent.futures.ProcessPoolExecutor(
            self._processes, mp_context=_context(), initializer=_child_start,
            initargs=(self._load,))
        self.ready = self._pool.submit(_child_ready)  # starts the child now, not at 1st text

    def run(self, analyser: Analyser, text: str, done: Callable[[Outcome], None]) -> None:
        if self._pool is None or self._loop is None:
            raise RuntimeError("ProcessWorker.run before start")
        job = functools.partial(_child_analyse, params_dict(analyser.params), text,
                                getattr(analyser, "adjust", None))
        try:
            future = self._pool.submit(job)
        except concurrent.futures.BrokenExecutor as exc:
            if self.restarted >= self.restarts:
                done(exc)
                return
            self.restarted += 1
            log.warning("the analysis process died (%s); starting a new one (%d of %d)",
                        exc, self.restarted, self.restarts)
            self.close()
            self.start()
            assert self._pool is not None
            future = self._pool.submit(job)
        future.add_done_callback(_hand_back(self._loop, done))

    def hold(self) -> None:
        return None  # the child has a lock of its own

    def release(self, seconds: float) -> None:
        return None

    def submit(self, job: Callable[[], Any]) -> concurrent.futures.Future[Any]:
        """Run a picklable callable in the child (benchmarks ask it for its CPU and memory)."""
        if self._pool is None:
            raise RuntimeError("ProcessWorker.submit before start")
        return self._pool.submit(job)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
