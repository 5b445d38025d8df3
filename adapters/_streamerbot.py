"""``--chat streamerbot://HOST:PORT/ENDPOINT``: the asyncio glue around
:class:`streamer.chat.streamerbot.StreamerbotClient`.

One task per target: it connects (WebSocket, messages over :data:`MAX_MESSAGE` refused by
the library, which closes the connection), hands each message to the core, sends what the
core has to send, and hands the core's lines and withdrawals to the chat connection's
policy, holdback and engine (``take``/``clear``: the path Twitch chat takes). A drop, a
timeout or a message too large is made good by reconnecting after a
:class:`~streamer.chat.backoff.Backoff`; a refused password is reported once and not
retried. The password is given to the core and never logged; no log line carries it.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import random
from collections.abc import Callable
from typing import Final

from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI

from adapters.limits import InboundBudget
from streamer.chat import streamerbot as sb
from streamer.chat.backoff import Backoff
from streamer.chat.events import ClearChat, ClearMessage
from streamer.chat.twitch import ChatLine
from streamer.contract.frame import ActionEvent
from streamer.logs import RateLimitedLog

__all__ = ["MAX_MESSAGE", "StreamerbotReader"]

log = logging.getLogger(__name__)

#: Largest message taken (a chat event is a few KB; GetActions of 5,000 actions ~1 MB).
MAX_MESSAGE: Final = 2 * 1024 * 1024
#: Seconds between looks at the core's deadlines.
_TICK: Final = 0.5
#: A connection that stayed up this long resets the backoff.
STABLE_AFTER: Final = 30.0
#: Inbound budget: messages and seconds of handling a second (a busy multi-platform chat is
#: tens of messages a second).
_INBOUND_MESSAGES: Final = 500
_INBOUND_SECONDS: Final = 0.1
#: Messages handled between yields to the event loop.
_YIELD_EVERY: Final = 8
#: Seconds a send may wait for the socket to drain before the connection is given up.
_SEND_TIMEOUT: Final = 5.0

Take = Callable[[ChatLine, str, str], None]


class StreamerbotReader:
    def __init__(self, name: str, url: str, config: sb.Config, group: str, take: Take,
                 clear: Callable[[ClearChat | ClearMessage], None],
                 report: Callable[[str], None], *, rng: random.Random | None = None,
                 backoff_base: float = 1.0, backoff_cap: float = 60.0,
                 max_message: int = MAX_MESSAGE) -> None:
        self.name = name
        self.url = url
        self.core = sb.StreamerbotClient(config, group)
        self._take = take
        self._clear = clear
        self._report = report
        self._backoff = Backoff(backoff_base, backoff_cap, rng)
        self._max_message = max_message
        self._closing = False
        self._conn: ClientConnection | None = None
        self._wake = asyncio.Event()
        self.connections = 0
        self.state = "starting"
        self.retry_at: float | None = None
        self.inbound = InboundBudget(_INBOUND_MESSAGES, _INBOUND_SECONDS)
        self._trouble_log = RateLimitedLog(log, f"chat {name}: Streamer.bot connection "
                                           "failed again", first=0, every=100)
        self._bad_log = RateLimitedLog(log, f"chat {name}: dropped messages from "
                                       "Streamer.bot", first=3, every=1000)
        self._action_log = RateLimitedLog(log, f"chat {name}: a Streamer.bot action did "
                                          "not run", first=5, every=100)
        self._flood_log = RateLimitedLog(log, f"chat {name}: Streamer.bot sends too much; "
                                         "dropped unread", first=1, every=1000)
        self._unknown: set[str] = set()
        #: why we closed the connection ourselves (a timeout), for the retry line
        self._ended = ""

    def __repr__(self) -> str:  # never the password
        return f"StreamerbotReader({self.name!r}, {self.core.state.name})"

    # -- actions (from the engine, in the loop's thread; must not block) --------------------
    def do_action(self, action: ActionEvent) -> None:
        loop = asyncio.get_running_loop()
        events = self.core.do_action(sb.Action(action.name, action.trigger), loop.time())
        self._handle(events)
        self._wake.set()

    # -- the connection -----------------------------------------------------------------------
    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        while not self._closing and not self.core.refused:
            self.state = "connecting"
            started = loop.time()
            why = await self._attempt()
            if self._closing or self.core.refused:
                break
            if loop.time() - started >= STABLE_AFTER:
                self._backoff.reset()
            delay = self._backoff.next()
            line = f"chat: {self.name}: {why}; retrying in {delay:.1f} s"
            if self._backoff.failures == 1:
                self._report(line)
            else:
                self._trouble_log("%s", line)
            self.state = "retrying"
            self.retry_at = loop.time() + delay
            await asyncio.sleep(delay)
            self.retry_at = None
        self.state = "stopped"

    async def _attempt(self) -> str:
        """One connection and its session; why it ended."""
        try:
            conn = await connect(self.url, open_timeout=self.core.config.timeout,
                                 compression=None, max_size=self._max_message,
                                 close_timeout=1.0, proxy=None, ping_interval=20.0,
                                 ping_timeout=20.0)
        except (OSError, TimeoutError, InvalidHandshake, InvalidURI) as exc:
            return (f"cannot reach Streamer.bot at {self.url} ({str(exc) or type(exc).__name__})"
                    ": start its WebSocket server (Servers/Clients > WebSocket Server)")
        self.connections += 1
        self._conn = conn
        self._ended = ""
        loop = asyncio.get_running_loop()
        self.core.opened(loop.time())
        self.state = "logging in"
        writer = asyncio.create_task(self._write(conn), name=f"chat {self.name} writer")
        ticker = asyncio.create_task(self._tick(conn), name=f"chat {self.name} timer")
        try:
            return await self._read(conn)
        finally:
            self._conn = None
            writer.cancel()
            ticker.cancel()
            for task in (writer, ticker):
                with contextlib.suppress(asyncio.CancelledError, ConnectionClosed):
                    await task
            with contextlib.suppress(Exception):
                await conn.close()

    async def _read(self, conn: ClientConnection) -> str:
        loop = asyncio.get_running_loop()
        received = 0
        try:
            async for message in conn:
                received += 1
                if received % _YIELD_EVERY == 0:
                    await asyncio.sleep(0)
                now = loop.time()
                if not self.inbound.admit(now):
                    self._flood_log("more than %d messages a second", _INBOUND_MESSAGES)
                    pause = self.inbound.pause(now)
                    if pause > 0.0:
                        await asyncio.sleep(pause)
                    continue
                with self.inbound.work():
                    self._handle(self.core.receive(message, now))
                if self.core.refused:
                    return "refused"
                if self.core.has_outgoing:
                    self._wake.set()
        except ConnectionClosed as exc:
            if self._ended:
                return self._ended
            code = exc.rcvd.code if exc.rcvd is not None else \
                exc.sent.code if exc.sent is not None else 1006
            if code == 1009:
                return f"Streamer.bot sent a message over {self._max_message:,} bytes"
            return f"Streamer.bot closed the connection (code {code})"
        return self._ended or "Streamer.bot closed the connection"

    async def _write(self, conn: ClientConnection) -> None:
        while True:
            await self._wake.wait()
            self._wake.clear()
            for text in self.core.take_outgoing():
                try:
                    await asyncio.wait_for(conn.send(text), _SEND_TIMEOUT)
                except TimeoutError:
                    self._ended = f"Streamer.bot took nothing we sent for {_SEND_TIMEOUT:g} s"
                    await conn.close(1008, "not reading")
                    return

    async def _tick(self, conn: ClientConnection) -> None:
        loop = asyncio.get_running_loop()
        while True:
            await asyncio.sleep(_TICK)
            events = self.core.tick(loop.time())
            self._handle(events)
            timed_out = next((e for e in events if isinstance(e, sb.TimedOut)), None)
            if timed_out is not None:
                self._ended = f"no answer to {timed_out.what} in {self.core.config.timeout:g} s"
                await conn.close(1000, "timed out")
                return

    def _handle(self, events: list[sb.Event]) -> None:
        for event in events:
            if isinstance(event, sb.Line):
                self._take(event.line, event.source, event.named)
            elif isinstance(event, ClearChat | ClearMessage):
                self._clear(event)
            elif isinstance(event, sb.Ready):
                self.state = "connected"
                login = "with its password" if event.authenticated else "no password"
                self._report(f"chat: reading {self.name} ({event.name} {event.version}, "
                             f"{login}; chat of Twitch, YouTube, Kick and Trovo, "
                             "redemptions and custom events)")
            elif isinstance(event, sb.Actions):
                log.info("chat %s: Streamer.bot has %d actions", self.name, event.count)
            elif isinstance(event, sb.UnknownAction):
                if event.ref not in self._unknown and len(self._unknown) < 100:
                    self._unknown.add(event.ref)
                    self._report(f"warning: {event.line}")
            elif isinstance(event, sb.ActionDone):
                log.debug("chat %s: ran Streamer.bot action %s", self.name, event.ref)
            elif isinstance(event, sb.ActionFailed):
                self._action_log("%s: %s", event.ref, event.error)
            elif isinstance(event, sb.Refused):
                self.state = "stopped"
                self._report(f"chat: {self.name}: {event.line}; not connecting again")
            elif isinstance(event, sb.TimedOut):
                self._trouble_log("no answer to %s in %g s", event.what,
                                  self.core.config.timeout)
            elif isinstance(event, sb.BadMessage):
                self._bad_log("%s: %s", event.kind, event.detail)

    def close(self) -> None:
        self._closing = True
        conn = self._conn
        if conn is not None:
            asyncio.get_running_loop().create_task(conn.close())
