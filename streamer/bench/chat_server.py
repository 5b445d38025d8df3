"""A Twitch-dialect IRC server for benchmarks and tests: it registers a client the way Twitch
does, then replays recorded Twitch lines or generates a flood of realistic ones.

It speaks just enough: ``CAP LS`` (offering ``twitch.tv/tags``, ``twitch.tv/commands`` and
``twitch.tv/membership``, so a client that negotiates finds the Twitch dialect on any
server), ``CAP REQ`` (ACK), ``CAP END``, ``PASS``, ``NICK`` (then Twitch's welcome and MOTD),
``JOIN`` (then the JOIN echo, NAMES and ROOMSTATE, then the script), ``PING`` -> ``PONG``.
A script line ``@@PAUSE 0.5`` waits that long; ``@@SYNC`` waits until the client has read
everything sent before it (it answers a ``PING`` sent after it); ``@@HOLD`` waits until the
test sets :attr:`ReplayServer.hold` (it has seen what the lines before did).
Every line a client sends is kept in :attr:`ReplayServer.received`, so tests can check that
a read-only client sent nothing else.

Run as ``python -m streamer.bench.chat_server --rate 200 --users 500 --seconds 60`` it prints
``port N`` and floods whoever joins.

:class:`HostileServer` is the other kind of peer, for attacks: it registers a client without
looking at what it sends, then floods it (``PING``, chat lines, lines of 1,200 tags,
``USERNOTICE``/``CLEARCHAT``/``NOTICE`` spam) without reading anything more, or says
``RECONNECT`` on every connection.
"""

from __future__ import annotations

import argparse
import asyncio
import random
import socket
import ssl
import sys
import threading
import zlib
from collections.abc import AsyncIterator, Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from irctokens.line import tokenise

__all__ = [
    "HOLD",
    "HOSTILE_MODES",
    "PAUSE",
    "SYNC",
    "HostileServer",
    "ReplayServer",
    "chat",
    "cheer",
    "flood_lines",
    "hostile_lines",
    "raid",
    "read_script",
    "redemption",
    "usernotice",
]

#: A script line ``@@PAUSE 0.5`` waits that long before the next line.
PAUSE: Final = "@@PAUSE"
#: A script line ``@@SYNC`` waits until the client has answered a ``PING`` sent after every
#: line before it: the client has read them all, however slowly (a server-side pause is not
#: a pause on a client still working off a backlog).
SYNC: Final = "@@SYNC"
#: A script line ``@@HOLD`` waits until :attr:`ReplayServer.hold` is set: a test that must
#: see the effect of the lines before (a viewer showing them) before the next come, however
#: long the client takes to work them off.
HOLD: Final = "@@HOLD"
#: How often an unanswered sync ``PING`` is sent again (a client over its inbound budget
#: may drop one; a client answers at most one ``PING`` a second).
SYNC_RETRY: Final = 0.5
HOST: Final = "tmi.twitch.tv"
#: The channel recorded scripts are written for; replaced by the one the client joins.
SCRIPT_CHANNEL: Final = "#kanseitest"
OFFERED_CAPS: Final = "twitch.tv/tags twitch.tv/commands twitch.tv/membership"

_WORDS: Final = ("so happy", "love this", "LUL", "that was scary", "noooo", "gg", "KEKW",
                 "what a play", "PogChamp", "im so sad", "angry rn", "wow", "hi chat",
                 "omg", "this is disgusting", "hahaha", "Kappa", "sadge", "let's go",
                 "nice", "!uptime", "monkaS")


def read_script(path: Path) -> list[str]:
    """Server lines of a recorded session file (``#`` comments and blank lines dropped)."""
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("# "):
            out.append(line)
    return out


def _welcome(nick: str) -> list[str]:
    return [f":{HOST} 001 {nick} :Welcome, GLHF!",
            f":{HOST} 002 {nick} :Your host is {HOST}",
            f":{HOST} 003 {nick} :This server is rather new",
            f":{HOST} 004 {nick} :-",
            f":{HOST} 375 {nick} :-",
            f":{HOST} 372 {nick} :You are in a maze of twisty passages, all alike.",
            f":{HOST} 376 {nick} :>"]


