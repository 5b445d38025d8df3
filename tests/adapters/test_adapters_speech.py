"""Speech over real loopback sockets: ``/kansei/speak`` over UDP, ``"speak": true`` over a
WebSocket — both reach the engine as spoken text events and move the mouth in the frames."""

from __future__ import annotations

import asyncio
import json
import socket
import time
from typing import Any

from pythonosc.osc_message_builder import OscMessageBuilder
from websockets.asyncio.client import connect

from adapters.osc_in import OscInput
from adapters.ws_server import WebSocketServer, WsConfig
from streamer.animation import AnimationConfig
from streamer.contract.frame import AcceptedEvent, TextEvent
from streamer.engine import Engine
from streamer.pipeline import Pipeline


class _Sink:
    def __init__(self) -> None:
        self.events: list[TextEvent] = []

    def __call__(self, event: TextEvent) -> AcceptedEvent | None:
        self.events.append(event)
        return None


async def test_osc_speak_reaches_the_engine_as_spoken_text() -> None:
    sink = _Sink()
    source = OscInput("127.0.0.1", 0)
    await source.start(sink)
    timed = OscMessageBuilder("/kansei/speak")
    timed.add_arg("hello chat")
    timed.add_arg(2.5)
    untimed = OscMessageBuilder("/kansei/speak")
    untimed.add_arg("bye")
    bad = OscMessageBuilder("/kansei/speak")
    bad.add_arg("too long")
    bad.add_arg(9999.0)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        for msg in (timed, untimed, bad):
            tx.sendto(msg.build().dgram, ("127.0.0.1", source.port))
        for _ in range(100):
            if source.accepted + source.rejected >= 3:
                break
            await asyncio.sleep(0.01)
    await source.close()
    assert [(e.text, e.speak, e.duration, e.source) for e in sink.events] == [
        ("hello chat", True, 2.5, "osc"), ("bye", True, None, "osc")]
    assert source.rejected == 1


async def test_websocket_speak_moves_the_mouth_in_the_frames(pipeline: Pipeline) -> None:
    engine = Engine(pipeline, fps=60, animation=AnimationConfig(seed=1))
    server = WebSocketServer(WsConfig(host="127.0.0.1", port=0), control=engine)
    await server.start(engine.info)
    engine.outputs.append(server)
    task = asyncio.create_task(engine.run())
    msgs: list[dict[str, Any]] = []
    try:
        async with connect(server.ws_url) as ws:
            await ws.recv()
            await ws.send(json.dumps({"type": "text", "text": "hello everybody, papa is here",
                                      "speak": True, "duration": 1.0}))
            await ws.send(json.dumps({"type": "text", "text": "x", "duration": 0}))
            end = time.monotonic() + 1.6
            while (left := end - time.monotonic()) > 0:
                try:
                    msgs.append(json.loads(await asyncio.wait_for(ws.recv(), left)))
                except TimeoutError:
                    break
    finally:
        engine.stop()
        await task
        await server.close()
    [analysis] = [m for m in msgs if m["type"] == "analysis"]
    assert analysis["speak"] is True
    [error] = [m for m in msgs if m["type"] == "error"]
    assert error["error"] == "bad_message" and "duration" in error["message"]
    frames = [m for m in msgs if m["type"] == "frame"]
    open_ = [f for f in frames if sum(f["visemes"].values()) > 0.3]
    assert open_, "frames carry the visemes"
    assert all(f["t"] <= analysis["t"] + 1.0 for f in open_)
    after = [f for f in frames if f["t"] > analysis["t"] + 1.0 + 1 / 60]
    assert after and all(sum(f["visemes"].values()) == 0.0 for f in after)
