"""Engine core with a fake clock: frame grid, skipping, text -> frame, flood rule, fan-out."""

from __future__ import annotations

import asyncio
import logging
from typing import Any

import pytest
from fixtures.doubles import KeywordAnalyser, ListOutput

from streamer.animation import AnimationConfig
from streamer.contract.fanout import Fanout, FanoutClosed
from streamer.contract.frame import Frame, TextEvent
from streamer.contract.ratelimit import RateConfig
from streamer.engine import Engine, FakeClock
from streamer.engine.clock import FrameSchedule
from streamer.engine.flood import Coalescer
from streamer.errors import ConfigError, InputError


def _engine(**kw: Any) -> tuple[Engine, FakeClock, ListOutput]:
    clock, out = FakeClock(), ListOutput()
    engine = Engine(KeywordAnalyser(), clock=clock, fps=60,
                    animation=AnimationConfig(idle=False), outputs=[out], **kw)
    return engine, clock, out


def test_schedule_skips_missed_frames_instead_of_queueing() -> None:
    s = FrameSchedule(60, start=10.0)
    assert s.wake(9.99) is None
    tick = s.wake(10.001)
    assert tick is not None and tick.index == 0 and tick.skipped == 0
    assert tick.lateness == pytest.approx(0.001)
    late = s.wake(10.0 + 5.5 / 60)  # woke during frame 5's period
    assert late is not None and late.index == 5 and late.skipped == 4
    assert s.skipped_total == 4
    assert s.next_deadline == pytest.approx(10.0 + 6 / 60)


def test_bad_fps_is_a_config_error() -> None:
    with pytest.raises(ConfigError):
        FrameSchedule(0, 0.0)


async def _run_for(engine: Engine, clock: FakeClock, frames: int) -> asyncio.Task[None]:
    task = asyncio.create_task(engine.run())
    await asyncio.sleep(0)
    for _ in range(frames):
        await clock.step()
    return task


async def test_frames_arrive_on_the_grid_at_the_configured_rate() -> None:
    engine, clock, out = _engine()
    task = await _run_for(engine, clock, 60)
    engine.stop()
    await clock.step()
    await task
    seqs = [f.seq for f in out.frames]
    assert seqs[:60] == list(range(60))
    assert all(f.t == pytest.approx(f.seq / 60) for f in out.frames)
    assert engine.skipped == 0


async def test_a_stall_skips_frames_and_counts_them() -> None:
    engine, clock, out = _engine()
    task = await _run_for(engine, clock, 10)
    clock.jump(0.1)  # the loop was blocked for 100 ms
    await clock.step()
    await clock.step()
    engine.stop()
    await clock.step()
    await task
    seqs = [f.seq for f in out.frames]
    assert seqs[:10] == list(range(10))
    # 100 ms is 6 periods: frames 10..14 were never produced, 15 came next.
    assert seqs[10] - seqs[9] == 6, "jumped over the missed frames"
    assert engine.skipped == 5
    assert len(seqs) == len(set(seqs))


async def test_text_is_reflected_by_the_next_frame() -> None:
    engine, clock, out = _engine()
    task = await _run_for(engine, clock, 5)
    await clock.advance(0.004)
    accepted = engine.submit(TextEvent("so happy", source="test"))
    assert accepted is not None and accepted.id == 1
    await clock.step()
    after = out.frames[-1]
    assert after.event == 1
    assert after.au["AU12"] > 0.0
    for _ in range(30):
        await clock.step()
    assert out.frames[-1].au["AU12"] == pytest.approx(0.9, abs=0.01)
    assert out.frames[-1].emotions["happiness"] == pytest.approx(1.0, abs=0.01)
    assert out.events == [accepted]
    engine.stop()
    await clock.step()
    await task


async def test_unknown_text_is_analysed_but_leaves_the_face_alone() -> None:
    engine, clock, out = _engine()
    task = await _run_for(engine, clock, 2)
    accepted = engine.submit(TextEvent("xyzzy plugh"))
    assert accepted is not None
    for _ in range(20):
        await clock.step()
    assert all(v == 0.0 for v in out.frames[-1].au.values())
    assert out.frames[-1].event == accepted.id
    engine.stop()
    await clock.step()
    await task


async def test_oversized_text_raises_input_error_and_engine_keeps_ticking() -> None:
    engine, clock, out = _engine()
    task = await _run_for(engine, clock, 2)
    with pytest.raises(InputError):
        engine.submit(TextEvent("x" * 200))
    for _ in range(5):
        await clock.step()
    assert [f.seq for f in out.frames] == list(range(7))
    engine.stop()
    await clock.step()
    await task


