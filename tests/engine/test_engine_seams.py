"""The engine's seams: analysis beside the loop, the global analysis budget, params as
events, a stop that wakes any sleep, and stopping on loops without signal handlers."""

from __future__ import annotations

import asyncio
import signal
import sys
import threading
from pathlib import Path
from typing import Any

import pytest
from fixtures.doubles import Expr, KeywordAnalyser, ListOutput

from streamer.animation import AnimationConfig
from streamer.cli.stopping import install_stop_handlers
from streamer.contract.frame import Frame, ParamsEvent, TextEvent
from streamer.contract.ports import EngineInfo
from streamer.engine import Engine, FakeClock
from streamer.engine.analysis import ThreadWorker
from streamer.engine.replay import Player
from streamer.wire import recording


class GatedAnalyser(KeywordAnalyser):
    """Analysis that blocks (in its worker thread) until the test opens the gate."""

    def __init__(self) -> None:
        super().__init__()
        self.gate = threading.Event()
        self.started = threading.Event()

    def analyse(self, text: str) -> Expr:
        self.started.set()
        self.gate.wait(30)
        return super().analyse(text)

    def with_params(self, **changes: Any) -> GatedAnalyser:
        return self


class EventOutput(ListOutput):
    def __init__(self) -> None:
        super().__init__()
        self.got_event = asyncio.Event()

    def send_event(self, event: Any) -> None:
        super().send_event(event)
        self.got_event.set()


async def _start(engine: Engine, clock: FakeClock) -> asyncio.Task[None]:
    task = asyncio.create_task(engine.run())
    await asyncio.sleep(0)
    await clock.step()
    return task


async def _stop(engine: Engine, clock: FakeClock, task: asyncio.Task[None]) -> None:
    engine.stop()
    await clock.step()
    await task


async def test_frames_keep_coming_while_a_text_is_analysed_in_the_worker() -> None:
    clock, out, analyser = FakeClock(), EventOutput(), GatedAnalyser()
    engine = Engine(analyser, clock=clock, animation=AnimationConfig(idle=False),
                    outputs=[out], worker=ThreadWorker())
    task = await _start(engine, clock)
    assert engine.submit(TextEvent("so happy")) is None, "queued, not analysed in the loop"
    assert await asyncio.to_thread(analyser.started.wait, 10)
    before = len(out.frames)
    for _ in range(30):  # half a second of frames while the analysis is stuck
        await clock.step()
    assert len(out.frames) - before == 30 and out.events == []
    assert engine.backlog == 1
    analyser.gate.set()
    await asyncio.wait_for(out.got_event.wait(), 10)
    await clock.step()
    assert out.events[0].event.text == "so happy"
    assert out.frames[-1].event == out.events[0].id and out.frames[-1].au["AU12"] > 0
    assert engine.backlog == 0
    await _stop(engine, clock, task)


async def test_the_global_budget_bounds_waiting_texts_whatever_the_senders() -> None:
    clock, out, analyser = FakeClock(), ListOutput(), GatedAnalyser()
    engine = Engine(analyser, clock=clock, animation=AnimationConfig(idle=False),
                    outputs=[out], worker=ThreadWorker(), max_waiting=8)
    task = await _start(engine, clock)
    for i in range(500):  # 500 senders (OSC gives each socket a new port)
        engine.submit(TextEvent(f"msg {i}", source="osc", client=f"port-{i}"))
    assert engine.backlog == 8 + 1, "8 waiting + 1 running, never 500"
    assert engine.dropped == 500 - 9
    # One sender's flood coalesces into its latest text: it never takes two slots.
    for i in range(20):
        engine.submit(TextEvent(f"again {i}", source="osc", client="port-499"))
    assert engine.backlog == 9
    analyser.gate.set()
    await _stop(engine, clock, task)


