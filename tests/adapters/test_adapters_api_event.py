"""``POST /api/event`` and the WebSocket's ``event`` message: a bot's line, or a trigger by
name, reaches the engine with its user and source, over real loopback sockets and real HTTP
clients (urllib, curl); the Origin, token, type and size rules refuse the rest."""

from __future__ import annotations

import asyncio
import json
import shutil
import socket
import urllib.error
import urllib.request
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import pytest
from fixtures.doubles import KeywordAnalyser, ListOutput
from websockets.asyncio.client import connect

from adapters._post import Post
from adapters.ws_server import API_PATH, WebSocketServer, WsConfig
from streamer.animation import AnimationConfig
from streamer.contract.frame import TextEvent
from streamer.engine import Engine
from streamer.engine.analysis import InlineWorker
from streamer.errors import InputError
from streamer.triggers import parse_triggers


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

    def match_triggers(self, event: TextEvent) -> TextEvent:
        return event  # no trigger table

    def control_status(self) -> dict[str, Any]:
        return {"triggers": []}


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


CURL = shutil.which("curl") or "curl"


async def _curl(url: str, body: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    proc = await asyncio.create_subprocess_exec(
        CURL, "-s", "--noproxy", "*", "-o", "-", "-w", "\\n%{http_code}", "-X", "POST",
        "-H", "Content-Type: application/json", "--data", json.dumps(body), url,
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE)
    out, err = await asyncio.wait_for(proc.communicate(), 20)
    assert proc.returncode == 0, err.decode()
    answer, _, code = out.decode().rpartition("\n")
    return int(code), json.loads(answer)


async def test_a_bot_names_a_trigger_and_it_fires_with_the_bots_source() -> None:
    engine = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(idle=False),
                    worker=InlineWorker(), outputs=[out := ListOutput()])
    engine.set_triggers(parse_triggers([
        {"name": "hug", "command": "!hug", "emotion": "happiness", "vts_hotkey": "Hug",
         "cooldown": 30},
        {"name": "wave", "word": "wave", "emotion": "surprise"}]))
    server = WebSocketServer(WsConfig(port=0, ping_interval=None), control=engine)
    await server.start(engine.info)
    run = asyncio.create_task(engine.run())
    url = f"http://127.0.0.1:{server.port}{API_PATH}"
    try:
        status, answer = await _curl(url, {"trigger": "hug", "user": "Aki", "source": "sammi"})
        assert (status, answer) == (202, {"type": "accepted"})
        status, answer = await _curl(url, {"trigger": "hgu", "user": "Aki"})
        assert status == 400 and "did you mean 'hug'?" in answer["message"]
        # Plain text from a bot goes through the same trigger table as chat does.
        status, _ = await post(server, {"text": "big wave to all", "source": "mixitup"})
        assert status == 202
        # The WebSocket's event message can name one too; hug is cooling down now.
        async with connect(server.ws_url, compression=None) as ws:
            await ws.send(json.dumps({"type": "event", "trigger": "hug", "source": "discord"}))
            for _ in range(200):
                if len(out.triggers) >= 3:
                    break
                await asyncio.sleep(0.02)
    finally:
        engine.stop()
        await run
        await server.close()
    told = [(t.name, t.fired, t.held, t.source, t.user) for t in out.triggers]
    assert told == [("hug", True, None, "sammi", "Aki"), ("wave", True, None, "mixitup", ""),
                    ("hug", False, "cooldown", "discord", "")]
    assert [(a.kind, a.name) for a in out.actions] == [("vts_hotkey", "Hug")]


async def test_with_a_chat_input_bots_lines_meet_the_chats_policy() -> None:
    """One policy for every source: a bot's lines go through the chat input's bot filter,
    deny list, per-viewer rate and triggers (``kansei serve`` hands the server the chat input
    as its gate)."""
    from adapters.chat import ChatInput, ChatSettings
    from streamer.chat.policy import PolicyConfig

    engine = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(idle=False),
                    worker=InlineWorker(), outputs=[out := ListOutput()])
    engine.set_triggers(parse_triggers([{"name": "hug", "command": "!hug",
                                         "emotion": "happiness"}]))
    chat = ChatInput((), ChatSettings(policy=PolicyConfig(deny=("spammer",))), engine,
                     report=lambda line: None)
    await chat.start(engine.submit)
    server = WebSocketServer(WsConfig(port=0, ping_interval=None), control=engine)
    await server.start(engine.info)
    server.use_gate(chat)
    run = asyncio.create_task(engine.run())
    try:
        for body in ({"text": "so happy to be here", "user": "Aki", "source": "mixitup"},
                     {"text": "so happy again", "user": "Aki", "source": "mixitup"},
                     {"text": "so happy thrice", "user": "Aki", "source": "mixitup"},
                     {"text": "buy followers", "user": "Nightbot", "source": "mixitup"},
                     {"text": "so happy spam", "user": "Spammer", "source": "discord"},
                     {"trigger": "hug", "user": "Bo", "source": "sammi"}):
            status, _ = await post(server, body)
            assert status == 202
        for _ in range(200):
            if len(out.dropped) >= 3 and out.events and out.triggers:
                break
            await asyncio.sleep(0.02)
    finally:
        engine.stop()
        await run
        await server.close()
        await chat.close()
    counts = {k: v for k, v in chat.policy.counts.items() if v}
    assert counts == {"taken": 2, "user rate": 1, "bot": 1, "deny": 1}  # a burst of 2
    assert out.events and {e.event.source for e in out.events} == {"mixitup"}
    assert out.events[0].event.text == "so happy to be here"
    assert out.events[0].event.meta["chat"] == "bots"
    assert {d.event.source for d in out.dropped} >= {"mixitup", "discord"}
    assert [(t.name, t.fired, t.source, t.user) for t in out.triggers] == [
        ("hug", True, "sammi", "Bo")]


def test_serve_hands_the_chat_input_to_the_server_as_the_bots_gate() -> None:
    from adapters import chat as chat_adapter
    from adapters import ws_server
    from streamer.cli.serve_cmd import show_links

    server = WebSocketServer(WsConfig(port=0))
    show_links([(ws_server.SPEC, server)])
    assert server._bot_gate is None  # no chat input: bots' lines go straight to the engine
    chat = chat_adapter.ChatInput(())
    show_links([(ws_server.SPEC, server), (chat_adapter.SPEC, chat)])
    assert server._bot_gate is chat