def _joined(nick: str, channel: str) -> list[str]:
    return [f":{nick}!{nick}@{nick}.{HOST} JOIN {channel}",
            f":{nick}.{HOST} 353 {nick} = {channel} :{nick}",
            f":{nick}.{HOST} 366 {nick} {channel} :End of /NAMES list",
            f"@emote-only=0;followers-only=-1;r9k=0;room-id=12345678;slow=0;subs-only=0 "
            f":{HOST} ROOMSTATE {channel}"]


def flood_lines(rate: float, users: int, seconds: float, idle: float = 0.0,
                cycle: float = 0.0, rng: random.Random | None = None) -> Iterable[str]:
    """After ``idle`` seconds, ``rate`` chat lines a second from ``users`` users for
    ``seconds`` in all, Twitch-tagged, with a ``@@PAUSE`` between batches (50 batches a
    second). With ``cycle``, ``cycle`` seconds of flood alternate with as many of silence
    (so a benchmark compares the two under the same machine load)."""
    rng = rng or random.Random(9)
    if idle > 0:
        yield f"{PAUSE} {idle}"
    batches = max(1, round(seconds * 50))
    per_batch = rate / 50.0
    per_cycle = round(cycle * 50)
    owed = 0.0
    n = 0
    for batch in range(batches):
        if per_cycle and batch and batch % per_cycle == 0:
            yield f"{PAUSE} {cycle}"
        owed += per_batch
        while owed >= 1.0:
            owed -= 1.0
            n += 1
            user = f"viewer{rng.randrange(users)}"
            text = rng.choice(_WORDS)
            emotes = ""
            if text in ("LUL", "KEKW", "PogChamp", "Kappa", "monkaS"):
                emotes = f"{rng.randrange(1, 10**6)}:0-{len(text) - 1}"
            sub = rng.random() < 0.2
            yield (f"@badge-info=;badges={'subscriber/3' if sub else ''};color=;"
                   f"display-name={user.title()};emotes={emotes};first-msg=0;id=bench-{n};"
                   f"mod=0;room-id=12345678;subscriber={int(sub)};tmi-sent-ts=0;turbo=0;"
                   f"user-id={10_000 + int(user[6:])};user-type= "
                   f":{user}!{user}@{user}.{HOST} PRIVMSG {SCRIPT_CHANNEL} :{text}")
        yield f"{PAUSE} 0.02"


def chat(user: str, text: str, *, badges: str = "", **tags: str) -> str:
    """A Twitch ``PRIVMSG`` from ``user`` with the tags Twitch sets (``badges`` as Twitch
    writes them: ``broadcaster/1``, ``moderator/1``, ``vip/1``, ``subscriber/12``)."""
    base = {"badge-info": "", "badges": badges, "color": "", "display-name": user.title(),
            "emotes": "", "first-msg": "0", "id": f"id-{user}-{zlib.crc32(text.encode())}",
            "mod": "1" if "moderator/" in badges else "0", "room-id": "12345678",
            "subscriber": "1" if "subscriber/" in badges else "0", "tmi-sent-ts": "0",
            "turbo": "0", "user-id": str(10_000 + sum(map(ord, user))), "user-type": ""}
    base.update(tags)
    tag_text = ";".join(f"{k.replace('_', '-')}={v}" for k, v in base.items())
    return f"@{tag_text} :{user}!{user}@{user}.{HOST} PRIVMSG {SCRIPT_CHANNEL} :{text}"


def redemption(user: str, reward_id: str, text: str) -> str:
    """A channel-point redemption that asks for text: Twitch sends it as the viewer's
    ``PRIVMSG`` with a ``custom-reward-id`` tag."""
    return chat(user, text, **{"custom-reward-id": reward_id})


def cheer(user: str, bits: int, text: str) -> str:
    """A cheer: a ``PRIVMSG`` with a ``bits`` tag."""
    return chat(user, text, bits=str(bits))


