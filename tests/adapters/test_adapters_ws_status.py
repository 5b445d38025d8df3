"""The control page's plumbing on the WebSocket server, over real loopback sockets: the
``subscribe`` message, the 1 Hz ``status`` message to subscribers only, the outputs' and
sources' links, the engine's part, and the page itself at /control."""

from __future__ import annotations

import asyncio
import json
import time
import urllib.request
from collections.abc import AsyncIterator, Mapping, Sequence
from contextlib import asynccontextmanager
from typing import Any

import pytest
from fixtures.doubles import KeywordAnalyser
from websockets.asyncio.client import ClientConnection
from websockets.asyncio.client import connect as ws_connect

from adapters.osc_out import OscOutput
from adapters.ws_server import WebSocketServer, WsConfig
from streamer.contract.controls import REASONS
from streamer.contract.frame import Frame
from streamer.contract.ports import LinkBoard, LinkState, LinkStatus, Reporting
from streamer.engine import Engine
from streamer.vocab import AU_NAMES, EMOTIONS
from streamer.wire import messages

SUBSCRIBE = json.dumps({"type": "subscribe", "topic": "status"})


def connect(url: str) -> ws_connect:
    """A client that keeps every message it has not read yet: with the default bounded queue,
    a client that reads only now and then (the frames come 30 times a second) stops reading
    the socket, the server's closing frame too, and its close waits 10 s for it."""
    return ws_connect(url, max_queue=None)


class Link:
    """A made-up adapter with a connection state."""

    def __init__(self, *links: LinkStatus) -> None:
        self.links = links
        self.asked: list[float] = []

    def status(self, now: float) -> Sequence[LinkStatus]:
        self.asked.append(now)
        return self.links


class Broken:
    def status(self, now: float) -> Sequence[LinkStatus]:
        raise RuntimeError("bug")


class Reporter(Engine):
    """An engine with the backend's status part (reasons, triggers, recent lines)."""

    part: Mapping[str, Any] = {"reasons": {"rate": 2, "calm": 1},
                               "triggers": [{"name": "hug", "cooldown": 30.0}],
                               "recent": [{"id": 1, "text": "so happy", "moved": True}]}

    def control_status(self) -> dict[str, Any]:
        return dict(self.part)


@asynccontextmanager
async def running(engine: Engine | None = None) -> AsyncIterator[WebSocketServer]:
    engine = engine or Engine(KeywordAnalyser(), fps=30)
    server = WebSocketServer(WsConfig(host="127.0.0.1", port=0), control=engine)
    await server.start(engine.info)
    engine.outputs.append(server)
    task = asyncio.create_task(engine.run())
    try:
        yield server
    finally:
        engine.stop()
        await task
        await server.close()


