"""``POST /api/avatar``: a dropped VRM kept in the config directory's ``avatars/``, over real
loopback sockets and a real HTTP client (urllib), with a VRM the suite builds itself. What
is not a VRM, too large, badly named, of another type or origin, or over the folder's
limits is refused with its one line, and nothing is written."""

from __future__ import annotations

import asyncio
import json
import socket
import urllib.error
import urllib.request
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import pytest
from fixtures.doubles import KeywordAnalyser
from fixtures.vrm_builder import build_vrm, glb
from websockets.asyncio.client import connect

import adapters.avatars
from adapters.avatars import AVATAR_MAX_BYTES, UPLOAD_PATH, kept_name
from adapters.ws_server import WebSocketServer, WsConfig
from streamer.engine import Engine

VRM = "model/gltf-binary"


@asynccontextmanager
async def serving(folder: Path | None) -> AsyncIterator[WebSocketServer]:
    server = WebSocketServer(WsConfig(port=0, ping_interval=None, avatars_dir=folder))
    await server.start(Engine(KeywordAnalyser(), fps=60).info)
    try:
        yield server
    finally:
        await server.close()


def _request(url: str, body: bytes | None, headers: dict[str, str], method: str = "POST"
             ) -> tuple[int, bytes]:
    request = urllib.request.Request(url, data=body, method=method, headers=headers)
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    try:
        with opener.open(request, timeout=30) as answer:
            return answer.status, answer.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


async def upload(server: WebSocketServer, name: str, body: bytes, kind: str = VRM,
                 **headers: str) -> tuple[int, dict[str, Any]]:
    url = f"http://127.0.0.1:{server.port}{UPLOAD_PATH}?name={urllib.request.quote(name)}"
    status, data = await asyncio.to_thread(_request, url, body,
                                           {"Content-Type": kind, **headers})
    return status, json.loads(data)


def written(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


async def test_a_model_is_kept_under_a_safe_name_served_and_listed(tmp_path: Path) -> None:
    folder = tmp_path / "avatars"
    model = build_vrm("1.0")
    async with serving(folder) as server:
        status, answer = await upload(server, "My Model.vrm", model,
                                      Origin=f"http://127.0.0.1:{server.port}")
        assert (status, answer) == (201, {"type": "avatar", "name": "My-Model",
                                          "url": "/avatar/My-Model.vrm"})
        assert written(folder) == ["My-Model.vrm"], "no temporary file left"
        assert (folder / "My-Model.vrm").read_bytes() == model
        status, body = await asyncio.to_thread(
            _request, f"http://127.0.0.1:{server.port}/avatar/My-Model.vrm", None, {}, "GET")
        assert (status, body) == (200, model)
        async with connect(server.ws_url, compression=None) as ws:
            hello = json.loads(await ws.recv())
        assert hello["avatars"] == ["My-Model"]
        # The same name again replaces the model (a re-export), not a second file.
        status, _ = await upload(server, "My Model.vrm", build_vrm("0.0"))
        assert status == 201 and written(folder) == ["My-Model.vrm"]


@pytest.mark.parametrize(("body", "kind", "status", "says"), [
    (b"just some text, not a model", VRM, 415, "is not a VRM model"),
    (glb({"asset": {"version": "2.0"}}, b""), VRM, 415, "no VRMC_vrm or VRM extension"),
    (b"x", "text/plain", 415, "Content-Type: model/gltf-binary"),
])
async def test_what_is_not_a_vrm_is_refused_and_nothing_is_written(
        tmp_path: Path, body: bytes, kind: str, status: int, says: str) -> None:
    folder = tmp_path / "avatars"
    async with serving(folder) as server:
        got, answer = await upload(server, "notes.vrm", body, kind)
    assert got == status and says in answer["message"]
    assert written(folder) == []


async def test_an_oversize_model_is_refused_by_its_length_before_its_body_is_read(
        tmp_path: Path) -> None:
    folder = tmp_path / "avatars"
    async with serving(folder) as server:
        with socket.create_connection(("127.0.0.1", server.port), timeout=10) as sock:
            sock.sendall((f"POST {UPLOAD_PATH}?name=huge.vrm HTTP/1.1\r\nHost: x\r\n"
                          f"Content-Type: {VRM}\r\nContent-Length: {AVATAR_MAX_BYTES + 1}"
                          "\r\n\r\n").encode())
            answer = await asyncio.to_thread(sock.recv, 4096)  # no byte of body sent
    assert answer.startswith(b"HTTP/1.1 413 ") and str(AVATAR_MAX_BYTES).encode() in answer
    assert written(folder) == []


async def test_bad_names_another_origin_and_no_config_directory_are_refused(
        tmp_path: Path) -> None:
    folder = tmp_path / "avatars"
    model = build_vrm("1.0")
    async with serving(folder) as server:
        assert (await upload(server, "current.vrm", model))[0] == 400
        assert (await upload(server, "~~~.vrm", model))[0] == 400
        status, answer = await upload(server, "a.vrm", model, Origin="http://evil.example")
        assert status == 403 and "origin" in answer["message"]
    assert written(folder) == []
    async with serving(None) as server:
        status, answer = await upload(server, "a.vrm", model)
        assert status == 404 and "keeps no models" in answer["message"]


async def test_the_folders_count_and_size_are_bounded(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    folder = tmp_path / "avatars"
    model = build_vrm("1.0")
    monkeypatch.setattr(adapters.avatars, "MAX_KEPT", 2)
    async with serving(folder) as server:
        assert (await upload(server, "one.vrm", model))[0] == 201
        assert (await upload(server, "two.vrm", model))[0] == 201
        status, answer = await upload(server, "three.vrm", model)
        assert status == 507 and "delete some there" in answer["message"]
        assert (await upload(server, "two.vrm", model))[0] == 201, "a replacement fits"
        monkeypatch.setattr(adapters.avatars, "MAX_KEPT", 100)
        monkeypatch.setattr(adapters.avatars, "KEPT_MAX_BYTES", 3 * len(model) - 1)
        status, answer = await upload(server, "three.vrm", model)
        assert status == 507 and "MB are kept" in answer["message"]
    assert written(folder) == ["one.vrm", "two.vrm"]


async def test_one_upload_at_a_time(tmp_path: Path) -> None:
    folder = tmp_path / "avatars"
    async with serving(folder) as server:
        with socket.create_connection(("127.0.0.1", server.port), timeout=10) as first:
            first.sendall((f"POST {UPLOAD_PATH}?name=slow.vrm HTTP/1.1\r\nHost: x\r\n"
                           f"Content-Type: {VRM}\r\nContent-Length: 1000\r\n\r\n").encode()
                          + b"x" * 10)  # the rest never comes: the slot stays taken
            await asyncio.sleep(0.2)
            status, answer = await upload(server, "b.vrm", build_vrm("1.0"))
            assert status == 503 and "another model" in answer["message"]
        await asyncio.sleep(0.2)  # the first connection closed: the slot is free again
        assert (await upload(server, "b.vrm", build_vrm("1.0")))[0] == 201


def test_kept_names() -> None:
    assert kept_name("My Model.vrm") == "My-Model"
    assert kept_name("a_b-c.VRM") == "a_b-c"
    assert kept_name("x" * 80 + ".vrm") == "x" * 40
