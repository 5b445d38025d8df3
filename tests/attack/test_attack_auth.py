"""Remote use is authenticated (issue 11 item 6): with ``--allow-remote``, WebSocket clients and
OSC senders on other machines need the token; clients on this machine, as without remote use,
do not. The "other machine" is this one reached through its network address, so the server
sees a non-loopback peer over real sockets."""

from __future__ import annotations

import asyncio
import os
import re
import socket
import stat
import subprocess
import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

import pytest
from attack.battery import attacks as attack
from fixtures.doubles import KeywordAnalyser
from fixtures.network import lan_address
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

from adapters.osc_in import OscInput
from adapters.ws_server import WebSocketServer, WsConfig
from streamer.contract.frame import TextEvent
from streamer.endpoint import is_loopback_host
from streamer.engine.engine import Engine
from streamer.pipeline import Pipeline

TOKEN = "s3cret-token-of-16-bytes"


LAN = lan_address()
needs_lan = pytest.mark.skipif(LAN is None, reason="this machine has no network address "
                               "to reach itself as a remote peer")


def test_loopback_covers_the_addresses_peers_arrive_from() -> None:
    assert all(map(is_loopback_host, ("127.0.0.1", "127.5.5.5", "::1", "::ffff:127.0.0.1",
                                      "localhost")))
    assert not any(map(is_loopback_host, ("192.0.2.2", "::ffff:10.0.0.1", "fe80::1%eth0",
                                          "0.0.0.0", "example.org")))


@asynccontextmanager
async def _server(token: str | None) -> AsyncIterator[WebSocketServer]:
    engine = Engine(KeywordAnalyser(), fps=30)
    server = WebSocketServer(WsConfig(host="0.0.0.0", port=0, token=token), control=engine)
    await server.start(engine.info)
    engine.outputs.append(server)
    task = asyncio.create_task(engine.run())
    try:
        yield server
    finally:
        engine.stop()
        await task
        await server.close()


async def _status(url: str, **kwargs: object) -> int:
    try:
        async with connect(url, open_timeout=5, **kwargs) as ws:  # type: ignore[arg-type]
            assert '"hello"' in str(await ws.recv())
            return 101
    except InvalidStatus as exc:
        return exc.response.status_code


@needs_lan
async def test_remote_websocket_clients_need_the_token() -> None:
    async with _server(TOKEN) as server:
        remote = f"ws://{LAN}:{server.port}/ws"
        assert await _status(remote) == 401
        assert await _status(remote + "?token=wrong") == 401
        assert await _status(remote + f"?token={TOKEN}") == 101
        assert await _status(remote, additional_headers={"Authorization": f"Bearer {TOKEN}"}) \
            == 101
        assert await _status(f"ws://127.0.0.1:{server.port}/ws") == 101, "local: no token"
        # The viewer page itself loads from anywhere; it hands ?token= on to /ws.
        status = await asyncio.to_thread(attack.http_get, server.port, "/")
        assert status == 200


def _get_from(host: str, port: int, path: str) -> tuple[int, bytes]:
    """GET ``path`` over a socket to ``host`` (a LAN address: the server sees a remote peer)."""
    with socket.create_connection((host, port), 5) as sock:
        sock.sendall(f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\nConnection: close"
                     "\r\n\r\n".encode())
        data = b""
        while chunk := sock.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    match = re.match(rb"HTTP/1\.[01] (\d{3})", head)
    assert match, head
    return int(match.group(1)), body


@needs_lan
@pytest.mark.parametrize("path", ["/control", "/control.html", "/contr%6Fl"])
async def test_the_control_page_is_for_this_machine_or_the_token(path: str) -> None:
    assert LAN is not None
    async with _server(None) as server:  # remote use off: only this machine
        status, body = await asyncio.to_thread(_get_from, LAN, server.port, path)
        assert status == 403 and b"--allow-remote" in body
        status, body = await asyncio.to_thread(_get_from, "127.0.0.1", server.port, path)
        assert status == 200 and b"Kansei Face control" in body
    async with _server(TOKEN) as server:  # remote use on: behind the token
        for query in ("", "?token=wrong", "?token="):
            status, body = await asyncio.to_thread(_get_from, LAN, server.port, path + query)
            assert status == 401 and b"token" in body, query
        status, body = await asyncio.to_thread(_get_from, LAN, server.port,
                                               f"{path}?token={TOKEN}")
        assert status == 200 and b"control.js" in body
        status, _ = await asyncio.to_thread(_get_from, "127.0.0.1", server.port, path)
        assert status == 200, "this machine needs no token"
        # and the page's socket needs the token too: the page hands it on to /ws
        assert await _status(f"ws://{LAN}:{server.port}/ws") == 401


