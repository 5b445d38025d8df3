"""The doctor's network probes against real loopback sockets and servers."""

from __future__ import annotations

import asyncio
import json
import socket
import time

import pytest
from doctor_peers import fake_vts, http_server, silent_tcp, vts_state_response

from adapters.ws_server import WebSocketServer, WsConfig
from streamer.contract.ports import EngineInfo
from streamer.doctor.probes import VTS_API_NAME, ask_vts, port_state, viewer_at
from streamer.endpoint import Endpoint


def _free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def test_a_port_someone_listens_on_is_in_use_and_free_once_closed() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen(1)
        port = int(sock.getsockname()[1])
        assert port_state(Endpoint("127.0.0.1", port)) == "in_use"
    assert port_state(Endpoint("127.0.0.1", port)) == "free"


def test_probing_a_free_port_leaves_it_free() -> None:
    port = _free_port()
    assert port_state(Endpoint("127.0.0.1", port)) == "free"
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", port))  # nothing stayed bound


def test_udp_ports_are_probed_as_udp() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port = int(sock.getsockname()[1])
        assert port_state(Endpoint("127.0.0.1", port), "udp") == "in_use"
    assert port_state(Endpoint("127.0.0.1", port), "udp") == "free"


def test_an_address_of_another_machine_is_not_here() -> None:
    # 192.0.2.0/24 is TEST-NET-1 (RFC 5737): never an address of this machine.
    assert port_state(Endpoint("192.0.2.1", 8765)) == "not_here"


async def test_a_running_viewer_is_recognised_and_other_servers_are_not() -> None:
    server = WebSocketServer(WsConfig(host="127.0.0.1", port=0))
    await server.start(EngineInfo(fps=60.0))
    try:
        where = Endpoint("127.0.0.1", server.port)
        assert await asyncio.to_thread(viewer_at, where, 2.0)
        assert await asyncio.to_thread(port_state, where) == "in_use"
    finally:
        await server.close()
    with http_server() as port:
        assert not viewer_at(Endpoint("127.0.0.1", port), 2.0)
    assert not viewer_at(Endpoint("127.0.0.1", _free_port()), 2.0)


def test_vts_answering_api_state_is_running_with_its_version() -> None:
    with fake_vts() as (url, received):
        answer = ask_vts(url, timeout=2.0)
    assert answer.running and answer.problem is None
    assert answer.version == "1.28.15" and answer.active
    (request,) = received
    assert request["apiName"] == VTS_API_NAME and request["messageType"] == "APIStateRequest"
    assert request["apiVersion"] == "1.0" and 0 < len(request["requestID"]) <= 64


def test_vts_with_the_api_off_says_so() -> None:
    with fake_vts(lambda r: json.dumps(vts_state_response(r, active=False))) as (url, _):
        answer = ask_vts(url, timeout=2.0)
    assert answer.running and not answer.active and answer.problem is None


def test_nothing_listening_is_not_running() -> None:
    answer = ask_vts(f"ws://127.0.0.1:{_free_port()}", timeout=1.0)
    assert not answer.running and answer.reason


@pytest.mark.parametrize(("reply", "problem"), [
    ("not json at all", "not JSON"),
    (json.dumps({"apiName": "SomethingElse"}), "not VTube Studio's API"),
    (json.dumps({"apiName": VTS_API_NAME, "messageType": "APIError", "data": {}}),
     "instead of APIStateResponse"),
    (json.dumps({"apiName": VTS_API_NAME, "messageType": "APIStateResponse"}), "without data"),
])
def test_a_websocket_answering_nonsense_is_running_but_not_vts(reply: str, problem: str) -> None:
    with fake_vts(lambda _r: reply) as (url, _):
        answer = ask_vts(url, timeout=2.0)
    assert answer.running and answer.problem is not None and problem in answer.problem


def test_a_plain_http_server_on_the_vts_port_is_not_a_websocket() -> None:
    with http_server() as port:
        answer = ask_vts(f"ws://127.0.0.1:{port}", timeout=2.0)
    assert answer.running and answer.problem is not None and "WebSocket" in answer.problem


@pytest.mark.parametrize("silent", ["tcp", "websocket"])
def test_a_peer_that_never_answers_costs_at_most_the_timeout(silent: str) -> None:
    timeout = 0.3
    if silent == "tcp":
        with silent_tcp() as port:
            start = time.monotonic()
            answer = ask_vts(f"ws://127.0.0.1:{port}", timeout=timeout)
    else:
        with fake_vts(lambda _r: None) as (url, _):
            start = time.monotonic()
            answer = ask_vts(url, timeout=timeout)
    took = time.monotonic() - start
    assert answer.running and answer.problem is not None and "said nothing" in answer.problem
    assert took < timeout + 1.0, took
