"""WebSocket/HTTP server over real loopback sockets: frames at rate, text -> face, bad input,
origins, static files, slow and vanished clients."""

from __future__ import annotations

import asyncio
import json
import logging
import socket
import sys
import time
import urllib.error
import urllib.request
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import pytest
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed, InvalidStatus

from adapters.ws_server import WebSocketServer, WsConfig
from streamer.animation import AnimationConfig
from streamer.engine import Engine
from streamer.pipeline import Pipeline


@asynccontextmanager
async def running(pipeline: Pipeline, **ws: Any) -> AsyncIterator[tuple[Engine, WebSocketServer]]:
    engine = Engine(pipeline, fps=60, animation=AnimationConfig(seed=1))
    ws.setdefault("host", "127.0.0.1")
    server = WebSocketServer(WsConfig(port=0, **ws), control=engine)
    await server.start(engine.info)
    engine.outputs.append(server)
    task = asyncio.create_task(engine.run())
    try:
        yield engine, server
    finally:
        engine.stop()
        await task
        await server.close()


async def _frames(ws: ClientConnection, seconds: float) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        try:
            msg = json.loads(await asyncio.wait_for(ws.recv(), left))
        except TimeoutError:
            break
        out.append(msg)
    return out


def _of(msgs: list[dict[str, Any]], kind: str) -> list[dict[str, Any]]:
    return [m for m in msgs if m["type"] == kind]


async def _only(ws: ClientConnection, kind: str, timeout: float = 15.0,
                then: float = 0.3) -> dict[str, Any]:
    """The one message of ``kind`` the client gets: waited for (an analysis takes what the
    machine's load lets it), then none more in the next ``then`` seconds."""
    end = time.monotonic() + timeout
    while True:
        msg = json.loads(await asyncio.wait_for(ws.recv(), max(end - time.monotonic(), 0.01)))
        if msg["type"] == kind:
            break
    assert _of(await _frames(ws, then), kind) == []
    return msg


@pytest.mark.parametrize("strategy", ["broadcast", "tasks"])
async def test_client_gets_hello_then_frames_at_the_configured_rate(
    pipeline: Pipeline, strategy: str
) -> None:
    async with running(pipeline, strategy=strategy) as (_, server), \
            connect(server.ws_url) as ws:
        hello = json.loads(await ws.recv())
        assert hello["type"] == "hello" and hello["fps"] == 60
        assert "AU12" in hello["au_names"] and hello["params"]["k"] == 10.0
        frames = _of(await _frames(ws, 1.0), "frame")
    # Generous bounds: other test runs share these two cores.
    assert 45 <= len(frames) <= 66
    seqs = [f["seq"] for f in frames]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert seqs[-1] - seqs[0] - (len(seqs) - 1) <= 10, "few skipped frames"
    assert set(frames[0]["au"]) >= {"AU01", "AU12", "AU45"}
    assert set(frames[0]["emotions"]) == {"happiness", "surprise", "fear", "anger", "disgust",
                                          "sadness"}


async def test_text_changes_the_face_and_is_analysed(pipeline: Pipeline) -> None:
    async with running(pipeline) as (_, server), connect(server.ws_url) as ws:
        await ws.recv()
        await ws.send(json.dumps({"type": "text", "text": "so happy"}))
        msgs = await _frames(ws, 0.8)
    [analysis] = _of(msgs, "analysis")
    assert analysis["text"] == "so happy" and "happy" in analysis["words"]
    assert analysis["intensity"]["AU12"] > 0.3
    frames = _of(msgs, "frame")
    reacting = [f for f in frames if f["event"] == analysis["id"]]
    assert reacting, "frames carry the event id"
    assert reacting[-1]["au"]["AU12"] > 0.3
    share = analysis["em"]["happiness"] / 100.0
    assert share > 0.1
    assert reacting[-1]["emotions"]["happiness"] == pytest.approx(share, abs=0.01)


async def test_unknown_words_are_analysed_without_a_face_change(pipeline: Pipeline) -> None:
    async with running(pipeline) as (_, server), connect(server.ws_url) as ws:
        await ws.recv()
        await ws.send(json.dumps({"type": "text", "text": "qwxz zzyzx"}))
        msgs = await _frames(ws, 0.5)
    [analysis] = _of(msgs, "analysis")
    assert analysis["words"] == [] and analysis["unknown"]
    assert max(_of(msgs, "frame")[-1]["au"][a] for a in ("AU06", "AU12", "AU15")) <= 0.05


