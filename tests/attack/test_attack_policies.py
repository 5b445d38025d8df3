"""The sans-I/O parts of the limits, with the time as a parameter: connection caps, send
queues, message budgets, the OSC datagram walker and the nesting check."""

from __future__ import annotations

import struct

import pytest
from attack.battery import attacks as attack

from adapters.limits import ConnectionGate, InboundBudget, MessageBudget, SendQueue, SendVerdict
from streamer import checks
from streamer.contract.ratelimit import RateConfig, TokenBucket
from streamer.errors import ConfigError, ProtocolError
from streamer.wire import osc


def test_the_gate_evicts_the_oldest_pending_and_refuses_only_when_all_are_clients() -> None:
    gate: ConnectionGate[str] = ConnectionGate(3)
    assert gate.admit("a") == (True, None)
    assert gate.admit("b") == (True, None)
    gate.activate("a")  # a finished its request: a client now
    assert gate.admit("c") == (True, None)
    assert gate.admit("d") == (True, "b"), "the oldest still pending gives way"
    gate.activate("c")
    gate.activate("d")
    assert gate.admit("e") == (False, None), "every slot holds a client"
    assert (gate.refused, gate.evicted) == (1, 1)
    gate.release("a")
    assert gate.admit("e") == (True, None) and len(gate) == 3


def _queue() -> SendQueue:
    return SendQueue(skip_bytes=100, max_bytes=1000, stall_seconds=2.0)


def test_a_peer_that_keeps_up_gets_everything_at_once() -> None:
    q = _queue()
    assert q.frame(0, 0.0) is SendVerdict.SEND
    assert q.message(b"x" * 50, 50, 0.1) is SendVerdict.SEND
    assert q.frame(100, 0.2) is SendVerdict.SEND


def test_behind_frames_are_skipped_and_messages_kept_in_order_until_it_drains() -> None:
    q = _queue()
    assert q.frame(150, 0.0) is SendVerdict.SKIP
    assert q.message(b"one", 150, 0.1) is SendVerdict.QUEUED
    assert q.message(b"two", 150, 0.2) is SendVerdict.QUEUED
    assert q.frame(0, 0.3) is SendVerdict.SKIP, "queued messages go before any frame"
    assert q.ready(0, 0.3) == [b"one", b"two"]
    assert q.frame(6, 0.4) is SendVerdict.SEND


def test_a_peer_that_takes_nothing_is_closed_after_stall_seconds() -> None:
    q = _queue()
    assert q.frame(150, 0.0) is SendVerdict.SKIP
    assert q.frame(150, 1.9) is SendVerdict.SKIP
    assert q.frame(150, 2.0) is SendVerdict.CLOSE
    assert "took nothing for 2 s" in q.reason


def test_a_slow_reader_that_takes_something_keeps_its_connection() -> None:
    q = _queue()
    buffered = 900
    for step in range(50):  # behind for 5 s, but reading a little every 0.1 s
        buffered -= 10
        assert q.frame(buffered, step * 0.1) is SendVerdict.SKIP
        q.message(b"m", buffered, step * 0.1)
    assert q.idle_since is not None and 4.9 - q.idle_since < 2.0


def test_a_transport_over_the_hard_mark_is_closed_whatever_filled_it() -> None:
    q = _queue()
    assert q.frame(1100, 0.0) is SendVerdict.SKIP
    assert q.frame(1101, 0.01) is SendVerdict.CLOSE, "PONGs we never queued count too"
    assert "more than 1100 bytes waiting" in q.reason
    q = _queue()
    assert q.message(b"m", 5000, 0.0) is SendVerdict.CLOSE
    assert _queue().ready(5000, 0.0) is None


def test_a_queue_over_its_high_water_mark_is_closed() -> None:
    q = _queue()
    for _ in range(3):
        assert q.message(b"x" * 300, 500, 0.0) is SendVerdict.QUEUED
    assert q.message(b"x" * 300, 500, 0.0) is SendVerdict.CLOSE
    assert "more than 1000 bytes" in q.reason
    q.clear()
    assert q.pending_bytes == 0 and not q.pending


