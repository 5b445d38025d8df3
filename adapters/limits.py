"""Limits every listener applies to its peers: connection caps, send-queue bounds, message
budgets, and quiet accept errors.

The policies are sans-I/O (the time is a parameter) so they are tested without sockets; the
adapters (:mod:`adapters.ws_server`, :mod:`adapters.mjpeg`, :mod:`adapters.osc_in`) apply
them to real connections.

* :class:`ConnectionGate` caps the connections a listener holds. At the cap a newcomer evicts
  the oldest connection still in its request phase (a slowloris peer that never finishes its
  request is exactly that), and is refused only when every slot holds a working client.
* :class:`SendQueue` is one connection's send queue: it decides, per message, whether to write
  it, skip it (frames are latest-wins: a newer one follows), keep it until the peer catches up
  or close the connection — a peer whose queue passes the high-water mark, or that takes
  nothing for ``stall_seconds``, has stopped reading.
* :class:`MessageBudget` paces what one peer may make us do: a token bucket of its own and a
  share of one the whole listener draws from, in units where a large message costs more.
* :class:`WaitBudget` tells a slow reader from one on a busy link: how much of its time a
  writer spends waiting for the peer to drain, beyond a fair share.
* :class:`InboundBudget` bounds what one inbound stream (a peer we connected to) may cost
  per second, in messages and in CPU time spent handling them; the excess is dropped
  unparsed.
* :func:`fd_cap` keeps caps under the process's open-file limit, so ``accept()`` never meets
  ``EMFILE``; :func:`quiet_accept_errors` rate-limits asyncio's report when it does anyway.
"""

from __future__ import annotations

import asyncio
import contextlib
import enum
import logging
import math
import socket
import struct
import time
import weakref
from collections import deque
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import Any, Final, Generic, TypeVar

from streamer.contract.ratelimit import RateConfig, TokenBucket
from streamer.logs import RateLimitedLog

__all__ = [
    "ConnectionGate",
    "InboundBudget",
    "MessageBudget",
    "SendQueue",
    "SendVerdict",
    "WaitBudget",
    "cut",
    "fd_cap",
    "open_file_limit",
    "quiet_accept_errors",
]

log = logging.getLogger(__name__)

K = TypeVar("K", bound=Hashable)

#: File descriptors kept free for everything that is not a connection (model files, the
#: loop's own, the recording, DNS, logs).
FD_RESERVE: Final = 64
#: Bytes of a message that cost one more budget unit (a 64 KiB message costs 5).
UNIT_BYTES: Final = 16 * 1024


class ConnectionGate(Generic[K]):
    """At most ``limit`` connections; the oldest still-pending one gives way to a newcomer."""

    def __init__(self, limit: int) -> None:
        if limit < 1:
            raise ValueError("a connection cap must be at least 1")
        self.limit = limit
        self._pending: dict[K, None] = {}  # insertion-ordered: oldest first
        self._active: set[K] = set()
        self.refused = 0
        self.evicted = 0

    def __len__(self) -> int:
        return len(self._pending) + len(self._active)

    def admit(self, key: K) -> tuple[bool, K | None]:
        """Take ``key`` (pending its request): (admitted, the pending key it evicted)."""
        evict: K | None = None
        if len(self) >= self.limit:
            if not self._pending:
                self.refused += 1
                return False, None
            evict = next(iter(self._pending))
            del self._pending[evict]
            self.evicted += 1
        self._pending[key] = None
        return True, evict

    def activate(self, key: K) -> None:
        """``key`` finished its request phase: it is a client now, never evicted."""
        if self._pending.pop(key, False) is None:
            self._active.add(key)

    def release(self, key: K) -> None:
        self._pending.pop(key, None)
        self._active.discard(key)


class SendVerdict(enum.Enum):
    SEND = "send"  # write it now
    SKIP = "skip"  # a frame, dropped: latest-wins, a newer one follows
    QUEUED = "queued"  # a message kept in the connection's queue until the peer catches up
    CLOSE = "close"  # the peer stopped reading (see :attr:`SendQueue.reason`)


