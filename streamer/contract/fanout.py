"""Latest-wins fan-out: every subscriber sees the newest item, never a backlog.

A subscriber that reads slower than items are published simply misses the ones in between
(counted in :attr:`Subscription.dropped`); publishing is O(subscribers), never waits, and
memory per subscriber is one slot — a stalled reader cannot delay the publisher or anyone else.
"""

from __future__ import annotations

import asyncio
from typing import Generic, TypeVar

__all__ = ["Fanout", "FanoutClosed", "Subscription"]

T = TypeVar("T")


class FanoutClosed(Exception):
    """Raised by :meth:`Subscription.get` once the subscription or the fan-out is closed.

    A signal, not an error: why it stays outside :mod:`streamer.errors`' tree is written there.
    """


class Subscription(Generic[T]):
    def __init__(self, fanout: Fanout[T]) -> None:
        self._fanout = fanout
        self._slot: T | None = None
        self._ready = asyncio.Event()
        self.closed = False
        self.delivered = 0
        self.dropped = 0

    def offer(self, item: T) -> None:
        if self._slot is not None:
            self.dropped += 1
        self._slot = item
        self._ready.set()

    def poll(self) -> T | None:
        """The pending item, if any, without waiting."""
        item, self._slot = self._slot, None
        self._ready.clear()
        if item is not None:
            self.delivered += 1
        return item

    async def get(self) -> T:
        while True:
            if self._slot is not None:
                item = self.poll()
                assert item is not None
                return item
            if self.closed:
                raise FanoutClosed
            self._ready.clear()
            await self._ready.wait()

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._fanout._discard(self)
            self._ready.set()

    def __enter__(self) -> Subscription[T]:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Fanout(Generic[T]):
    def __init__(self) -> None:
        self._subs: list[Subscription[T]] = []
        self.latest: T | None = None
        self.published = 0

    def subscribe(self) -> Subscription[T]:
        sub = Subscription(self)
        self._subs.append(sub)
        return sub

    def publish(self, item: T) -> None:
        self.latest = item
        self.published += 1
        for sub in self._subs:
            sub.offer(item)

    def _discard(self, sub: Subscription[T]) -> None:
        if sub in self._subs:
            self._subs.remove(sub)

    def __len__(self) -> int:
        return len(self._subs)

    def close(self) -> None:
        for sub in list(self._subs):
            sub.close()
