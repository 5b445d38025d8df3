"""The live controls from every side over real loopback sockets — the WebSocket ``control``
message, OSC ``/kansei/pause``/``resume``/``control``, the config file's hot reload — and
their record: ``controls`` and ``trigger`` lines in a recording, told again by a replay."""

from __future__ import annotations

import asyncio
import json
import socket
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fixtures.doubles import KeywordAnalyser, ListOutput
from fixtures.schemas import recording_validator
from pythonosc.osc_message_builder import OscMessageBuilder
from test_adapters_ws import _frames, _of
from websockets.asyncio.client import connect

from adapters.osc_in import OscInput
from adapters.recorder import Recorder
from adapters.ws_server import WebSocketServer, WsConfig
from streamer.animation import AnimationConfig
from streamer.cli.reload import ConfigWatcher
from streamer.contract.frame import TextEvent
from streamer.engine import Engine, FakeClock
from streamer.engine.analysis import InlineWorker
from streamer.engine.replay import Player
from streamer.engine.settings import load_settings
from streamer.pipeline import Pipeline
from streamer.triggers import parse_triggers
from streamer.wire.recording import RecordingReader, read_recording

HUG = parse_triggers(["!hug=happiness:0.8:3s"])


@asynccontextmanager
async def _serving(analyser: Any, **engine_kw: Any) -> AsyncIterator[tuple[Engine,
                                                                          WebSocketServer]]:
    engine = Engine(analyser, fps=60, animation=AnimationConfig(seed=1), **engine_kw)
    server = WebSocketServer(WsConfig(host="127.0.0.1", port=0), control=engine)
    await server.start(engine.info)
    engine.outputs.append(server)
    task = asyncio.create_task(engine.run())
    try:
        yield engine, server
    finally:
        engine.stop()
        await task
        await server.close()


async def test_a_control_message_changes_the_face_and_every_client_hears_it(
        pipeline: Pipeline) -> None:
    async with _serving(pipeline, controls={"caps": {"anger": 0.4}}) as (engine, server), \
            connect(server.ws_url) as page, connect(server.ws_url) as viewer:
        hello = json.loads(await page.recv())
        await viewer.recv()
        assert hello["controls"]["caps"]["anger"] == 0.4 and hello["controls"]["paused"] is False
        await page.send(json.dumps({"type": "control", "paused": True, "off": ["disgust"]}))
        await page.send(json.dumps({"type": "control", "caps": {"rage": 1}}))
        await page.send(json.dumps({"type": "control", "volume": 3}))
        await asyncio.sleep(0.1)
        await page.send(json.dumps({"type": "text", "text": "so happy"}))
        seen = await _frames(viewer, 0.8)
        replies = _of(await _frames(page, 0.2), "error")
        async with connect(server.ws_url) as late:
            late_hello = json.loads(await late.recv())
    [controls] = _of(seen, "controls")
    assert controls["paused"] is True and controls["off"] == ["disgust"]
    assert controls["caps"]["anger"] == 0.4 and controls["source"] == "ws"
    assert [r["error"] for r in replies] == ["bad_control", "bad_control"]
    assert "unknown emotion 'rage'" in replies[0]["message"]
    [analysis] = _of(seen, "analysis")
    assert (analysis["moved"], analysis["reason"], analysis["trigger"]) == (False, "paused",
                                                                             None)
    assert late_hello["controls"]["paused"] is True, "a client arriving later sees them"
    assert engine.controls.paused


async def test_a_test_line_fires_a_trigger_and_unknown_words_say_so(pipeline: Pipeline) -> None:
    async with _serving(pipeline, triggers=HUG) as (_, server), \
            connect(server.ws_url) as ws:
        await ws.recv()
        # The control page: subscribed, it is told of the lines dropped before analysis.
        await ws.send(json.dumps({"type": "subscribe", "topic": "status"}))
        await ws.send(json.dumps({"type": "text", "text": "!hug"}))
        await ws.send(json.dumps({"type": "text", "text": "qwxz zzyzx"}))
        msgs = await _frames(ws, 0.8)
    [trigger] = _of(msgs, "trigger")
    assert (trigger["name"], trigger["fired"], trigger["held"], trigger["source"]) == (
        "hug", True, None, "ws")
    told = {m["text"]: m for m in _of(msgs, "analysis")}
    assert told["!hug"]["id"] == 0 and told["!hug"]["reason"] == "trigger"
    assert told["!hug"]["trigger"] == "hug"
    assert told["qwxz zzyzx"]["reason"] == "unknown" and told["qwxz zzyzx"]["moved"] is False
    assert max(f["emotions"]["happiness"] for f in _of(msgs, "frame")) > 0.7


def _osc(address: str, *args: Any) -> bytes:
    builder = OscMessageBuilder(address=address)
    for arg in args:
        builder.add_arg(arg)
    return bytes(builder.build().dgram)


