"""The flood rule: a token bucket per sender, excess coalesced into the latest text.

Each sender (input adapter + peer) has a bucket of ``burst`` tokens refilled at ``rate``
tokens/s. An event that finds a token is taken at once. One that doesn't becomes the sender's
*pending* event, replacing any earlier pending one (so a flood costs one analysis per token,
and the face follows the newest thing said); the pending event is taken as soon as a token is
back. Pure: the time is a parameter.

:class:`FloodRule` holds one :class:`Coalescer` per sender and the order in which senders
came to hold a pending event. It is the only one to change either, and re-derives a sender's
place in that order from its coalescer after every change, so "waiting" means "holds a
pending event" by construction: a sender the idle sweep may forget is never waiting.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

from streamer.contract.ratelimit import RateConfig, TokenBucket

__all__ = ["Coalescer", "FloodRule"]

T = TypeVar("T")
K = TypeVar("K", bound=Hashable)


class Coalescer(Generic[T]):
    """Token bucket + one pending slot for one sender."""

    def __init__(self, config: RateConfig, t: float) -> None:
        self._bucket = TokenBucket(config, t)
        self._pending: T | None = None
        self.coalesced = 0

    @property
    def pending(self) -> T | None:
        """The item waiting for a token, if any."""
        return self._pending

    def offer(self, item: T, t: float) -> T | None:
        """The item if it may go now; otherwise keep it pending (replacing) and return None."""
        if self._pending is None and self._bucket.take(t):
            return item
        if self._pending is not None:
            self.coalesced += 1
        self._pending = item
        return self.poll(t)

    def idle(self, t: float) -> bool:
        """Nothing pending and a full bucket: indistinguishable from a new Coalescer, so the
        owner may forget it (senders come and go; OSC ones get a new port per socket)."""
        return self._pending is None and self._bucket.full(t)

    def poll(self, t: float) -> T | None:
        """The pending item once a token is available."""
        if self._pending is not None and self._bucket.take(t):
            item, self._pending = self._pending, None
            return item
        return None

    def withdraw(self, match: Callable[[T], bool]) -> bool:
        """Drop the pending item if ``match`` accepts it; whether it did."""
        if self._pending is not None and match(self._pending):
            self._pending = None
            return True
        return False


class FloodRule(Generic[K, T]):
    """The flood rule over many senders: a :class:`Coalescer` each, forgotten when idle."""

    def __init__(self, config: RateConfig) -> None:
        self.config = config
        self._senders: dict[K, Coalescer[T]] = {}
        # Senders holding a pending item, in the order they came to (a dict: sets are
        # hash-ordered, and the release order decides event ids). Only _note changes it.
        self._waiting: dict[K, None] = {}

    def __len__(self) -> int:
        """Senders remembered (those not back to a fresh state)."""
        return len(self._senders)

    @property
    def waiting(self) -> list[K]:
        """Senders holding a pending item, oldest first."""
        return list(self._waiting)

    def pending(self, key: K) -> T | None:
        sender = self._senders.get(key)
        return None if sender is None else sender.pending

    def _note(self, key: K, sender: Coalescer[T]) -> None:
        if sender.pending is None:
            self._waiting.pop(key, None)
        else:
            self._waiting.setdefault(key, None)

    def offer(self, key: K, item: T, t: float) -> T | None:
        """The item to go now from ``key`` (``item`` or nothing: see :meth:`Coalescer.offer`)."""
        sender = self._senders.get(key)
        if sender is None:
            sender = self._senders[key] = Coalescer(self.config, t)
        try:
            return sender.offer(item, t)
        finally:
            self._note(key, sender)

    def release(self, t: float) -> list[tuple[K, T]]:
        """Each waiting sender's pending item whose token is back at ``t``, in order; costs
        O(waiting senders), not O(senders)."""
        released = []
        for key in list(self._waiting):
            sender = self._senders[key]
            item = sender.poll(t)
            self._note(key, sender)
            if item is not None:
                released.append((key, item))
        return released

    def withdraw(self, match: Callable[[T], bool]) -> int:
        """Drop every pending item ``match`` accepts; how many."""
        removed = 0
        for key in list(self._waiting):
            sender = self._senders[key]
            removed += sender.withdraw(match)
            self._note(key, sender)
        return removed

    def forget_idle(self, t: float) -> None:
        """Drop the senders back to a fresh state (bounded memory); a waiting one never is."""
        self._senders = {k: s for k, s in self._senders.items() if not s.idle(t)}