def usernotice(kind: str, user: str, text: str = "", **tags: str) -> str:
    """A ``USERNOTICE`` (``sub``, ``resub``, ``subgift``, ``submysterygift``, ``raid``...),
    with the viewer's own message if ``text``."""
    base = {"badges": "", "display-name": user.title(), "login": user, "msg-id": kind,
            "id": f"n-{kind}-{user}", "room-id": "12345678", "system-msg": kind,
            "user-id": str(10_000 + sum(map(ord, user)))}
    base.update(tags)
    tag_text = ";".join(f"{k}={v}" for k, v in base.items())
    tail = f" :{text}" if text else ""
    return f"@{tag_text} :{HOST} USERNOTICE {SCRIPT_CHANNEL}{tail}"


def raid(user: str, viewers: int) -> str:
    return usernotice("raid", user, **{"msg-param-viewerCount": str(viewers),
                                       "msg-param-displayName": user.title()})


@dataclass
class _Client:
    writer: asyncio.StreamWriter
    nick: str = ""
    negotiating: bool = False
    welcomed: bool = False
    channel: str = ""
    replay: asyncio.Task[None] | None = None
    sync_token: str = ""
    synced: asyncio.Event = field(default_factory=asyncio.Event)


@dataclass
class ReplayServer:
    """Serves ``script`` (an iterable of lines; called once per joining client) to every
    client that joins a channel. A line given as bytes is sent as it is (bad input)."""

    script: Callable[[], Iterable[str | bytes]]
    ssl_context: ssl.SSLContext | None = None
    #: close each connection after its script (a test of reconnects)
    hang_up: bool = False
    #: answer CAP LS at all (False: a server that ignores it)
    answer_cap: bool = True
    #: the script starts once this is set (a test gets its viewer ready first)
    gate: asyncio.Event | None = None
    #: a ``@@HOLD`` line waits for this (the script goes on at once without it)
    hold: asyncio.Event | None = None
    received: list[str] = field(default_factory=list)
    #: (loop time, line) of every line written to a client, for latency measurements
    stamps: list[tuple[float, str | bytes]] = field(default_factory=list)
    connections: int = 0
    port: int = 0
    sent: int = 0
    syncs: int = 0
    _server: asyncio.Server | None = None
    _clients: list[_Client] = field(default_factory=list)

    async def start(self, host: str = "127.0.0.1", port: int = 0) -> int:
        self._server = await asyncio.start_server(self._serve, host, port,
                                                  ssl=self.ssl_context)
        self.port = int(next(iter(self._server.sockets)).getsockname()[1])
        return self.port

    async def close(self) -> None:
        for client in self._clients:
            if client.replay is not None:
                client.replay.cancel()
            client.writer.close()
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()

    async def __aenter__(self) -> ReplayServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    def _send(self, client: _Client, lines: Sequence[str | bytes]) -> None:
        if not client.writer.is_closing():
            client.writer.write(b"".join(
                (line if isinstance(line, bytes) else line.encode("utf-8")) + b"\r\n"
                for line in lines))
            self.sent += len(lines)
            if len(self.stamps) < 10_000:
                now = asyncio.get_running_loop().time()
                self.stamps.extend((now, line) for line in lines)

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.connections += 1
        client = _Client(writer)
        self._clients.append(client)
        try:
            async for raw in _lines(reader):
                self.received.append(raw)
                self._on_line(client, raw)
        except (ConnectionError, asyncio.IncompleteReadError):
            pass
        finally:
            if client.replay is not None:
                client.replay.cancel()
            writer.close()

    def _on_line(self, client: _Client, raw: str) -> None:
        try:
            line = tokenise(raw)
        except (ValueError, IndexError):
            return
        cmd, params = line.command, line.params
        if cmd == "CAP" and params:
            sub = params[0].upper()
            if sub == "LS" and self.answer_cap:
                client.negotiating = True
                self._send(client, [f":{HOST} CAP * LS :{OFFERED_CAPS}"])
            elif sub == "REQ" and len(params) > 1:
                self._send(client, [f":{HOST} CAP * ACK :{params[-1]}"])
            elif sub == "END":
                client.negotiating = False
                self._welcome(client)
        elif cmd == "NICK" and params:
            client.nick = params[0]
            self._welcome(client)
        elif cmd == "JOIN" and params and client.welcomed:
            client.channel = params[0].lower()
            self._send(client, _joined(client.nick, client.channel))
            client.replay = asyncio.create_task(self._replay(client))
        elif cmd == "PING":
            self._send(client, [f":{HOST} PONG {HOST} :{params[-1] if params else HOST}"])
        elif cmd == "PONG" and params and client.sync_token and params[-1] == client.sync_token:
            client.synced.set()

    def _welcome(self, client: _Client) -> None:
        if client.nick and not client.negotiating and not client.welcomed:
            client.welcomed = True
            self._send(client, _welcome(client.nick))

    async def _replay(self, client: _Client) -> None:
        if self.gate is not None:
            await self.gate.wait()
        batch: list[str | bytes] = []
        loop = asyncio.get_running_loop()
        due = loop.time()  # pauses add up on absolute deadlines: no drift
        for line in self.script():
            if isinstance(line, bytes):
                batch.append(line)
                continue
            if line == SYNC:
                self._send(client, batch)
                batch = []
                await self._sync(client)
                due = loop.time()
                continue
            if line == HOLD:
                self._send(client, batch)
                batch = []
                await client.writer.drain()
                if self.hold is not None:
                    await self.hold.wait()
                due = loop.time()
                continue
            if line.startswith(PAUSE):
                self._send(client, batch)
                batch = []
                await client.writer.drain()
                due = max(due + float(line.split()[1]), loop.time() - 1.0)
                await asyncio.sleep(max(0.0, due - loop.time()))
                continue
            batch.append(line.replace(SCRIPT_CHANNEL, client.channel)
                         .replace("justinfan12345", client.nick))
        self._send(client, batch)
        await client.writer.drain()
        if self.hang_up:
            client.writer.close()

    async def _sync(self, client: _Client) -> None:
        self.syncs += 1
        client.sync_token = f"kansei-sync-{self.syncs}"
        client.synced.clear()
        while not client.writer.is_closing():
            self._send(client, [f"PING :{client.sync_token}"])
            await client.writer.drain()
            try:
                await asyncio.wait_for(client.synced.wait(), SYNC_RETRY)
            except TimeoutError:
                continue
            break
        client.sync_token = ""