async def test_params_are_checked_at_once_merged_and_applied_at_most_every_interval() -> None:
    clock, out = FakeClock(), ListOutput()
    engine = Engine(KeywordAnalyser(), clock=clock, animation=AnimationConfig(idle=False),
                    outputs=[out], params_interval=0.1)
    task = await _start(engine, clock)
    for k in range(1, 101):  # a flood of params from one client
        engine.set_params({"k": float(k)}, "ws", "ws-1")
    engine.set_params({"alpha": 20.0}, "ws", "ws-1")
    assert len(out.params) <= 1
    for _ in range(12):  # 0.2 s
        await clock.step()
    assert 1 <= len(out.params) <= 3, "coalesced, not one per message"
    last = out.params[-1]
    assert isinstance(last, ParamsEvent) and last.source == "ws"
    assert last.params["k"] == 100.0 and last.params["alpha"] == 20.0, "merged, latest wins"
    await _stop(engine, clock, task)


async def test_params_are_recorded_and_replayed(tmp_path: Path) -> None:
    info = EngineInfo(fps=60)
    frame = Frame(0, 0.0, {"AU12": 0.0}, {"happiness": 0.0})
    change = ParamsEvent(0.5, {"k": 4.0, "alpha": 18.0, "removal": "mean", "epsilon": None},
                         "osc")
    path = tmp_path / "p.jsonl"
    path.write_text("\n".join([recording.encode_header(info), recording.encode_frame(frame, info),
                               recording.encode_params(change),
                               recording.encode_end(1, 0)]) + "\n", encoding="utf-8")
    rec = recording.read_recording(path)
    assert rec.params == (ParamsEvent(0.5, change.params, "osc"),)
    out, clock = ListOutput(), FakeClock()
    player = Player(rec, [out], clock)
    playing = asyncio.create_task(player.run())
    for _ in range(5):
        await clock.advance(0.2)
    await playing
    assert [p.params["k"] for p in out.params] == [4.0]


async def test_stop_wakes_the_frame_clock_however_far_the_next_frame() -> None:
    clock = FakeClock()
    engine = Engine(KeywordAnalyser(), clock=clock, fps=0.0001,
                    animation=AnimationConfig(idle=False))
    task = asyncio.create_task(engine.run())
    await clock.step()  # frame 0; frame 1 is 10,000 s away
    await asyncio.sleep(0)
    engine.stop()
    await asyncio.wait_for(task, 5)  # without advancing the clock
    assert engine.frame_count == 1


class _NoSignalsLoop(asyncio.SelectorEventLoop):
    """Like Windows' event loops: no add_signal_handler."""

    def add_signal_handler(self, sig: int, callback: Any, *args: Any) -> None:
        raise NotImplementedError


@pytest.mark.skipif(sys.platform == "win32", reason="raise_signal(SIGTERM) ends the process")
def test_stop_handlers_work_on_a_loop_without_signal_handlers() -> None:
    loop = _NoSignalsLoop()
    stopped: list[str] = []
    previous = signal.getsignal(signal.SIGTERM)
    try:
        uninstall = install_stop_handlers(loop, lambda: stopped.append("stop"))
        assert signal.getsignal(signal.SIGTERM) is not previous, "fell back to signal.signal"
        signal.raise_signal(signal.SIGTERM)
        loop.run_until_complete(asyncio.sleep(0.01))
        assert stopped == ["stop"]
        uninstall()
        assert signal.getsignal(signal.SIGTERM) is previous
    finally:
        signal.signal(signal.SIGTERM, previous)
        loop.close()


