"""The analysis queue: texts waiting for a worker, the engine's global budget.

It holds at most one text per sender (a newer one replaces it, counted in
:attr:`~AnalysisQueue.coalesced`) and at most ``max_waiting`` senders (beyond that the oldest
sender's text is dropped, :attr:`~AnalysisQueue.dropped`), and a text that waited longer than
``max_wait`` seconds is dropped as stale (:attr:`~AnalysisQueue.stale`). However many
senders, sockets or datagrams, the work waiting is bounded. Senders leave in the order they
came; every text that leaves without being analysed goes to ``reject`` with its reason
(:data:`~streamer.contract.controls.REASONS`). Pure: times are parameters.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Final

from streamer.contract.frame import TextEvent
from streamer.logs import RateLimitedLog

__all__ = ["DEFAULT_MAX_WAIT", "DEFAULT_MAX_WAITING", "AnalysisQueue", "Sender"]

log = logging.getLogger(__name__)

#: Who sent a text: (source, client).
Sender = tuple[str, str]
#: Senders whose text may wait for analysis at once (the global budget).
DEFAULT_MAX_WAITING: Final = 256
#: Seconds a text may wait for analysis before it is stale and dropped: after a flood, the
#: face must not spend seconds catching up with what nobody is saying any more.
DEFAULT_MAX_WAIT: Final = 5.0


class AnalysisQueue:
    def __init__(self, reject: Callable[[TextEvent, str], None], *,
                 max_waiting: int = DEFAULT_MAX_WAITING,
                 max_wait: float = DEFAULT_MAX_WAIT) -> None:
        self._reject = reject
        self.max_waiting = max_waiting
        self.max_wait = max_wait
        self._jobs: dict[Sender, TextEvent] = {}
        self._queued_at: dict[Sender, float] = {}  # clock time of each sender's newest text
        self.dropped = 0  # texts dropped by the global budget (max_waiting)
        self.stale = 0  # texts dropped after waiting longer than max_wait
        self.coalesced = 0  # texts replaced by a newer one of their sender
        self._drop_log = RateLimitedLog(log, "analysis queue full; dropped the oldest text",
                                        first=3)
        self._stale_log = RateLimitedLog(log, "analysis queue behind; stale text dropped",
                                         first=3)

    def __len__(self) -> int:
        return len(self._jobs)

    def put(self, key: Sender, event: TextEvent, now: float) -> bool:
        """Queue ``event`` of ``key`` at clock time ``now``; False if it only replaced the
        sender's waiting text (nothing new to start)."""
        self._queued_at[key] = now
        if key in self._jobs:
            self.coalesced += 1
            self._reject(self._jobs[key], "rate")
            self._jobs[key] = event
            return False
        if len(self._jobs) >= self.max_waiting:
            oldest = next(iter(self._jobs))
            self._reject(self._take(oldest), "busy")
            self.dropped += 1
            self._drop_log("%d senders waiting; dropped %s", self.max_waiting, oldest)
        self._jobs[key] = event
        return True

    def first(self) -> TextEvent | None:
        """The text whose sender has waited longest, still queued; None if none waits."""
        return next(iter(self._jobs.values()), None)

    def pop_first(self) -> TextEvent:
        """Take :meth:`first` off the queue."""
        return self._take(next(iter(self._jobs)))

    def drop_stale(self, now: float) -> None:
        """Drop the texts that waited longer than ``max_wait`` at clock time ``now``
        (oldest first)."""
        while self._jobs:
            key = next(iter(self._jobs))
            if now - self._queued_at.get(key, now) <= self.max_wait:
                return  # a sender whose newest text is fresh keeps its place
            self._reject(self._take(key), "busy")
            self.stale += 1
            self._stale_log("waited over %g s; dropped %s", self.max_wait, key)

    def withdraw(self, match: Callable[[TextEvent], bool]) -> int:
        """Take back (reason ``removed``) every waiting text ``match`` accepts; how many."""
        removed = 0
        for key, event in list(self._jobs.items()):
            if match(event):
                self._reject(self._take(key), "removed")
                removed += 1
        return removed

    def _take(self, key: Sender) -> TextEvent:
        self._queued_at.pop(key, None)
        return self._jobs.pop(key)