def test_the_budget_paces_one_peer_and_shares_a_cap_among_all() -> None:
    shared = TokenBucket(RateConfig(10.0, 10), 0.0)
    a = MessageBudget(RateConfig(5.0, 5), shared, 10.0, 0.0)
    b = MessageBudget(RateConfig(5.0, 5), shared, 10.0, 0.0)
    assert [a.wait(10, 0.0) for _ in range(5)] == [0.0] * 5
    assert a.wait(10, 0.0) == pytest.approx(0.2), "its own burst is spent: one more per 0.2 s"
    assert [b.wait(10, 0.0) for _ in range(5)] == [0.0] * 5
    assert b.wait(10, 0.0) > 0, "and the shared bucket is empty too"
    assert MessageBudget.cost(64 * 1024) == 5, "a large message costs more"


def _bundle(*elements: bytes, timetag: bytes = bytes(7) + b"\x01") -> bytes:
    return b"#bundle\x00" + timetag + b"".join(struct.pack(">i", len(e)) + e for e in elements)


@pytest.mark.parametrize("data, error", [
    (b"#bundle\x00" + bytes(8) + struct.pack(">i", -8), "size -8"),
    (b"#bundle\x00" + bytes(8) + struct.pack(">i", 0), "size 0"),
    (b"#bundle\x00" + bytes(8) + struct.pack(">i", 6) + b"/a\x00\x00,\x00", "size 6"),
    (b"#bundle\x00" + bytes(8) + struct.pack(">i", 400), "size 400"),
    (attack.deep_bundle(2500), "nested deeper than 8"),
    (_bundle(*[attack.osc_message("/kansei/text", "x")] * 65), "more than 64"),
    (_bundle(b"junk"), "neither a message nor a bundle"),
    (b"#bund", "not an OSC packet"),
    (b"\x00garbage", "not an OSC packet"),
    (b"/kansei/text\x00\x00\x00\x00,b\x00\x00" + struct.pack(">i", 4) + b"abcd",
     "unsupported argument type 'b'"),
    (b"/kansei/text\x00\x00\x00\x00" + b",zzzzzz\x00", "unsupported argument type 'z'"),
])
def test_the_osc_walker_refuses_bad_datagrams_in_one_pass(data: bytes, error: str) -> None:
    with pytest.raises(ProtocolError, match=error):
        osc.parse_packet(data)


def test_the_osc_walker_reads_nested_bundles_in_order() -> None:
    one, two = attack.osc_message("/kansei/text", "one"), attack.osc_message("/kansei/text", "two")
    data = _bundle(one, _bundle(two, _bundle(one)), two)
    assert [m.params[0] for m in osc.parse_packet(data)] == ["one", "two", "one", "two"]
    assert osc.decode_text_packet(attack.deep_bundle(7)) == [osc.OscText("deep")]
    assert osc.auth_token(osc.parse_packet(_bundle(
        attack.osc_message("/kansei/auth", "tok"), one))) == "tok"


def test_nesting_is_checked_without_recursion() -> None:
    deep: list[object] = []
    node = deep
    for _ in range(100_000):
        child: list[object] = []
        node.append(child)
        node = child
    with pytest.raises(ConfigError, match="deeper than 32"):
        checks.nesting(deep, "x", 32)
    assert checks.nesting({"a": [1, {"b": 2}]}, "x", 3) == {"a": [1, {"b": 2}]}