async def _next(ws: ClientConnection, kind: str, timeout: float = 5.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        msg = json.loads(await asyncio.wait_for(ws.recv(), deadline - time.monotonic()))
        if msg["type"] == kind:
            return dict(msg)


async def _kinds(ws: ClientConnection, seconds: float) -> list[str]:
    kinds: list[str] = []
    deadline = time.monotonic() + seconds
    while (left := deadline - time.monotonic()) > 0:
        try:
            kinds.append(json.loads(await asyncio.wait_for(ws.recv(), left))["type"])
        except TimeoutError:
            break
    return kinds


async def test_subscribers_get_status_at_once_then_each_second_others_never() -> None:
    vts = Link(LinkStatus("vts", LinkState.RETRYING, "retrying in 4 s"))
    chat = Link(LinkStatus("twitch:somechannel", LinkState.CONNECTED, "in the channel"))
    async with running() as server:
        assert isinstance(server, LinkBoard) and isinstance(server, Reporting)
        server.show_links([server, vts], [chat])
        async with connect(server.ws_url) as watcher, connect(server.ws_url) as page:
            await page.send(SUBSCRIBE)
            first = await _next(page, "status", timeout=0.5)  # at once, not a second later
            started = time.monotonic()
            second = await _next(page, "status")
            assert 0.7 <= time.monotonic() - started <= 2.5
            assert first["outputs"] == [
                {"name": "viewer", "state": "connected",
                 "detail": f"2 open on {server.http_url}"},
                {"name": "vts", "state": "retrying", "detail": "retrying in 4 s"}]
            assert first["sources"] == [{"name": "twitch:somechannel", "state": "connected",
                                         "detail": "in the channel"}]
            # the engine's part: every reason counted (none yet), no trigger, no line yet
            assert first["reasons"] == dict.fromkeys(REASONS, 0)
            assert (first["triggers"], first["recent"]) == ([], [])
            assert second["t"] > first["t"] >= 0  # engine time
            # each adapter is asked with the loop's time (retry deadlines are on it)
            assert vts.asked and vts.asked[-1] <= asyncio.get_running_loop().time()
            assert "status" not in await _kinds(watcher, 1.3)
            await page.send(SUBSCRIBE)  # subscribing twice changes nothing
            kinds = await _kinds(page, 1.6)
            assert 1 <= kinds.count("status") <= 2


async def test_the_status_loop_stops_when_the_last_subscriber_leaves() -> None:
    async with running() as server:
        async with connect(server.ws_url) as page:
            await page.send(SUBSCRIBE)
            await _next(page, "status")
            task = server._status_task
            assert task is not None and not task.done()
        for _ in range(300):
            if task.done():
                break
            await asyncio.sleep(0.01)
        assert task.done(), "nobody subscribed: nobody pays for status"
        sent = server.status_sent
        await asyncio.sleep(1.2)
        assert server.status_sent == sent
        async with connect(server.ws_url) as page:  # a new subscriber starts it again
            await page.send(SUBSCRIBE)
            await _next(page, "status")
            await _next(page, "status")


async def test_the_engine_part_and_a_broken_adapter() -> None:
    engine = Reporter(KeywordAnalyser(), fps=30)
    fine = Link(LinkStatus("osc", LinkState.SENDING, "to 127.0.0.1:9000, 3 sent"))
    async with running(engine) as server:
        server.show_links([Broken(), fine], [])
        async with connect(server.ws_url) as page:
            await page.send(SUBSCRIBE)
            status = await _next(page, "status")
            assert status["outputs"] == [
                {"name": "Broken", "state": "stopped", "detail": "status unknown (see the log)"},
                {"name": "osc", "state": "sending", "detail": "to 127.0.0.1:9000, 3 sent"}]
            assert status["reasons"] == {"rate": 2, "calm": 1}
            assert status["triggers"] == [{"name": "hug", "cooldown": 30.0}]
            assert status["recent"] == [{"id": 1, "text": "so happy", "moved": True}]
            engine.part = {}  # then the engine's status fails
            engine.control_status = lambda: 1 / 0  # type: ignore[method-assign,assignment,return-value]
            status = await _next(page, "status")
            assert status["reasons"] == {} and len(status["outputs"]) == 2
            # and the connection lives on: a line still goes through
            await page.send(json.dumps({"type": "text", "text": "happy"}))
            assert (await _next(page, "analysis"))["text"] == "happy"


@pytest.mark.parametrize(("message", "error"), [
    ({"type": "subscribe"}, "'topic' must be one of status"),
    ({"type": "subscribe", "topic": "frames"}, "'topic' must be one of status"),
    ({"type": "subscribe", "topic": "status", "every": 0.001}, "unknown field 'every'"),
])
async def test_a_bad_subscribe_is_refused(message: dict[str, Any], error: str) -> None:
    async with running() as server, connect(server.ws_url) as page:
        await page.send(json.dumps(message))
        reply = await _next(page, "error")
        assert reply["error"] == "bad_message" and error in reply["message"]
        assert "status" not in await _kinds(page, 1.3)


def test_subscribe_decodes() -> None:
    assert messages.decode_client(SUBSCRIBE) == messages.SubscribeRequest("status")


async def test_udp_outputs_report_sending_with_their_counts() -> None:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx:
        rx.bind(("127.0.0.1", 0))
        out = OscOutput("127.0.0.1", rx.getsockname()[1])
        assert out.status(0.0) == (LinkStatus("osc", LinkState.STOPPED, "not sending"),)
        await out.start(Engine(KeywordAnalyser()).info)
        frame = Frame(1, 0.0, dict.fromkeys(AU_NAMES, 0.0), dict.fromkeys(EMOTIONS, 0.0), 0)
        out.send_frame(frame)
        (link,) = out.status(0.0)
        assert link.state is LinkState.SENDING
        assert link.detail == f"to 127.0.0.1:{rx.getsockname()[1]}, {out.sent} sent"
        assert out.sent >= 1
        await out.close()
    assert out.status(0.0)[0].state is LinkState.STOPPED


def _get(url: str) -> tuple[int, str, bytes]:
    with urllib.request.urlopen(url, timeout=5) as resp:
        return resp.status, resp.headers["Content-Type"], resp.read()


async def test_the_page_is_served_at_control() -> None:
    async with running() as server:
        for path in ("control", "control.html"):
            status, kind, body = await asyncio.to_thread(_get, server.http_url + path)
            assert status == 200 and kind == "text/html; charset=utf-8"
            assert b'<script src="control.js"></script>' in body
        for path, kind in (("control.js", "text/javascript"), ("control.css", "text/css")):
            status, got, _ = await asyncio.to_thread(_get, server.http_url + path)
            assert status == 200 and got.startswith(kind)


def test_retrying_counts_whole_seconds_up() -> None:
    def words(at: float, now: float) -> str:
        link = LinkStatus.retrying("vts", at, now)
        assert link.state is LinkState.RETRYING
        return link.detail

    assert words(14.0, 10.0) == "retrying in 4 s"
    assert words(10.2, 10.0) == "retrying in 1 s"  # never "in 0 s" while still waiting
    assert words(10.0, 10.0) == words(9.0, 10.0) == "retrying now"
