"""The analysis queue on its own (the engine composes it): one text per sender, the newest;
at most ``max_waiting`` senders; stale texts dropped oldest first; every text that leaves
unanalysed handed to ``reject`` with its reason."""

from __future__ import annotations

from typing import Any

from streamer.contract.frame import TextEvent
from streamer.engine.analysis_queue import AnalysisQueue


def _queue(**kw: Any) -> tuple[AnalysisQueue, list[tuple[str, str]]]:
    rejected: list[tuple[str, str]] = []
    queue = AnalysisQueue(lambda e, why: rejected.append((e.text, why)), **kw)
    return queue, rejected


def test_a_senders_newer_text_replaces_its_waiting_one_and_keeps_its_place() -> None:
    queue, rejected = _queue()
    assert queue.put(("ws", "a"), TextEvent("one"), 0.0)
    assert queue.put(("ws", "b"), TextEvent("other"), 0.0)
    assert not queue.put(("ws", "a"), TextEvent("two"), 0.1), "nothing new to start"
    assert rejected == [("one", "rate")] and queue.coalesced == 1 and len(queue) == 2
    first = queue.first()
    assert first is not None and first.text == "two"
    assert queue.pop_first().text == "two" and queue.pop_first().text == "other"
    assert queue.first() is None and len(queue) == 0


def test_beyond_max_waiting_the_oldest_senders_text_is_dropped_as_busy() -> None:
    queue, rejected = _queue(max_waiting=2)
    for n in range(3):
        queue.put(("osc", str(n)), TextEvent(f"t{n}"), float(n))
    assert rejected == [("t0", "busy")] and queue.dropped == 1 and len(queue) == 2


def test_texts_that_waited_too_long_are_dropped_oldest_first_until_a_fresh_one() -> None:
    queue, rejected = _queue(max_wait=5.0)
    queue.put(("ws", "a"), TextEvent("old"), 0.0)
    queue.put(("ws", "b"), TextEvent("fresh"), 4.0)
    queue.put(("ws", "c"), TextEvent("older than b"), 0.5)
    queue.drop_stale(6.0)
    assert rejected == [("old", "busy")] and queue.stale == 1, "c waits behind a fresh b"
    assert [queue.pop_first().text for _ in range(len(queue))] == ["fresh", "older than b"]


def test_withdraw_takes_back_only_the_matching_texts() -> None:
    queue, rejected = _queue()
    for user in ("mod", "troll", "fan"):
        queue.put(("chat", user), TextEvent(f"from {user}", user=user), 0.0)
    assert queue.withdraw(lambda e: e.user == "troll") == 1
    assert rejected == [("from troll", "removed")] and len(queue) == 2