def test_a_library_logger_writes_each_repeated_line_a_few_times(
        caplog: pytest.LogCaptureFixture) -> None:
    import logging

    from streamer.logs import RateLimitedLogger

    quiet = RateLimitedLogger(logging.getLogger("test.quiet"), first=3, every=100)
    with caplog.at_level(logging.INFO, logger="test.quiet"):
        for i in range(1000):
            quiet.warning("skipped broadcast to %s", i)
        quiet.info("another line")
    lines = [r.getMessage() for r in caplog.records if r.name == "test.quiet"]
    assert len(lines) == 3 + 10 + 1, lines  # 1-3, then 100, 200, ... 1000, then the other
    assert lines[2].endswith("[3 so far; 1 in 100 is logged]")
    assert lines[-1] == "another line"


def test_a_log_budget_caps_several_logs_whatever_the_rate(
        caplog: pytest.LogCaptureFixture) -> None:
    import logging

    from streamer.logs import LogBudget, RateLimitedLog

    now = [0.0]
    budget = LogBudget(20, clock=lambda: now[0])
    logger = logging.getLogger("test.budget")
    bad = RateLimitedLog(logger, "bad", first=5, every=1000, budget=budget)
    flood = RateLimitedLog(logger, "flood", first=3, every=1000, budget=budget)
    with caplog.at_level(logging.WARNING, logger="test.budget"):
        for step in range(60_000):  # a minute of 1,000 bad lines and 1,000 floods a second
            now[0] = step / 1000
            bad("line %d", step)
            flood("%d dropped", 500, occurrences=500)
    lines = [r.getMessage() for r in caplog.records if r.name == "test.budget"]
    # One in 1,000 of each would be 60 + 30,000 lines; the budget: 20, then 20 a minute.
    assert 20 <= len(lines) <= 41, len(lines)
    assert bad.count == 60_000 and flood.count == 30_000_000, "everything counted"
    assert budget.withheld > 0
    # A batch counts as its occurrences: the third flood line crossed 1,000 lines.
    assert lines[1].startswith("flood (500 so far; from now on 1 in 1000 is logged)")


def test_accept_errors_are_one_line_per_burst(caplog: pytest.LogCaptureFixture) -> None:
    import asyncio
    import errno
    import logging

    from adapters.limits import BURST_GAP, quiet_accept_errors

    loop = asyncio.new_event_loop()
    now = [100.0]
    loop.time = lambda: now[0]  # type: ignore[method-assign]
    try:
        quiet_accept_errors(loop)
        quiet_accept_errors(loop)  # idempotent
        context = {"message": "socket.accept() out of system resource",
                   "exception": OSError(errno.EMFILE, "Too many open files")}
        with caplog.at_level(logging.WARNING, logger="adapters.limits"):
            for _ in range(5000):
                loop.call_exception_handler(context)
            now[0] += BURST_GAP + 1
            for _ in range(5000):
                loop.call_exception_handler(context)
        lines = [r.getMessage() for r in caplog.records if r.name == "adapters.limits"]
        assert len(lines) == 2 and all("Too many open files" in line for line in lines)
    finally:
        loop.close()


def test_a_wait_budget_cuts_a_peer_that_keeps_us_waiting_most_of_the_time() -> None:
    from adapters.limits import WaitBudget

    keeps_up = WaitBudget(2.0)
    t = 0.0
    for _ in range(1000):  # waits 40 % of the time, for ever: under the 50 % leak
        t += 0.4
        assert not keeps_up.waited(0.4, t)
        t += 0.6
        assert not keeps_up.waited(0.0, t)
    slow = WaitBudget(2.0)
    t, cycles = 0.0, 0
    while not slow.waited(0.9, t + 0.9):  # waits 90 % of the time
        t += 1.0
        cycles += 1
    assert cycles == 3  # 0.9 s, then 0.4 s more a second: past 2 s in the fourth