#: What a :class:`HostileServer` does once a client has joined.
HOSTILE_MODES: Final = ("ping", "lines", "tags", "notices", "reconnect")


def hostile_lines(mode: str, channel: str, n: int, pad: int = 0) -> list[bytes]:
    """A batch of 1,000 flood lines of ``mode`` (numbered from ``n``; a PING's token
    ``pad`` bytes longer)."""
    if mode == "ping":
        return [b"PING :flood%d%s" % (n + i, b"x" * pad) for i in range(1000)]
    if mode == "lines":
        return [f":u{i % 97}!u@h PRIVMSG {channel} :so happy {n + i}".encode()
                for i in range(1000)]
    if mode == "tags":
        tags = ";".join(f"t{i}=v" for i in range(1200))
        return [f"@{tags};id=x{n + i} :u!u@h PRIVMSG {channel} :tags".encode()
                for i in range(1000)]
    if mode == "notices":
        kinds = (f"@msg-id=resub;login=u{{i}};id=n{{i}} :{HOST} USERNOTICE {channel} :resub",
                 f"@target-user-id={{i}} :{HOST} CLEARCHAT {channel} :u{{i}}",
                 f"@msg-id=slow_on :{HOST} NOTICE {channel} :This room is now in slow mode.",
                 f"@target-msg-id=m{{i}};login=u{{i}} :{HOST} CLEARMSG {channel} :gone")
        return [kinds[i % 4].format(i=n + i).encode() for i in range(1000)]
    raise ValueError(mode)