@needs_lan
async def test_without_remote_use_no_token_is_asked() -> None:
    async with _server(None) as server:
        assert await _status(f"ws://{LAN}:{server.port}/ws") == 101


class _Sink:
    def __init__(self) -> None:
        self.texts: list[str] = []

    def __call__(self, event: TextEvent) -> None:
        self.texts.append(event.text)


def _send_from(source: str, port: int, data: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        tx.bind((source, 0))  # a new source port each time, as oscsend does
        tx.sendto(data, (source, port))


def _bundle(*messages: bytes) -> bytes:
    import struct

    body = b"".join(struct.pack(">i", len(m)) + m for m in messages)
    return b"#bundle\x00" + bytes(7) + b"\x01" + body


@needs_lan
async def test_remote_osc_hosts_need_the_token() -> None:
    assert LAN is not None
    sink = _Sink()
    osc_in = OscInput("0.0.0.0", 0, token=TOKEN)
    await osc_in.start(sink)  # type: ignore[arg-type]
    text = attack.osc_message("/kansei/text", "from afar")
    auth = attack.osc_message("/kansei/auth", TOKEN)
    try:
        async def sent(source: str, data: bytes) -> list[str]:
            before = len(sink.texts)
            _send_from(source, osc_in.port, data)
            await asyncio.sleep(0.1)
            return sink.texts[before:]

        assert await sent(LAN, text) == [], "no token yet"
        assert await sent(LAN, _bundle(attack.osc_message("/kansei/auth", "wrong"), text)) == []
        assert await sent(LAN, _bundle(auth, text)) == ["from afar"], "token first in a bundle"
        assert await sent(LAN, text) == ["from afar"], "the host stays trusted a while"
        assert await sent("127.0.0.1", attack.osc_message("/kansei/text", "local")) == \
            ["local"]
    finally:
        await osc_in.close()
    assert osc_in.rejected == 2


@needs_lan
def test_serve_with_allow_remote_makes_keeps_and_asks_for_a_token(
        pipeline: Pipeline, tmp_path: Path) -> None:
    env = {"KANSEI_CONFIG_DIR": str(tmp_path / "config")}
    srv = attack.Server(tmp_path, ("--allow-remote",), watch=False, env=env)
    srv.kill()
    # The first start made a token and kept it owner-only; the line names the file only.
    said = srv.log_text()
    match = re.search(r"remote use: a new token was made and kept in (\S+);", said)
    assert match, said
    kept = Path(match.group(1))
    token = kept.read_text(encoding="utf-8").strip()
    assert token not in said
    if os.name == "posix":
        assert stat.S_IMODE(kept.stat().st_mode) == 0o600
    proc = subprocess.Popen(
        [sys.executable, "-m", "streamer", "serve", "--allow-remote", "--ws", "0.0.0.0:0"],
        stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
        env={**os.environ, **env, "PYTHONUNBUFFERED": "1"})
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()
        while "listening" not in line:
            assert "new token" not in line and token not in line, "the kept one is used"
            assert line, "serve exited"
            line = proc.stderr.readline()
        port = int(re.search(r":(\d+)/ws", line).group(1))  # type: ignore[union-attr]

        async def statuses() -> tuple[int, int]:
            remote = f"ws://{LAN}:{port}/ws"
            return await _status(remote), await _status(remote + f"?token={token}")

        assert asyncio.run(statuses()) == (401, 101)
    finally:
        proc.terminate()
        assert proc.wait(10) == 0