async def test_a_long_lines_analysis_reaches_every_client_cut(pipeline: Pipeline) -> None:
    # Each client gets every line's analysis: a 10,000-character line arrives as its first
    # 500 characters and 100 words, not 24 KB (issue 19, row 12b).
    text = ("so happy tonight, what a wonderful stream " * 250)[:10_000]
    async with running(pipeline) as (_, server), connect(server.ws_url) as ws, \
            connect(server.ws_url) as other:
        await ws.recv()
        await other.recv()
        await ws.send(json.dumps({"type": "text", "text": text}))
        analysis = ""
        while '"type":"analysis"' not in analysis:  # after ~0.2 s of analysis
            analysis = str(await asyncio.wait_for(other.recv(), 20))
    assert len(analysis.encode()) <= 6_000
    msg = json.loads(analysis)
    assert msg["text"] == text[:500] and msg["text_length"] == 10_000 and msg["truncated"]
    assert len(msg["words"]) == 100 and msg["word_count"] > 500 and msg["moved"]


async def test_garbage_gets_errors_and_the_clock_keeps_ticking(
    pipeline: Pipeline, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="adapters.ws_server")
    garbage: list[str | bytes] = [
        "{not json", "[]", '{"type": "dance"}', '{"type": "text", "text": 42}',
        '{"type": "text", "text": "hi", "intensity": -3}', b"\x00\x01binary",
        '{"type": "params", "k": -1}', '{"type": "params", "beta": 2}', "x" * 10_000,
        json.dumps({"type": "text", "text": "word " * 3000}),
        # over Python's int-digit limit: a ValueError in json.loads, not a JSONDecodeError
        '{"type": "text", "text": "a", "intensity": ' + "9" * 5000 + "}",
    ]
    async with running(pipeline, max_message_bytes=32_768) as (_engine, server), \
            connect(server.ws_url) as watcher, connect(server.ws_url) as sender:
        await watcher.recv()
        await sender.recv()
        watch = asyncio.create_task(_frames(watcher, 1.2))
        for _ in range(5):
            for item in garbage:
                await sender.send(item)
        replies = _of(await _frames(sender, 1.0), "error")
        frames = _of(await watch, "frame")
    codes = {r["error"] for r in replies}
    assert {"bad_json", "bad_message", "unknown_type", "bad_params", "bad_text"} <= codes
    assert len(replies) == 5 * len(garbage)
    refusals = [r.getMessage() for r in caplog.records if r.name == "adapters.ws_server"
                and r.getMessage().startswith("WebSocket messages refused")]
    # Every refusal is counted, but a flood writes the first few lines only (then 1 in 1000).
    assert 1 <= len(refusals) <= 6, refusals
    assert "ws-2 (bad_json)" in refusals[0] and "(1 so far" in refusals[0]
    seqs = [f["seq"] for f in frames]
    assert len(frames) >= 55
    assert seqs[-1] - seqs[0] - (len(seqs) - 1) <= 10, "the clock kept its rate"


async def test_oversized_and_invalid_utf8_messages_close_only_that_client(
    pipeline: Pipeline,
) -> None:
    async with running(pipeline, max_message_bytes=1024) as (_, server), \
            connect(server.ws_url) as other:
        await other.recv()
        async with connect(server.ws_url) as big:
            await big.recv()
            await big.send("y" * 5000)
            with pytest.raises(ConnectionClosed) as info:
                while True:
                    await big.recv()
        assert info.value.rcvd is not None and info.value.rcvd.code == 1009
        async with connect(server.ws_url) as bad:
            await bad.recv()
            await bad.send(b'{"type":"text","text":"\xff\xfe"}', text=True)
            with pytest.raises(ConnectionClosed) as info:
                while True:
                    await bad.recv()
        assert info.value.rcvd is not None and info.value.rcvd.code == 1007
        assert len(_of(await _frames(other, 0.3), "frame")) >= 12


