"""``POST /api/event`` and the WebSocket's ``event`` message: a bot's line reaches the
engine with its user and source, over real loopback sockets and a real HTTP client
(urllib); the Origin, token, type and size rules refuse the rest."""

from __future__ import annotations

import asyncio
import json
import socket
import urllib.error
import urllib.request
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import pytest
from fixtures.doubles import KeywordAnalyser
from websockets.asyncio.client import connect

from adapters._post import Post
from adapters.ws_server import API_PATH, WebSocketServer, WsConfig
from streamer.contract.frame import TextEvent
from streamer.engine import Engine
from streamer.errors import InputError


class Recorder:
    """A control that keeps what it is given (the engine's submit refuses like the engine's
    checks would: empty text)."""

    def __init__(self) -> None:
        self.events: list[TextEvent] = []

    def submit(self, event: TextEvent) -> None:
        if not event.text.strip():
            raise InputError("empty text")
        self.events.append(event)

    def set_params(self, *args: Any) -> None: ...


@asynccontextmanager
async def serving(**config: Any) -> AsyncIterator[tuple[WebSocketServer, Recorder]]:
    control = Recorder()
    server = WebSocketServer(WsConfig(port=0, ping_interval=None, **config),
                             control=control)  # type: ignore[arg-type]
    engine = Engine(KeywordAnalyser(), fps=60)
    await server.start(engine.info)
    try:
        yield server, control
    finally:
        await server.close()


def _post(url: str, body: bytes, headers: dict[str, str] | None = None
          ) -> tuple[int, dict[str, Any]]:
    request = urllib.request.Request(url, data=body, method="POST", headers={
        "Content-Type": "application/json", **(headers or {})})
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    try:
        with opener.open(request, timeout=10) as answer:
            return answer.status, json.loads(answer.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


async def post(server: WebSocketServer, body: Any, path: str = API_PATH,
               headers: dict[str, str] | None = None) -> tuple[int, dict[str, Any]]:
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    return await asyncio.to_thread(_post, f"http://127.0.0.1:{server.port}{path}", data,
                                   headers)


async def test_a_bots_line_is_posted_and_reaches_the_engine() -> None:
    async with serving() as (server, control):
        status, answer = await post(server, {"text": "thanks for the raid!", "user": "Aki",
                                             "source": "firebot"})
        assert (status, answer) == (202, {"type": "accepted"})
        status, _ = await post(server, {"type": "event", "text": "just text"})
        assert status == 202
        # The viewer and the WebSocket still work on the same port.
        async with connect(server.ws_url, compression=None) as ws:
            assert json.loads(await ws.recv())["type"] == "hello"
            await ws.send(json.dumps({"type": "event", "text": "from a socket bot",
                                      "user": "Bot", "source": "discord"}))
            for _ in range(100):
                if len(control.events) == 3:
                    break
                await asyncio.sleep(0.02)
    first, second, third = control.events
    assert (first.text, first.user, first.source) == ("thanks for the raid!", "Aki", "firebot")
    assert first.client == "127.0.0.1/Aki"
    assert (second.source, second.user) == ("bot", "")
    assert (third.text, third.source, third.user) == ("from a socket bot", "discord", "Bot")


@pytest.mark.parametrize(("body", "headers", "path", "status", "code"), [
    ({"text": "hi"}, {"Content-Type": "text/plain"}, API_PATH, 415, "bad_message"),
    (b"{not json", None, API_PATH, 400, "bad_json"),
    (b"\xff\xfe", None, API_PATH, 400, "bad_json"),
    ({"text": "hi", "trigger": "hug"}, None, API_PATH, 400, "bad_message"),
    ({"text": 5}, None, API_PATH, 400, "bad_message"),
    ({"text": "hi", "source": "Not A Name!"}, None, API_PATH, 400, "bad_message"),
    ({"text": "hi", "user": "x" * 101}, None, API_PATH, 400, "bad_message"),
    ({"type": "params", "k": 3}, None, API_PATH, 400, "unknown_type"),
    ({"text": "   "}, None, API_PATH, 400, "bad_text"),
    ({"text": "hi"}, None, "/api/other", 404, "bad_message"),
    ({"text": "x" * 70_000}, None, API_PATH, 413, "bad_message"),
    ({"text": "hi"}, {"Origin": "http://evil.example"}, API_PATH, 403, "bad_message"),
])
async def test_what_is_refused_and_how(body: Any, headers: dict[str, str] | None, path: str,
                                       status: int, code: str) -> None:
    async with serving() as (server, control):
        got, answer = await post(server, body, path, headers)
        assert got == status, answer
        assert answer["type"] == "error" and answer["error"] == code
        assert control.events == []


async def test_the_servers_own_origin_may_post() -> None:
    async with serving() as (server, control):
        status, _ = await post(server, {"text": "from the control page"},
                               headers={"Origin": f"http://127.0.0.1:{server.port}"})
    assert status == 202 and len(control.events) == 1


async def test_off_loopback_a_bearer_token_is_needed() -> None:
    async with serving(token="0123456789abcdef0123") as (server, control):
        class Remote:
            remote_address = ("192.0.2.7", 50000)
            local_address = ("127.0.0.1", server.port)

        def post_as_remote(auth: str | None) -> int:
            headers = [("content-type", "application/json")]
            if auth is not None:
                headers.append(("authorization", auth))
            status, _ = server._api_post(Remote(), Post(  # type: ignore[arg-type]
                API_PATH, tuple(headers), b'{"text": "hello from afar"}'))
            return int(status)

        assert post_as_remote(None) == 401
        assert post_as_remote("Bearer wrong") == 401
        assert post_as_remote("Bearer 0123456789abcdef0123") == 202
        # On loopback no token is asked (as for the WebSocket).
        status, _ = await post(server, {"text": "local"})
        assert status == 202
    assert [e.text for e in control.events] == ["hello from afar", "local"]


async def test_a_post_that_never_finishes_is_cut_at_the_handshake_limit() -> None:
    async with serving(handshake_seconds=0.5) as (server, control):
        def slow() -> bytes:
            with socket.create_connection(("127.0.0.1", server.port), timeout=5) as sock:
                sock.sendall(b"POST /api/event HTTP/1.1\r\nContent-Length: 100\r\n\r\n{")
                return sock.recv(100)
        assert await asyncio.to_thread(slow) == b"", "closed, nothing answered"
        assert control.events == []