@dataclass(slots=True)
class SendQueue:
    """The send side of one connection: what to write now, keep, skip, or give up on.

    ``buffered`` is what the transport already holds for the peer. While it is at most
    ``skip_bytes`` and nothing is queued, everything is written at once. Beyond that the peer
    is *behind*: frames are skipped (it gets the newest once it drains) and other messages
    wait here, in order — the same bytes object for every peer, so a crowd of stalled
    clients costs one copy of each message, not one each. A peer is closed when its queue
    would pass ``max_bytes``, or when it has been behind for ``stall_seconds`` without taking
    anything: a slow reader keeps its connection, one that stopped reading does not. The
    transport's own fill has a hard mark too, ``skip_bytes + max_bytes``: bytes we never
    queued — the WebSocket library's answer to every ping of a peer that floods pings and
    reads nothing — count like any others.
    """

    skip_bytes: int
    max_bytes: int
    stall_seconds: float
    pending: deque[bytes] = field(default_factory=deque)
    pending_bytes: int = 0
    reason: str = ""
    #: transport bytes left waiting after our last write (less later: the peer read some)
    _level: int = 0
    #: since when the peer has been behind without taking anything (None: it is not)
    idle_since: float | None = None

    def behind(self, buffered: int) -> bool:
        return bool(self.pending) or buffered > self.skip_bytes

    def _stalled(self, buffered: int, now: float) -> bool:
        if buffered > self.skip_bytes + self.max_bytes:
            self.reason = f"not reading: more than {self.skip_bytes + self.max_bytes} bytes waiting"
            return True
        if not self.behind(buffered):
            self.idle_since = None
        elif self.idle_since is None or buffered < self._level:
            self.idle_since = now  # fell behind just now, or the peer took something
        elif now - self.idle_since >= self.stall_seconds:
            self.reason = f"not reading: took nothing for {self.stall_seconds:g} s"
            return True
        self._level = buffered
        return False

    def frame(self, buffered: int, now: float) -> SendVerdict:
        if self._stalled(buffered, now):
            return SendVerdict.CLOSE
        return SendVerdict.SKIP if self.behind(buffered) else SendVerdict.SEND

    def message(self, data: bytes, buffered: int, now: float) -> SendVerdict:
        if self._stalled(buffered, now):
            return SendVerdict.CLOSE
        if not self.behind(buffered):
            return SendVerdict.SEND
        if self.pending_bytes + len(data) > self.max_bytes:
            self.reason = f"not reading: more than {self.max_bytes} bytes waiting"
            return SendVerdict.CLOSE
        self.pending.append(data)
        self.pending_bytes += len(data)
        return SendVerdict.QUEUED

    def ready(self, buffered: int, now: float) -> list[bytes] | None:
        """Queued messages that may be written now (None: close the peer)."""
        if self._stalled(buffered, now):
            return None
        out = []
        while self.pending and buffered <= self.skip_bytes:
            data = self.pending.popleft()
            self.pending_bytes -= len(data)
            buffered += len(data)
            out.append(data)
        return out

    def wrote(self, buffered: int) -> None:
        """The transport's fill right after a write (so later reads show as progress)."""
        self._level = buffered

    def clear(self) -> None:
        self.pending.clear()
        self.pending_bytes = 0


class MessageBudget:
    """What one peer may send: its own bucket and the listener-wide ``shared`` one."""

    def __init__(self, own: RateConfig, shared: TokenBucket, shared_rate: float,
                 now: float) -> None:
        self._own = TokenBucket(own, now)
        self._own_rate = own.rate
        self._shared = shared
        self._shared_rate = shared_rate

    @staticmethod
    def cost(size: int) -> int:
        """Budget units of a message of ``size`` bytes."""
        return 1 + size // UNIT_BYTES

    def wait(self, size: int, now: float) -> float:
        """Seconds to wait before a message of ``size`` bytes may be handled; 0 means now,
        and its cost has been taken from both buckets."""
        units = self.cost(size)
        short_own = units - self._own.available(now)
        short_shared = units - self._shared.available(now)
        if short_own <= 0 and short_shared <= 0:
            self._own.take(now, units)
            self._shared.take(now, units)
            return 0.0
        return max(short_own / self._own_rate, short_shared / self._shared_rate, 0.001)