def test_an_inbound_budget_drops_the_excess_then_pauses_reading() -> None:
    from adapters.limits import InboundBudget

    budget = InboundBudget(messages=10, seconds=0.05)
    assert [budget.admit(0.0) for _ in range(12)] == [True] * 10 + [False] * 2
    assert budget.dropped == 2 and budget.pause(0.1) == 0.0
    for _ in range(8):
        budget.admit(0.2)
    assert budget.pause(0.2) == pytest.approx(0.8)  # as many dropped as taken: stop reading
    assert budget.admit(1.0) and budget.pause(1.0) == 0.0  # a new second
    budget.spent(0.06)  # one slow message spends the time budget (and 0.01 s more)
    assert not budget.admit(1.1) and budget.dropped == 11
    assert budget.admit(1.3)  # refilled at 0.05 s a second


class _Clocks:
    """A thread's CPU clock and the wall clock, moved by the test."""

    def __init__(self) -> None:
        self.cpu_now = 0.0
        self.wall_now = 0.0

    def cpu(self) -> float:
        return self.cpu_now

    def wall(self) -> float:
        return self.wall_now


def _handle(budget: InboundBudget, clocks: _Clocks, cpu: float, wall: float) -> bool:
    """One message at the wall clock's time: admitted? If so it costs ``cpu`` seconds of
    this thread's time over ``wall`` seconds."""
    if not budget.admit(clocks.wall_now):
        clocks.wall_now += 0.0001
        return False
    with budget.work():
        clocks.cpu_now += cpu
        clocks.wall_now += wall
    return True


def test_an_inbound_budget_charges_the_threads_cpu_not_the_time_others_ran() -> None:
    # A loaded machine: every handling takes 30 ms of wall time (the thread was preempted)
    # for 0.2 ms of its own work. The wall-clock budget (VTS's: 10 ms of work a tenth of a
    # second) dropped the next reply after one such handling; the CPU clock charges 0.2 ms.
    clocks = _Clocks()
    budget = InboundBudget(100, 0.01, 0.1, cpu=clocks.cpu, wall=clocks.wall)
    assert all(_handle(budget, clocks, cpu=0.0002, wall=0.03) for _ in range(1000))
    assert budget.dropped == 0
    # Wall time alone, no CPU at all: nothing is charged.
    assert all(_handle(budget, clocks, cpu=0.0, wall=1.0) for _ in range(50))
    # Windows counts thread time in 15.6 ms ticks: a handling is never charged more than
    # the wall time it took.
    clocks = _Clocks()
    budget = InboundBudget(100, 0.01, 0.1, cpu=clocks.cpu, wall=clocks.wall)
    assert all(_handle(budget, clocks, cpu=0.0156 if n % 50 == 0 else 0.0, wall=0.002)
               for n in range(1000))


def test_one_slow_handling_does_not_drop_the_next_messages_but_a_costly_stream_is_held(
        ) -> None:
    # A full garbage collection in the middle of VTS's answers to the token flow: 40 ms
    # of CPU for one message, four times a tenth of a second's allowance. It is taken
    # from the reserve (a second's allowance); the answers right after it are handled.
    clocks = _Clocks()
    budget = InboundBudget(100, 0.01, 0.1, cpu=clocks.cpu, wall=clocks.wall)
    assert _handle(budget, clocks, cpu=0.0005, wall=0.0005)
    assert _handle(budget, clocks, cpu=0.04, wall=0.04)
    assert all(_handle(budget, clocks, cpu=0.0005, wall=0.0005) for _ in range(5))
    # A peer whose every message costs 5 ms is held to 0.1 s of work a second: over 10 s,
    # the rate's share plus the reserve plus the message that went over it.
    clocks = _Clocks()
    budget = InboundBudget(100, 0.01, 0.1, cpu=clocks.cpu, wall=clocks.wall)
    while clocks.wall_now < 10.0:
        _handle(budget, clocks, cpu=0.005, wall=0.005)
        clocks.wall_now += 0.001  # the peer sends one every 6 ms
    assert budget.dropped > 0
    assert clocks.cpu_now <= 0.1 * 10.0 + budget.burst + 0.005
    assert clocks.cpu_now >= 0.1 * 10.0  # and it gets all of it