def test_params_change_applies_and_bad_params_are_config_errors() -> None:
    engine, _, out = _engine()
    assert engine.set_params({"k": 4.0})["k"] == 4.0
    assert [p.params["k"] for p in out.params] == [4.0], "sent to every output"
    with pytest.raises(ConfigError):
        engine.set_params({"k": "many"})
    assert len(out.params) == 1


async def test_flood_is_rate_limited_and_coalesced_into_the_latest() -> None:
    engine, clock, out = _engine(rate=RateConfig(rate=5.0, burst=3))
    analyser = engine.analyser
    assert isinstance(analyser, KeywordAnalyser)
    task = await _run_for(engine, clock, 1)
    results = [engine.submit(TextEvent(f"msg {i}", client="a")) for i in range(50)]
    assert sum(r is not None for r in results) == 3
    # Another sender is not affected by the first one's flood.
    assert engine.submit(TextEvent("other", client="b")) is not None
    for _ in range(15):  # 0.25 s: one token back at 5/s
        await clock.step()
    assert analyser.calls == ["msg 0", "msg 1", "msg 2", "other", "msg 49"]
    assert [e.event.text for e in out.events][-1] == "msg 49"
    engine.stop()
    await clock.step()
    await task


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan"), float("inf")])
def test_rate_must_be_finite_and_positive(rate: float) -> None:
    with pytest.raises(ConfigError, match="rate must be a finite number"):
        RateConfig(rate=rate)


def test_coalescer_counts_replaced_events() -> None:
    c: Coalescer[str] = Coalescer(RateConfig(rate=1.0, burst=1), t=0.0)
    assert c.offer("a", 0.0) == "a"
    assert c.offer("b", 0.1) is None
    assert c.offer("c", 0.2) is None
    assert c.coalesced == 1
    assert c.poll(0.5) is None
    assert c.poll(1.0) == "c"


async def test_fanout_latest_wins_and_slow_subscribers_do_not_block() -> None:
    fan: Fanout[int] = Fanout()
    slow, fast = fan.subscribe(), fan.subscribe()
    got: list[int] = []
    for i in range(100):
        fan.publish(i)
        got.append(await fast.get())
    assert got == list(range(100))
    assert await slow.get() == 99, "only the newest is kept"
    assert slow.dropped == 99
    slow.close()
    assert len(fan) == 1
    with pytest.raises(FanoutClosed):
        await slow.get()


async def test_fanout_get_waits_for_the_next_item() -> None:
    fan: Fanout[str] = Fanout()
    sub = fan.subscribe()
    waiter = asyncio.create_task(sub.get())
    await asyncio.sleep(0)
    assert not waiter.done()
    fan.publish("x")
    assert await waiter == "x"
    fan.close()
    with pytest.raises(FanoutClosed):
        await sub.get()


async def test_senders_that_went_quiet_are_forgotten() -> None:
    # OSC senders get a new port per socket (oscsend), WebSocket ones a new id per
    # connection: the flood rule must not keep (and walk every tick) all it ever saw.
    engine, clock, out = _engine(rate=RateConfig(rate=5.0, burst=3))
    task = await _run_for(engine, clock, 1)
    for i in range(500):
        engine.submit(TextEvent("hi", source="osc", client=f"127.0.0.1:{40000 + i}"))
    flood = [engine.submit(TextEvent(f"msg {i}", client="a")) for i in range(10)]
    assert sum(r is not None for r in flood) == 3
    assert engine.senders == 501
    for _ in range(300):  # 5 s: every bucket full again, "a"'s pending text released
        await clock.step()
    assert engine.senders == 0
    assert out.events[-1].event.text == "msg 9"
    # A forgotten sender starts over exactly like a new one: a full burst, then coalescing.
    again = [engine.submit(TextEvent(f"again {i}", client="a")) for i in range(5)]
    assert sum(r is not None for r in again) == 3
    assert engine.senders == 1
    engine.stop()
    await clock.step()
    await task


class _BrokenOutput(ListOutput):
    def send_frame(self, frame: Frame) -> None:
        raise RuntimeError("device unplugged")


async def test_a_failing_output_is_logged_once_and_does_not_stop_the_others(
    caplog: pytest.LogCaptureFixture,
) -> None:
    engine, clock, out = _engine()
    broken = _BrokenOutput()
    engine.outputs.insert(0, broken)
    with caplog.at_level(logging.ERROR, logger="streamer.engine.engine"):
        task = await _run_for(engine, clock, 120)
        engine.stop()
        await clock.step()
        await task
    assert [f.seq for f in out.frames][:120] == list(range(120)), "the clock and others went on"
    failures = [r for r in caplog.records if "device unplugged" in (r.exc_text or "")]
    assert len(failures) == 1, "one traceback, not one per frame"