@dataclass(slots=True)
class WaitBudget:
    """Time spent waiting for one peer to take its data, as a leaky bucket: every wait adds
    its seconds, and ``leak`` seconds drain away per second of wall time. A peer that keeps
    us waiting more than ``leak`` of the time (it reads slower than we send) fills the bucket
    past ``limit``; one that catches up now and then never does."""

    limit: float
    leak: float = 0.5
    debt: float = 0.0
    _last: float | None = None

    def waited(self, seconds: float, now: float) -> bool:
        """A wait of ``seconds`` just ended at ``now``; whether the budget is spent."""
        if self._last is not None:
            self.debt = max(0.0, self.debt - self.leak * (now - self._last))
        self._last = now
        self.debt += max(0.0, seconds)
        return self.debt > self.limit


class InboundBudget:
    """What one inbound stream (a peer we connected to) may make us do: at most ``messages``
    messages per ``window``, and ``seconds`` of work per ``window`` on average. Over either,
    :meth:`admit` says no (the caller drops the message before parsing it) and counts it;
    once as many have been dropped in a window as were taken, :meth:`pause` says how long to
    stop reading — dropping costs little, but reading a flood still costs its framing, so a
    peer sending more than twice the budget is held back by TCP instead.

    The work is measured by :meth:`work` with the thread's CPU clock, never more than the
    wall time between its ends (Windows counts thread time in 15.6 ms ticks): time other
    processes ran while a message was handled is not the peer's doing. It is kept as a
    bucket that holds ``burst`` seconds (by default one second's allowance) and refills at
    the budget's rate, and a message is taken while the bucket is not empty: one handling
    that happens to be slow (a garbage collection, a cache-cold machine) goes into the
    bucket's reserve instead of dropping the peer's next messages, while a peer whose
    messages keep costing more than the rate is held to it."""

    def __init__(self, messages: int, seconds: float, window: float = 1.0, *,
                 burst: float | None = None,
                 cpu: Callable[[], float] = time.thread_time,
                 wall: Callable[[], float] = time.perf_counter) -> None:
        if messages < 1 or seconds <= 0.0 or window <= 0.0 or (
                burst is not None and not burst > 0.0):
            raise ValueError("an inbound budget needs messages >= 1 and positive seconds")
        self.messages = messages
        self.seconds = seconds
        self.window = window
        self.rate = seconds / window  # seconds of work per second
        self.burst = max(seconds, self.rate) if burst is None else burst
        self.dropped = 0
        self._start = -math.inf
        self._taken = 0
        self._dropped_now = 0
        self._work = _Work(self, cpu, wall)
        self._level = self.burst
        self._refilled: float | None = None

    def _roll(self, now: float) -> None:
        if now - self._start >= self.window:
            self._start = now
            self._taken = 0
            self._dropped_now = 0
        if self._refilled is not None and now > self._refilled:
            self._level = min(self.burst, self._level + (now - self._refilled) * self.rate)
        if self._refilled is None or now > self._refilled:
            self._refilled = now

    def admit(self, now: float) -> bool:
        """Whether one more message may be handled now (if not, it was counted as dropped)."""
        self._roll(now)
        if self._taken >= self.messages or self._level <= 0.0:
            self.dropped += 1
            self._dropped_now += 1
            return False
        self._taken += 1
        return True

    def work(self) -> _Work:
        """``with budget.work(): handle(message)`` charges the handling's CPU time."""
        return self._work

    def spent(self, seconds: float) -> None:
        """Handling the last admitted message took ``seconds`` of work."""
        self._level -= max(0.0, seconds)

    def pause(self, now: float) -> float:
        """Seconds to stop reading now (0: read on)."""
        if self._dropped_now < self.messages:
            return 0.0
        return max(0.0, self._start + self.window - now)