async def test_osc_pauses_resumes_and_sets_controls() -> None:
    engine = Engine(KeywordAnalyser(), fps=60, outputs=[out := ListOutput()])
    osc = OscInput("127.0.0.1", 0, control=engine)
    await osc.start(engine.submit)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for dgram in (_osc("/kansei/pause"),
                          _osc("/kansei/control", "caps.anger", 0.25, "mood_weight", 0.5,
                               "off", "disgust,fear"),
                          _osc("/kansei/control", "caps.anger", 7.0),
                          _osc("/kansei/resume")):
                sock.sendto(dgram, ("127.0.0.1", osc.port))
            for _ in range(100):
                if len(out.controls) >= 3:
                    break
                await asyncio.sleep(0.01)
    finally:
        await osc.close()
    assert [c.controls["paused"] for c in out.controls] == [True, True, False]
    assert out.controls[1].controls["caps"]["anger"] == 0.25
    assert out.controls[1].controls["off"] == ["fear", "disgust"]
    assert out.controls[1].controls["mood_weight"] == 0.5 and out.controls[1].source == "osc"
    assert osc.rejected == 1, "the cap of 7 was refused, and counted"


def test_the_config_files_controls_and_triggers_reload_and_a_bad_one_keeps_the_old(
        tmp_path: Path) -> None:
    config = tmp_path / "kansei.toml"
    config.write_text('[controls]\ncaps = { anger = 0.4 }\n\n[[triggers]]\ncommand = "!hug"\n'
                      'emotion = "happiness"\ncooldown = 30\n')
    settings = load_settings(config, None, [])
    engine = Engine(KeywordAnalyser(), clock=FakeClock(), worker=InlineWorker(),
                    outputs=[out := ListOutput()], controls=settings.controls,
                    triggers=settings.triggers)
    assert engine.controls.caps["anger"] == 0.4 and engine.matcher.triggers[0].name == "hug"
    said: list[str] = []
    watcher = ConfigWatcher(config, settings, [], engine, said.append)
    for bad in ('[[triggers]]\ncommand = "!hug"\ndance = "yes"\n',
                '[[triggers]]\nregex = "([a-z"\nemotion = "anger"\n',
                '[[triggers]]\ncommand = "!hug"\nemotion = "anger"\ncooldown = 0\n',
                '[controls]\ncaps = { anger = 3 }\n'):
        config.write_text(bad + " " * len(said))  # a new size: the watcher sees a change
        assert not watcher.check()
        assert "does not load, keeping the running settings" in said[-1]
        assert "\n" not in said[-1]
    assert engine.controls.caps["anger"] == 0.4 and engine.matcher.triggers[0].name == "hug"
    config.write_text('[controls]\npaused = true\n\n[[triggers]]\nname = "wave"\n'
                      'command = "!wave"\nvts_hotkey = "Wave"\n')
    assert watcher.check()
    assert engine.controls.paused and engine.controls.caps["anger"] == 1.0, \
        "a control dropped from the table goes back to its default"
    assert [t.name for t in engine.matcher.triggers] == ["wave"]
    assert out.controls[-1].source == "config"
    assert said[-2:] == [f"config {config}: [controls] applied",
                         f"config {config}: 1 trigger(s) applied"]


async def test_controls_and_triggers_are_recorded_and_replayed(tmp_path: Path) -> None:
    path = tmp_path / "session.jsonl"
    recorder = Recorder(path)
    engine = Engine(KeywordAnalyser(), clock=FakeClock(), worker=InlineWorker(),
                    outputs=[recorder], triggers=HUG)
    await recorder.start(engine.info)
    engine.set_controls({"caps": {"anger": 0.3}}, "chat", "somemod")
    engine.match_triggers(TextEvent("!hug", source="twitch", user="alice"))
    engine.match_triggers(TextEvent("!hug", source="twitch", user="bob"))
    engine.submit(TextEvent("calm", source="ws"))
    engine.reject(TextEvent("so happy", source="twitch", user="spam"), "rate")
    await recorder.close()
    for line in path.read_text().splitlines():
        recording_validator().validate(json.loads(line))
    rec = read_recording(path)
    assert rec.header["version"] == 4 and rec.info.controls["caps"]["anger"] == 1.0
    assert [(c.controls["caps"]["anger"], c.source, c.user) for c in rec.controls] == [
        (0.3, "chat", "somemod")]
    assert [(t.name, t.fired, t.held, t.user) for t in rec.triggers] == [
        ("hug", True, None, "alice"), ("hug", False, "cooldown", "bob")]
    assert [(e.event.text, e.moved, e.reason) for e in rec.events] == [("calm", False, "calm")]
    assert [(d.event.text, d.reason, d.trigger) for d in rec.dropped] == [
        ("!hug", "trigger", "hug"), ("so happy", "rate", None)]
    out = ListOutput()
    with RecordingReader(path) as reader:
        await Player(reader, [out], _Instant()).run()
    assert [(c.controls["caps"]["anger"], c.source) for c in out.controls] == [(0.3, "replay")]
    assert [(t.name, t.fired) for t in out.triggers] == [("hug", True), ("hug", False)]
    assert [d.reason for d in out.dropped] == ["trigger", "rate"]


class _Instant:
    """A clock whose sleeps return at once (the replay's timing is not under test here)."""

    def now(self) -> float:
        return 0.0

    async def sleep_until(self, t: float) -> None:
        await asyncio.sleep(0)
