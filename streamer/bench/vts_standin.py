"""A stand-in VTube Studio for ``kansei bench``, in its own process so its CPU is not counted
against the plugin's: answers every request with its response type (the session counts as
authenticated, the parameter list is empty so every mapped parameter is sent). Speed only —
the protocol itself is tested against a full peer in tests/fixtures/vts_peer.py.

For ``python3 -m tests.attack.battery`` it can also misbehave (``--mode``): ``reject`` grants every
token and refuses every one; ``flood`` sends ~100-byte events as fast as the connection
takes them; ``huge`` answers the first request with one 50 MB message. It prints one line
per thing it counts (``connection``, ``token``, ``auth``, ``flood N``) for the attack to
read (in the default mode, only the port).

    python3 -m streamer.bench.vts_standin [--mode MODE]   prints "PORT <n>", serves until
                                                          stdin closes
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import sys
from typing import Any

from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed

__all__ = ["MODES", "main"]

MODES = ("answer", "reject", "flood", "huge")
_STATE = {"active": True, "vTubeStudioVersion": "bench", "currentSessionAuthenticated": True}
_HUGE = 50 * 2 ** 20
_EVENT = json.dumps({"apiName": "VTubeStudioPublicAPI", "apiVersion": "1.0", "timestamp": 0,
                     "messageType": "ModelMovedEvent", "requestID": "flood",
                     "data": {"modelID": "bench"}})


def _say(line: str) -> None:
    print(line, flush=True)


def _reply(request: dict[str, Any], kind: str, data: dict[str, Any]) -> str:
    return json.dumps({"apiName": "VTubeStudioPublicAPI", "apiVersion": "1.0",
                       "timestamp": 0, "requestID": request.get("requestID", ""),
                       "messageType": kind + "Response", "data": data})


def _answer(text: str | bytes, mode: str = "answer") -> str:
    request: dict[str, Any] = json.loads(text)
    kind = str(request.get("messageType", "")).removesuffix("Request")
    data: dict[str, Any] = {}
    if kind == "APIState":
        data = dict(_STATE, currentSessionAuthenticated=mode != "reject")
    elif mode == "reject" and kind == "AuthenticationToken":
        _say("token")
        data = {"authenticationToken": "t" * 64}
    elif mode == "reject" and kind == "Authentication":
        _say("auth")
        data = {"authenticated": False, "reason": "refused (bench)"}
    return _reply(request, kind, data)


async def _flood(connection: ServerConnection) -> None:
    sent = 0
    with contextlib.suppress(ConnectionClosed):
        while True:
            for _ in range(256):
                await connection.send(_EVENT)
            sent += 256
            if sent % 4096 == 0:
                _say(f"flood {sent}")
            await asyncio.sleep(0)


def _handler(mode: str) -> Any:
    async def handle(connection: ServerConnection) -> None:
        if mode != "answer":
            _say("connection")
        flood = asyncio.create_task(_flood(connection)) if mode == "flood" else None
        try:
            async for message in connection:
                if mode == "huge":
                    await connection.send("x" * _HUGE)
                    continue
                await connection.send(_answer(message, mode))
        except ConnectionClosed:
            pass
        finally:
            if flood is not None:
                flood.cancel()
    return handle


async def _main(mode: str) -> None:
    async with serve(_handler(mode), "127.0.0.1", 0, compression=None) as server:
        _say(f"PORT {server.sockets[0].getsockname()[1]}")
        await asyncio.get_running_loop().run_in_executor(None, sys.stdin.read)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python3 -m streamer.bench.vts_standin")
    parser.add_argument("--mode", choices=MODES, default="answer")
    args = parser.parse_args(argv)
    asyncio.run(_main(args.mode))


if __name__ == "__main__":
    main()
