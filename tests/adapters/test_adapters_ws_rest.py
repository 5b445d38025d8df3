"""The WebSocket server as an audience: with no client connected the engine rests (no
frames made, none encoded), the first client wakes it, over real loopback sockets."""

from __future__ import annotations

import asyncio
import json

from fixtures.doubles import KeywordAnalyser
from websockets.asyncio.client import connect

from adapters.ws_server import WebSocketServer, WsConfig
from streamer.animation import AnimationConfig
from streamer.contract.ports import Audience
from streamer.engine import Engine


async def test_no_client_rests_the_engine_and_the_first_client_wakes_it() -> None:
    engine = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(seed=1), rest=True)
    server = WebSocketServer(WsConfig(host="127.0.0.1", port=0, ping_interval=None),
                             control=engine)
    assert isinstance(server, Audience) and not server.watched
    await server.start(engine.info)
    engine.outputs.append(server)
    task = asyncio.create_task(engine.run())
    try:
        await asyncio.sleep(0.3)
        assert engine.frame_count == 0 and server.frames_sent == 0
        async with connect(server.ws_url, compression=None) as ws:
            assert json.loads(await ws.recv())["type"] == "hello"
            assert server.watched
            frames = [json.loads(await asyncio.wait_for(ws.recv(), 5)) for _ in range(10)]
            assert [m["type"] for m in frames] == ["frame"] * 10
            seqs = [m["seq"] for m in frames]
            assert seqs[0] >= 15, "the frame grid kept its time while resting"
            assert seqs == sorted(seqs)
        for _ in range(100):
            if not server.watched:
                break
            await asyncio.sleep(0.01)
        await asyncio.sleep(0.1)
        count = engine.frame_count
        await asyncio.sleep(0.3)
        assert engine.frame_count == count, "the last client left: resting again"
        assert engine.rested >= 15, "frames of the first rest, counted when it ended"
    finally:
        engine.stop()
        await task
        await server.close()
