"""A stand-in for Twitch EventSub for ``kansei bench chat``: bursts of notifications over the
EventSub WebSocket transport, and just enough of the Helix and OAuth endpoints for a client
to get there.

HTTP answers ``GET /oauth2/validate`` (any token: the bench's, with every scope),
``GET /helix/users`` (one user) and ``POST /helix/eventsub/subscriptions`` (202) with the
shapes of the public reference; nothing is checked: this is a load generator, not a peer
(the test peer, tests/fixtures/eventsub_peer.py, is the one that checks). The WebSocket
(``/ws``) says ``session_welcome``, waits ``--idle`` s after the last subscription, then
alternates a burst of ``--burst`` notifications spread over one second (cheers with text,
redemptions with text, follows, subs, resubs, gifts, raids) with ``--cycle`` - 1 s of
silence (keepalives), until ``--seconds`` have passed.

Run as ``python -m streamer.bench.eventsub_server --burst 500 --cycle 10 --seconds 60`` it
prints ``port WS_PORT HTTP_PORT``; bound to 127.0.0.1 only.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import sys
from typing import Any, Final

from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed

__all__ = ["notification"]

_TEXTS: Final = ("so happy for you", "love this stream", "that was scary", "noooo why",
                 "gg wp", "what a play", "im so sad", "angry rn", "wow amazing", "hi chat")
_KINDS: Final = ("channel.cheer", "channel.channel_points_custom_reward_redemption.add",
                 "channel.follow", "channel.subscribe", "channel.subscription.message",
                 "channel.subscription.gift", "channel.raid")
_SCOPES: Final = ("channel:read:redemptions", "bits:read", "moderator:read:followers",
                  "channel:read:subscriptions", "channel:read:hype_train")


def _event(kind: str, n: int, rng: random.Random) -> dict[str, Any]:
    user = {"user_id": str(10_000 + n % 500), "user_login": f"viewer{n % 500}",
            "user_name": f"Viewer{n % 500}", "broadcaster_user_id": "1",
            "broadcaster_user_login": "bench", "broadcaster_user_name": "Bench"}
    text = rng.choice(_TEXTS)
    if kind == "channel.cheer":
        return {**user, "is_anonymous": False, "message": f"Cheer100 {text}", "bits": 100}
    if kind == "channel.channel_points_custom_reward_redemption.add":
        return {**user, "id": f"r{n}", "user_input": text, "status": "unfulfilled",
                "reward": {"id": "rew1", "title": "Hug me", "cost": 100, "prompt": ""}}
    if kind == "channel.subscription.message":
        return {**user, "tier": "1000", "message": {"text": text, "emotes": []},
                "cumulative_months": 3, "duration_months": 1}
    if kind == "channel.subscription.gift":
        return {**user, "total": 5, "tier": "1000", "is_anonymous": False}
    if kind == "channel.raid":
        return {"from_broadcaster_user_id": user["user_id"],
                "from_broadcaster_user_login": user["user_login"],
                "from_broadcaster_user_name": user["user_name"],
                "to_broadcaster_user_id": "1", "to_broadcaster_user_login": "bench",
                "to_broadcaster_user_name": "Bench", "viewers": 10}
    if kind == "channel.subscribe":
        return {**user, "tier": "1000", "is_gift": False}
    return {**user, "followed_at": "2026-12-24T00:00:00Z"}


def notification(n: int, rng: random.Random, session: str = "bench") -> str:
    """The ``n``-th notification of a burst, as JSON text."""
    kind = _KINDS[n % len(_KINDS)] if n % 3 else "channel.cheer"
    return json.dumps({
        "metadata": {"message_id": f"m{n}", "message_type": "notification",
                     "message_timestamp": "2026-12-24T00:00:00.000000000Z",
                     "subscription_type": kind, "subscription_version": "1"},
        "payload": {"subscription": {"id": f"s{kind}", "type": kind, "version": "1",
                                     "status": "enabled", "cost": 0,
                                     "transport": {"method": "websocket",
                                                   "session_id": session}},
                    "event": _event(kind, n, rng)}})


class _Bench:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.subscribed = asyncio.Event()
        self._last_sub = 0.0

    async def http(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            line = await reader.readline()
            path = line.split(b" ")[1].decode("latin-1") if line.count(b" ") >= 2 else "/"
            length = 0
            while (header := await reader.readline()).strip():
                key, _, value = header.decode("latin-1").partition(":")
                if key.strip().lower() == "content-length" and value.strip().isdigit():
                    length = min(int(value), 1 << 16)
            if length:
                await reader.readexactly(length)
            status, body = self._answer(path)
            data = json.dumps(body).encode()
            writer.write(f"HTTP/1.1 {status} OK\r\nContent-Type: application/json\r\n"
                         f"Content-Length: {len(data)}\r\nConnection: close\r\n\r\n".encode()
                         + data)
            await writer.drain()
        except (ConnectionError, asyncio.IncompleteReadError):
            pass
        finally:
            writer.close()

    def _answer(self, path: str) -> tuple[int, Any]:
        if path.startswith("/oauth2/validate"):
            return 200, {"client_id": "bench", "login": "bench", "user_id": "1",
                         "scopes": list(_SCOPES), "expires_in": 14400}
        if path.startswith("/helix/users"):
            return 200, {"data": [{"id": "1", "login": "bench", "display_name": "Bench"}]}
        if path.startswith("/helix/eventsub/subscriptions"):
            self._last_sub = asyncio.get_running_loop().time()
            self.subscribed.set()
            return 202, {"data": [{"id": "s", "status": "enabled"}], "total": 1,
                         "total_cost": 0, "max_total_cost": 10}
        return 404, {"error": "Not Found", "status": 404, "message": ""}

    async def socket(self, ws: ServerConnection) -> None:
        a = self.args
        loop = asyncio.get_running_loop()
        rng = random.Random(7)
        keepalive = json.dumps({"metadata": {"message_id": "k", "message_type":
                                             "session_keepalive"}, "payload": {}})
        try:
            await ws.send(json.dumps({
                "metadata": {"message_id": "w", "message_type": "session_welcome"},
                "payload": {"session": {"id": "bench", "status": "connected",
                                        "keepalive_timeout_seconds": 10,
                                        "reconnect_url": None}}}))
            await self.subscribed.wait()
            while loop.time() - self._last_sub < 0.5:  # the rest of the subscriptions
                await asyncio.sleep(0.1)
            await asyncio.sleep(a.idle)
            end = loop.time() + a.seconds
            n = 0
            while loop.time() < end:
                start = loop.time()
                for i in range(a.burst):  # spread over one second
                    await ws.send(notification(n, rng))
                    n += 1
                    await asyncio.sleep(max(0.0, start + (i + 1) / a.burst - loop.time()))
                quiet_until = start + a.cycle
                while loop.time() < quiet_until:
                    await asyncio.sleep(min(5.0, max(0.0, quiet_until - loop.time())))
                    await ws.send(keepalive)
            await ws.wait_closed()
        except ConnectionClosed:
            pass


async def _main(args: argparse.Namespace) -> None:
    bench = _Bench(args)
    async with serve(bench.socket, "127.0.0.1", 0, ping_interval=None,
                     compression=None) as ws_server:
        http = await asyncio.start_server(bench.http, "127.0.0.1", 0)
        ws_port = next(iter(ws_server.sockets)).getsockname()[1]
        print(f"port {ws_port} {http.sockets[0].getsockname()[1]}", flush=True)
        await asyncio.sleep(args.seconds + args.idle + 120)  # ended by the bench before


if __name__ == "__main__":  # pragma: no cover
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--burst", type=int, default=500)
    parser.add_argument("--cycle", type=float, default=10.0)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--idle", type=float, default=2.0)
    try:
        asyncio.run(_main(parser.parse_args()))
    except KeyboardInterrupt:
        sys.exit(0)