async def test_flood_is_coalesced_per_client(pipeline: Pipeline) -> None:
    # The connection's own message budget is opened wide: this is the engine's flood rule.
    # The client is the control page (subscribed): it is told of the lines dropped.
    async with running(pipeline, message_rate=1000.0, message_burst=1000) as (engine, server), \
            connect(server.ws_url) as ws:
        await ws.recv()
        await ws.send(json.dumps({"type": "subscribe", "topic": "status"}))
        for i in range(200):
            await ws.send(json.dumps({"type": "text", "text": f"happy {i}"}))
        told = _of(await _frames(ws, 0.7), "analysis")
        counted = engine.control_status()["reasons"]["rate"]
    analyses = [m for m in told if m["id"]]
    assert 10 <= len(analyses) <= 16, "burst of 10, then about 5/s"
    assert analyses[-1]["text"] == "happy 199", "the newest text wins"
    # Nothing vanishes silently: each text the flood rule replaced is counted, and the first
    # ones told with their reason (a flood of them does not flood every client).
    replaced = [m for m in told if not m["id"]]
    assert len(analyses) + counted == 200
    assert 10 <= len(replaced) <= 60 and len(replaced) <= counted  # burst 40 + 20/s
    assert {(m["reason"], m["moved"]) for m in replaced} == {("rate", False)}


@pytest.mark.parametrize("strategy", ["broadcast", "tasks"])
async def test_lines_dropped_before_analysis_go_to_the_control_page_only(
        pipeline: Pipeline, strategy: str) -> None:
    # A viewer ignores them; in a flood there are as many of them as lines, each written to
    # every client (issue 19, row 12b). The control page, subscribed, lists them.
    async with running(pipeline, strategy=strategy, message_rate=1000.0,
                       message_burst=1000) as (_, server), \
            connect(server.ws_url, max_queue=None) as viewer, \
            connect(server.ws_url, max_queue=None) as page, \
            connect(server.ws_url, max_queue=None) as sender:
        # Unbounded queues: the sender never reads and the others stop reading before they
        # close; with a full queue a client stops reading the socket, the server's closing
        # frame too, and its close waits websockets' 10 s close_timeout.
        for ws in (viewer, page, sender):
            await ws.recv()
        await page.send(json.dumps({"type": "subscribe", "topic": "status"}))
        while json.loads(await asyncio.wait_for(page.recv(), 5))["type"] != "status":
            pass  # frames before it (the tasks strategy writes them from another task)
        for i in range(100):
            await sender.send(json.dumps({"type": "text", "text": f"happy {i}"}))
        seen_by_viewer, seen_by_page = await asyncio.gather(_frames(viewer, 0.7),
                                                            _frames(page, 0.7))
    viewer_lines = _of(seen_by_viewer, "analysis")
    page_lines = _of(seen_by_page, "analysis")
    assert any(m["id"] == 0 and m["reason"] == "rate" for m in page_lines)
    assert viewer_lines and all(m["id"] != 0 for m in viewer_lines)
    # Everything analysed reaches both, in the same order.
    assert [m["id"] for m in viewer_lines] == [m["id"] for m in page_lines if m["id"]]
    assert len(_of(seen_by_viewer, "frame")) >= 20


async def test_params_message_changes_later_analyses(pipeline: Pipeline) -> None:
    async with running(pipeline) as (_, server), connect(server.ws_url) as ws:
        await ws.recv()
        await ws.send(json.dumps({"type": "params", "k": 4, "removal": "none"}))
        params = await _only(ws, "params")
        assert params["params"]["k"] == 4 and params["params"]["removal"] == "none"
        await ws.send(json.dumps({"type": "text", "text": "happy"}))
        analysis = await _only(ws, "analysis")
        assert analysis["params"]["k"] == 4
        async with connect(server.ws_url) as late:
            assert json.loads(await late.recv())["params"]["k"] == 4


async def test_foreign_origins_are_refused_own_and_allowed_ones_accepted(
    pipeline: Pipeline,
) -> None:
    async with running(pipeline, allow_origins=("https://studio.example",)) as (_, s):
        with pytest.raises(InvalidStatus) as info:
            async with connect(s.ws_url, origin="https://evil.example"):  # type: ignore[arg-type]
                pass
        assert info.value.response.status_code == 403
        for origin in (f"http://127.0.0.1:{s.port}", f"http://localhost:{s.port}",
                       "https://studio.example", None):
            async with connect(s.ws_url, origin=origin) as ws:  # type: ignore[arg-type]
                assert json.loads(await ws.recv())["type"] == "hello"