def test_serve_stops_on_ctrl_c_on_a_loop_without_signal_handlers(pipeline: Any) -> None:
    from adapters.registry import for_command
    from streamer.cli.serve_cmd import serve
    from streamer.engine.settings import load_settings
    from streamer.options import Option

    assert isinstance(for_command("serve")[0].section.options[0], Option)
    settings = load_settings(None, None, for_command("serve"),
                             overrides={"fps": 30.0})
    ws = dict(settings.adapters["ws"])
    from streamer.endpoint import Endpoint

    ws["listen"] = Endpoint("127.0.0.1", 0)
    import dataclasses

    settings = dataclasses.replace(settings, adapters={"ws": ws})
    loop = _NoSignalsLoop()
    previous = signal.getsignal(signal.SIGINT)

    async def main() -> None:
        server = asyncio.ensure_future(serve(settings, pipeline))
        await asyncio.sleep(0.3)
        signal.raise_signal(signal.SIGINT)  # what Ctrl-C does
        await asyncio.wait_for(server, 10)

    try:
        loop.run_until_complete(main())
    finally:
        signal.signal(signal.SIGINT, previous)
        loop.close()
    assert signal.getsignal(signal.SIGINT) is previous, "handlers removed after serve"


def test_replay_stops_on_ctrl_c_on_a_loop_without_signal_handlers(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``kansei replay`` asleep until a frame an hour away (a long pause in the recording)
    stops at once on Ctrl-C, where the loop has no signal handlers (Windows)."""
    import dataclasses
    import json
    import time

    from attack.battery.attacks import frame_line, header_line

    from adapters.registry import for_command
    from streamer.cli import replay_cmd, serve_cmd
    from streamer.endpoint import Endpoint
    from streamer.engine.settings import load_settings

    path = tmp_path / "pause.jsonl"
    lines = [header_line(), frame_line(0), frame_line(1), frame_line(2, t=3600.0)]
    path.write_text("".join(json.dumps(line) + "\n" for line in lines), encoding="utf-8")
    specs = for_command("replay")
    ws = dict(next(spec for spec in specs if spec.name == "ws").settings({}))
    ws["listen"] = Endpoint("127.0.0.1", 0)
    settings = dataclasses.replace(load_settings(None, None, specs, "replay"),
                                   adapters={"ws": ws})
    said: list[str] = []
    monkeypatch.setattr(serve_cmd, "say", said.append)
    loop = _NoSignalsLoop()
    previous = signal.getsignal(signal.SIGINT)

    async def main() -> float:
        with recording.RecordingReader(path) as reader:
            replay = asyncio.ensure_future(replay_cmd._replay(settings, specs, reader, 1.0))
            while not said and not replay.done():  # the listening line: stop handlers are in
                await asyncio.sleep(0.01)
            await asyncio.sleep(0.1)  # the first frames go out; the player sleeps
            t0 = time.monotonic()
            signal.raise_signal(signal.SIGINT)  # what Ctrl-C does
            await asyncio.wait_for(replay, 10)
            return time.monotonic() - t0

    try:
        stopped_in = loop.run_until_complete(main())
    finally:
        signal.signal(signal.SIGINT, previous)
        loop.close()
    assert stopped_in < 2, f"{stopped_in:.1f} s to stop: it waited for the far frame"
    assert said[0].startswith("listening"), said
    assert said[-1] == "replayed 2 frames", said
    assert signal.getsignal(signal.SIGINT) is previous, "handlers removed after replay"


async def test_texts_that_waited_too_long_are_dropped_as_stale() -> None:
    clock, out, analyser = FakeClock(), ListOutput(), GatedAnalyser()
    engine = Engine(analyser, clock=clock, animation=AnimationConfig(idle=False),
                    outputs=[out], worker=ThreadWorker(), max_wait=2.0)
    task = await _start(engine, clock)
    for i in range(6):  # one analysing (stuck at the gate), five waiting
        engine.submit(TextEvent(f"msg {i}", source="osc", client=f"host-{i}"))
    assert engine.backlog == 6
    await clock.advance(1.0)
    engine.submit(TextEvent("fresh", source="osc", client="host-5"))  # host-5: newer text
    await clock.advance(1.5)  # the first four have waited 2.5 s, host-5's text 1.5 s
    analyser.gate.set()
    for _ in range(200):
        if engine.backlog == 0:
            break
        await asyncio.sleep(0.01)
    assert engine.stale == 4
    texts = [e.event.text for e in out.events]
    assert texts == ["msg 0", "fresh"], "the running one, then the only fresh one"
    await _stop(engine, clock, task)
