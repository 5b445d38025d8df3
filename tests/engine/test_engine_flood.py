"""The flood rule's bookkeeping across many senders: whatever the interleaving of submits,
ticks, sweeps of idle senders and withdrawals, a sender is remembered as waiting exactly while
it holds a pending text, and the tick never trips over it."""

from __future__ import annotations

import asyncio
import random
from typing import Any

import pytest
from fixtures.doubles import KeywordAnalyser, ListOutput

from streamer.animation import AnimationConfig
from streamer.contract.frame import TextEvent
from streamer.contract.ratelimit import RateConfig
from streamer.engine import Engine, FakeClock
from streamer.engine.clock import Tick
from streamer.engine.engine import _FORGET_EVERY
from streamer.engine.flood import FloodRule


def _engine(**kw: Any) -> tuple[Engine, FakeClock, ListOutput]:
    clock, out = FakeClock(), ListOutput()
    engine = Engine(KeywordAnalyser(), clock=clock, fps=60,
                    animation=AnimationConfig(idle=False), outputs=[out], **kw)
    return engine, clock, out


async def test_a_pending_text_handed_out_by_a_submit_leaves_no_waiting_sender_behind() -> None:
    # The red-team's crash (issue 19, row 1): a sender's text is pending; its token comes
    # back between two ticks and its next text takes it in submit() (offer() hands the
    # newest text out itself). The sender must stop counting as waiting then: the idle sweep
    # forgets it, and a tick that still looked it up raised KeyError and took the server down.
    engine, clock, out = _engine(rate=RateConfig(rate=7.0, burst=1))
    task = asyncio.create_task(engine.run())
    await asyncio.sleep(0)
    await clock.step()  # frame 0
    await clock.advance(0.004)
    senders = [f"127.0.0.{i}:9000" for i in range(2, 22)]
    for client in senders:
        assert engine.submit(TextEvent("first", source="osc", client=client)) is not None
        assert engine.submit(TextEvent("second", source="osc", client=client)) is None
    for _ in range(8):
        await clock.step()  # frames 1..8 (t = 0.133 s): no token back yet (at 0.147 s)
    await clock.advance(0.148 - 8 / 60)
    for client in senders:  # the token is back before frame 9: this text takes it at once
        assert engine.submit(TextEvent("third", source="osc", client=client)) is not None
    assert engine.senders == len(senders)
    for _ in range(_FORGET_EVERY + 4):  # past a sweep, and the ticks after it
        await clock.step()
        assert not task.done(), task.exception() if task.done() else None
    assert engine.senders == 0, "the swept senders are forgotten"
    texts = [e.event.text for e in out.events]
    assert texts.count("first") == texts.count("third") == len(senders)
    assert "second" not in texts, "coalesced into the newer text"
    engine.stop()
    await clock.step()
    await task


def test_flood_rule_a_sender_waits_exactly_while_it_holds_a_pending_item() -> None:
    rule: FloodRule[str, str] = FloodRule(RateConfig(rate=7.0, burst=1))
    assert rule.offer("a", "1", 0.0) == "1"
    assert rule.offer("a", "2", 0.01) is None
    assert rule.waiting == ["a"]
    assert rule.offer("a", "3", 0.2) == "3", "the token came back: the newest text goes"
    assert rule.waiting == []
    rule.forget_idle(10.0)
    assert len(rule) == 0
    assert list(rule.release(10.1)) == []


@pytest.mark.parametrize("seed", range(40))
def test_flood_rule_random_interleavings_keep_the_bookkeeping_consistent(seed: int) -> None:
    # Submits, ticks (release), sweeps and withdrawals in random order over a few senders
    # and random time steps; the rule's invariants hold after every step, and every text is
    # either handed out, replaced by a newer one of its sender, or withdrawn (none is lost).
    rng = random.Random(seed)
    rule: FloodRule[str, int] = FloodRule(RateConfig(rate=rng.choice([2.0, 7.0, 60.0]),
                                                     burst=rng.choice([1, 2, 5])))
    t, n = 0.0, 0
    out: set[int] = set()
    replaced: set[int] = set()
    withdrawn: set[int] = set()
    last: dict[str, int] = {}  # each sender's newest pending item, from the outside
    for _ in range(400):
        t += rng.choice([0.0, 0.001, 0.01, 0.05, 0.3, 5.0])
        action = rng.random()
        if action < 0.5:
            key = rng.choice("abcdefgh")
            n += 1
            if key in last and rule.pending(key) is not None:
                replaced.add(last.pop(key))
            got = rule.offer(key, n, t)
            if got is None:
                last[key] = n
            else:
                assert got == n
                out.add(n)
        elif action < 0.75:
            for key, item in rule.release(t):
                assert last.pop(key) == item
                out.add(item)
        elif action < 0.9:
            rule.forget_idle(t)
        else:
            odd = rule.withdraw(lambda item: item % 2 == 1)
            gone = {k: v for k, v in last.items() if v % 2 == 1}
            assert odd == len(gone)
            withdrawn |= set(gone.values())
            for k in gone:
                del last[k]
        assert set(rule.waiting) == {k for k in last}, "waiting == holding a pending item"
        assert all(rule.pending(k) == v for k, v in last.items())
    assert out | replaced | withdrawn | set(last.values()) == set(range(1, n + 1))


async def test_the_tick_releases_only_senders_with_something_pending() -> None:
    # Cost per tick is O(waiting senders), not O(every sender ever seen).
    engine, _, _ = _engine(rate=RateConfig(rate=5.0, burst=1))
    for i in range(2000):
        engine.submit(TextEvent("hi", source="osc", client=f"c{i}"))
    engine.submit(TextEvent("again", source="osc", client="c0"))
    assert engine.senders == 2000
    assert engine.pending == 1
    engine.tick(Tick(1, 1.0, 0.0, 0))
    assert engine.pending == 0


@pytest.mark.parametrize("seed", range(6))
async def test_engine_survives_random_interleavings_of_submits_ticks_sweeps_withdrawals(
    seed: int,
) -> None:
    rng = random.Random(seed)
    engine, clock, out = _engine(rate=RateConfig(rate=rng.choice([7.0, 13.0, 40.0]), burst=1))
    task = asyncio.create_task(engine.run())
    await asyncio.sleep(0)
    submitted = 0
    for _ in range(1500):  # about 3 sweeps
        roll = rng.random()
        if roll < 0.6:
            client = f"127.0.0.{rng.randrange(2, 22)}"
            engine.submit(TextEvent(f"t{submitted}", source="osc", client=client))
            submitted += 1
        elif roll < 0.65:
            engine.withdraw(lambda e: e.text.endswith("7"))
        await clock.advance(rng.choice([0.0, 0.002, 0.005, 1 / 60]))
        assert not task.done(), task.exception() if task.done() else None
    for _ in range(_FORGET_EVERY * 2):
        await clock.step()
    assert not task.done(), task.exception() if task.done() else None
    assert engine.pending == 0 and engine.senders == 0
    assert out.events
    engine.stop()
    await clock.step()
    await task