def _get(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=5) as resp:
            return resp.status, resp.headers["Content-Type"], resp.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers["Content-Type"], exc.read()


def _raw_get(port: int, path: str) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        sock.sendall(f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n".encode())
        return sock.recv(200)


async def test_http_serves_the_viewer_files_and_nothing_else(pipeline: Pipeline) -> None:
    async with running(pipeline) as (_, server):
        status, kind, body = await asyncio.to_thread(_get, server.http_url)
        assert status == 200 and kind.startswith("text/html") and b"<" in body
        status, kind, _ = await asyncio.to_thread(_get, server.http_url + "viewer.js")
        assert status == 200 and kind.startswith("text/javascript")
        status, kind, _ = await asyncio.to_thread(_get, server.http_url + "face_model.json")
        assert status == 200 and kind == "application/json"
        for path in ("nope.html", "__init__.py", "../pyproject.toml"):
            status, _, _ = await asyncio.to_thread(_get, server.http_url + path)
            assert status == 404, path
        for path in ("/../pyproject.toml", "/%2e%2e/pyproject.toml", "/..%2fpyproject.toml"):
            head = await asyncio.to_thread(_raw_get, server.port, path)
            assert head.startswith(b"HTTP/1.1 404"), (path, head)


async def test_a_stalled_client_does_not_slow_the_others(pipeline: Pipeline) -> None:
    async with running(pipeline, max_buffer_bytes=4096,
                       socket_send_buffer=4096) as (engine, server), \
            connect(server.ws_url) as fast:
        await fast.recv()
        sock = socket.socket()
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sock.connect(("127.0.0.1", server.port))
        async with connect(server.ws_url, sock=sock, max_queue=1) as stalled:
            await stalled.recv()  # then never read again
            before = engine.frame_count
            frames = _of(await _frames(fast, 2.0), "frame")
            ticks = engine.frame_count - before
            assert server.frames_skipped > 0, "the stalled client's frames were dropped"
            assert stalled.state.name == "OPEN"
            stalled.transport.abort()  # no closing handshake through a full pipe
    assert len(frames) >= 100, "fast client kept ~60 fps"
    assert ticks >= 100 and engine.skipped <= 10


async def test_vanished_clients_are_cleaned_up(pipeline: Pipeline) -> None:
    async with running(pipeline) as (_, server):
        clients = [await connect(server.ws_url) for _ in range(5)]
        for ws in clients:
            await ws.recv()
        assert server.clients == 5
        for ws in clients:
            ws.transport.abort()  # gone without a closing handshake
        for _ in range(100):
            if server.clients == 0:
                break
            await asyncio.sleep(0.02)
        assert server.clients == 0


async def _handshake_status(url: str, origin: str | None) -> int:
    try:
        async with connect(url, origin=origin, open_timeout=5) as ws:  # type: ignore[arg-type]
            assert json.loads(await ws.recv())["type"] == "hello"
            return 101
    except InvalidStatus as exc:
        return exc.response.status_code


@pytest.mark.skipif(sys.platform == "darwin", reason="macOS routes only 127.0.0.1 to lo")
async def test_a_server_on_every_address_takes_the_origin_of_the_address_it_was_reached_at(
    pipeline: Pipeline,
) -> None:
    # 127.0.0.2 stands for the machine's LAN address: reached, but in no list of ours.
    async with running(pipeline, host="0.0.0.0") as (_, s):
        port = s.port
        for address in ("127.0.0.1", "127.0.0.2"):
            url = f"ws://{address}:{port}/ws"
            assert await _handshake_status(url, f"http://{address}:{port}") == 101, address
            assert await _handshake_status(url, None) == 101
        lan = f"ws://127.0.0.2:{port}/ws"
        assert await _handshake_status(f"ws://127.0.0.1:{port}/ws",
                                       f"http://localhost:{port}") == 101
        # Not the address it arrived at, another port, the wildcard itself, or a name (DNS
        # rebinding: the page's name now points here; Host says so too): refused.
        for origin in (f"http://127.0.0.3:{port}", f"http://127.0.0.2:{port + 1}",
                       f"http://0.0.0.0:{port}", f"https://127.0.0.2:{port}",
                       f"http://rebound.example:{port}"):
            assert await _handshake_status(lan, origin) == 403, origin
        head = f"Host: rebound.example:{port}\r\nOrigin: http://rebound.example:{port}\r\n"
        assert (await _raw_upgrade("127.0.0.2", port, head)).startswith(b"HTTP/1.1 403")


async def _raw_upgrade(address: str, port: int, headers: str) -> bytes:
    reader, writer = await asyncio.open_connection(address, port)
    writer.write(f"GET /ws HTTP/1.1\r\n{headers}Upgrade: websocket\r\nConnection: Upgrade\r\n"
                 "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13"
                 "\r\n\r\n".encode())
    try:
        return await asyncio.wait_for(reader.read(100), 5)
    finally:
        writer.close()


async def test_two_origin_or_authorization_headers_are_a_400_without_a_traceback(
    pipeline: Pipeline, caplog: pytest.LogCaptureFixture,
) -> None:
    async with running(pipeline) as (_, s):
        own = f"http://127.0.0.1:{s.port}"
        for extra in (f"Origin: {own}\r\nOrigin: {own}\r\n",
                      f"Origin: {own}\r\nOrigin: https://evil.example\r\n",
                      "Authorization: Bearer a\r\nAuthorization: Bearer b\r\n"):
            reply = await _raw_upgrade("127.0.0.1", s.port, "Host: 127.0.0.1\r\n" + extra)
            assert reply.startswith(b"HTTP/1.1 400"), extra
        assert await _handshake_status(s.ws_url, own) == 101  # and the server carries on
    assert not [r for r in caplog.records if r.exc_info or r.levelno >= logging.ERROR]


async def test_one_framing_for_every_client_keeps_each_connections_own_bytes_in_order() -> None:
    """A message is framed once and the same bytes go to every client; a connection whose
    protocol holds bytes of its own not yet written (here a ping) gets them first."""
    from websockets.client import ClientProtocol
    from websockets.frames import Frame as WsFrame
    from websockets.frames import Opcode
    from websockets.protocol import State
    from websockets.uri import parse_uri

    from streamer.contract.frame import Frame, TriggerEvent
    from streamer.contract.ports import EngineInfo
    from streamer.vocab import AU_NAMES, EMOTIONS

    server = WebSocketServer(WsConfig(port=0))
    await server.start(EngineInfo(fps=60))
    clients = []
    try:
        for _ in range(3):
            reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
            protocol = ClientProtocol(parse_uri(server.ws_url))
            protocol.send_request(protocol.connect())
            writer.write(b"".join(protocol.data_to_send()))
            while protocol.state is State.CONNECTING:
                protocol.receive_data(await asyncio.wait_for(reader.read(65536), 5))
            clients.append((reader, writer, protocol))
        while server.clients < 3:
            await asyncio.sleep(0.01)
        first = next(iter(server._peers.values()))
        first.ws.protocol.send_ping(b"own")  # queued in its protocol, not written yet
        server.send_trigger(TriggerEvent(1.0, "hug", True, source="ws", user="u"))
        server.send_frame(Frame(1, 1.0, dict.fromkeys(AU_NAMES, 0.0),
                                dict.fromkeys(EMOTIONS, 0.0), 0))
        seen: list[list[tuple[Opcode, bytes]]] = []
        for reader, _, protocol in clients:
            got: list[tuple[Opcode, bytes]] = []
            while len([op for op, _ in got if op is Opcode.TEXT]) < 3:  # hello, trigger, frame
                protocol.receive_data(await asyncio.wait_for(reader.read(65536), 5))
                got += [(e.opcode, bytes(e.data)) for e in protocol.events_received()
                        if isinstance(e, WsFrame)]
            seen.append(got)
    finally:
        for _, writer, _ in clients:
            writer.close()
        await server.close()
    kinds = [[json.loads(data)["type"] if op is Opcode.TEXT else op for op, data in got]
             for got in seen]
    assert kinds[0] == ["hello", Opcode.PING, "trigger", "frame"]
    assert kinds[1] == kinds[2] == ["hello", "trigger", "frame"]
    assert seen[1] == seen[2] and seen[0][2:] == seen[1][1:]
    assert json.loads(seen[1][1][1])["name"] == "hug"