@dataclass
class HostileServer:
    """An IRC server that registers each client (whatever it sends), echoes its JOIN, then,
    by ``mode``, floods it for good without reading another byte (its socket's receive
    buffer small, so what the client writes backs up on the client's side), or says
    ``RECONNECT`` and hangs up."""

    mode: str
    #: bytes added to each PING's token (the PONG that echoes it is as long)
    pad: int = 0
    #: while true, a joined client is kept waiting: the attack has not begun (a benchmark
    #: measures its baseline first; a plain attribute, so another thread may clear it)
    hold: bool = False
    received: int = 0
    sent_lines: int = 0
    connections: int = 0
    port: int = 0
    _server: asyncio.Server | None = None
    _writers: list[asyncio.StreamWriter] = field(default_factory=list)
    _handlers: set[asyncio.Task[None]] = field(default_factory=set)

    async def start(self, host: str = "127.0.0.1", port: int = 0) -> int:
        if self.mode not in HOSTILE_MODES:
            raise ValueError(self.mode)
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # inherited on accept
        sock.bind((host, port))
        self._server = await asyncio.start_server(self._serve, sock=sock)
        self.port = int(sock.getsockname()[1])
        return self.port

    async def close(self) -> None:
        for writer in self._writers:
            writer.transport.abort()
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
        if self._handlers:
            # They end by themselves once their connection is gone (a cancelled handler is
            # reported by asyncio as an error).
            await asyncio.wait(self._handlers, timeout=2.0)

    async def __aenter__(self) -> HostileServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.connections += 1
        self._writers.append(writer)
        task = asyncio.current_task()
        if task is not None:
            self._handlers.add(task)
            task.add_done_callback(self._handlers.discard)
        try:
            nick = channel = ""
            async for raw in _lines(reader):
                self.received += len(raw) + 2
                word, _, rest = raw.partition(" ")
                if word == "NICK" and not nick:
                    nick = rest.strip(": ")
                    writer.write(b"".join(line.encode() + b"\r\n" for line in _welcome(nick)))
                elif word == "JOIN" and nick:
                    channel = rest.split()[0].lower()
                    writer.write(f":{nick}!{nick}@h JOIN {channel}\r\n".encode())
                    break
            if not channel:
                return
            await writer.drain()
            while self.hold and not writer.is_closing():
                await asyncio.sleep(0.05)
            if writer.is_closing():
                return  # closed while held
            if self.mode == "reconnect":
                writer.write(f":{HOST} RECONNECT\r\n".encode())
                await writer.drain()
                return
            # From here on nothing is read: what the client sends waits on its side.
            n = 0
            while True:
                batch = hostile_lines(self.mode, channel, n, self.pad)
                writer.write(b"\r\n".join(batch) + b"\r\n")
                n += len(batch)
                self.sent_lines += len(batch)
                await writer.drain()
        except (ConnectionError, OSError):
            pass
        finally:
            writer.transport.abort()
            self._writers.remove(writer)

    def in_thread(self) -> Callable[[], None]:
        """Start on a loop in a thread of its own (a benchmark's blocking code beside it);
        returns the stop function."""
        loop = asyncio.new_event_loop()
        started = threading.Event()

        def run() -> None:
            asyncio.set_event_loop(loop)
            loop.run_until_complete(self.start())
            started.set()
            loop.run_forever()

        thread = threading.Thread(target=run, daemon=True, name=f"irc {self.mode}")
        thread.start()
        started.wait(10)

        def stop() -> None:
            asyncio.run_coroutine_threadsafe(self.close(), loop).result(10)
            loop.call_soon_threadsafe(loop.stop)
            thread.join(10)
            loop.close()
        return stop


async def _lines(reader: asyncio.StreamReader) -> AsyncIterator[str]:
    while True:
        raw = await reader.readline()
        if not raw:
            return
        yield raw.decode("utf-8", "replace").rstrip("\r\n")


async def _main(args: argparse.Namespace) -> None:
    server = ReplayServer(lambda: flood_lines(args.rate, args.users, args.seconds, args.idle,
                                              args.cycle))
    port = await server.start(port=args.port)
    print(f"port {port}", flush=True)
    await asyncio.Event().wait()


if __name__ == "__main__":  # pragma: no cover
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--port", type=int, default=0)
    parser.add_argument("--rate", type=float, default=200.0)
    parser.add_argument("--users", type=int, default=500)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--idle", type=float, default=0.0,
                        help="seconds of silence after a join before the flood")
    parser.add_argument("--cycle", type=float, default=0.0,
                        help="alternate this many seconds of flood and of silence")
    try:
        asyncio.run(_main(parser.parse_args()))
    except KeyboardInterrupt:
        sys.exit(0)