class _Work:
    """The context manager of :meth:`InboundBudget.work` (one per budget: no allocation
    per message)."""

    __slots__ = ("_budget", "_cpu", "_cpu0", "_wall", "_wall0")

    def __init__(self, budget: InboundBudget, cpu: Callable[[], float],
                 wall: Callable[[], float]) -> None:
        self._budget = budget
        self._cpu = cpu
        self._wall = wall
        self._cpu0 = self._wall0 = 0.0

    def __enter__(self) -> None:
        self._wall0 = self._wall()
        self._cpu0 = self._cpu()

    def __exit__(self, *exc: object) -> None:
        self._budget.spent(min(self._cpu() - self._cpu0, self._wall() - self._wall0))


def cut(transport: asyncio.WriteTransport) -> None:
    """Drop a connection now, with everything still queued for it — in our buffers and in
    the kernel's. A plain close would leave the kernel sending the queued bytes to a peer
    that does not read (an orphan socket for minutes); a zero linger makes it a reset."""
    sock = transport.get_extra_info("socket")
    if sock is not None:
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    transport.abort()


def open_file_limit() -> int | None:
    """The soft open-file limit, raised to the hard one first where the OS allows (None:
    the OS has no such limit, Windows)."""
    try:
        import resource
    except ImportError:  # Windows: no RLIMIT_NOFILE; sockets are not capped that way
        return None
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    want = 65536 if hard == resource.RLIM_INFINITY else min(hard, 65536)
    if soft != resource.RLIM_INFINITY and soft < want:
        try:
            resource.setrlimit(resource.RLIMIT_NOFILE, (want, hard))
            soft = want
        except (ValueError, OSError):
            pass
    return None if soft == resource.RLIM_INFINITY else int(soft)


def fd_cap(configured: int, share: float, what: str) -> int:
    """``configured``, lowered so this listener's ``share`` of the open-file limit (less a
    reserve) is never exceeded; the lowering is logged once."""
    limit = open_file_limit()
    if limit is None:
        return configured
    room = max(8, int((limit - FD_RESERVE) * share))
    if room < configured:
        log.warning("%s: at most %d connections (the open-file limit is %d; raise it with "
                    "`ulimit -n` to allow more)", what, room, limit)
        return room
    return configured


_ACCEPT_ERROR: Final = "socket.accept() out of system resource"
#: Quiet seconds after which accept errors count as a new burst (and are logged again).
BURST_GAP: Final = 10.0
_QUIETED: Final[weakref.WeakSet[asyncio.AbstractEventLoop]] = weakref.WeakSet()


class _Bursts:
    """One log line per burst of errors (a new burst starts after ``BURST_GAP`` quiet
    seconds), then one in 10,000 while it lasts."""

    def __init__(self) -> None:
        self._last = -math.inf
        self._log = self._fresh()

    @staticmethod
    def _fresh() -> RateLimitedLog:
        return RateLimitedLog(log, "cannot accept connections", first=1, every=10_000)

    def __call__(self, now: float, reason: str) -> None:
        if now - self._last > BURST_GAP:
            self._log = self._fresh()
        self._last = now
        self._log("%s", reason)


def quiet_accept_errors(loop: asyncio.AbstractEventLoop) -> None:
    """Make asyncio's accept-error report (one traceback per failed ``accept()``, hundreds a
    second when the process is out of file descriptors) one line per burst."""
    if loop in _QUIETED:
        return
    previous = loop.get_exception_handler()
    bursts = _Bursts()

    def handler(the_loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
        if context.get("message") == _ACCEPT_ERROR:
            exc = context.get("exception")
            bursts(the_loop.time(), str(getattr(exc, "strerror", None) or exc))
            return
        if previous is not None:
            previous(the_loop, context)
        else:
            the_loop.default_exception_handler(context)

    loop.set_exception_handler(handler)
    _QUIETED.add(loop)
