"""``--events twitch:CHANNEL``: the asyncio glue around
:class:`streamer.chat.twitch_auth.TwitchAuth` and
:class:`streamer.chat.eventsub.EventSubSession`.

One task per channel: it gets a user token (the kept one, refreshed, or a new one by the
device code flow: one line with the address and the code), finds the channel's user id
(``GET /helix/users``), opens the EventSub WebSocket, makes the subscriptions
(``POST /helix/eventsub/subscriptions``) once welcomed, and hands each notification's chat
line to the chat connection's policy, holdback and engine (``take``: the path Twitch chat
takes). Each socket has a reader task that puts messages on one bounded queue (a full queue
stops reading: TCP pushes back); messages are at most :data:`MAX_MESSAGE` bytes (a larger one
closes that socket, and the session is made again). Nothing is ever sent on the socket
(Twitch closes one that sends: 4001), so the library's own pings are off.

Tokens are written to the ``twitch-events-token`` and ``twitch-events-refresh`` secrets and
are only ever in an ``Authorization`` header: no log line, repr or error carries one.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import random
import ssl
from collections.abc import Callable
from typing import Any, Final
from urllib.parse import urlencode, urlsplit

from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI

from adapters._httpget import GetFailed, request
from streamer.chat import eventsub as es
from streamer.chat import twitch_auth as ta
from streamer.chat.backoff import Backoff
from streamer.chat.twitch import ChatLine
from streamer.contract.ports import LinkState, LinkStatus
from streamer.logs import RateLimitedLog

__all__ = ["MAX_MESSAGE", "EventSubReader"]

log = logging.getLogger(__name__)

#: Largest WebSocket message read (a notification is a few KiB).
MAX_MESSAGE: Final = 1024 * 1024
#: Largest HTTP answer read.
MAX_ANSWER: Final = 256 * 1024
#: Messages waiting between the sockets and the session at most.
QUEUE: Final = 256
#: Seconds one HTTP request or WebSocket handshake may take.
TIMEOUT: Final = 15.0
#: Messages handled between yields to the event loop.
_BATCH: Final = 8
#: Tries of one subscription that the API answers with a 5xx.
_SUB_TRIES: Final = 3
#: A session that listened this long resets the backoff.
STABLE_AFTER: Final = 30.0


class _Unauthorized(Exception):
    pass


class EventSubReader:
    def __init__(self, name: str, channel: str, auth: ta.TwitchAuth, *, ws_url: str, api: str,
                 auth_url: str, take: Callable[[ChatLine], None],
                 report: Callable[[str], None],
                 keep_tokens: Callable[[ta.Tokens], None],
                 context: ssl.SSLContext | None = None, rng: random.Random | None = None,
                 backoff_base: float = 1.0, backoff_cap: float = 60.0,
                 max_message: int = MAX_MESSAGE, timeout: float = TIMEOUT) -> None:
        self.name = name
        self.channel = channel
        self.auth = auth
        self.core = es.EventSubSession(es.Config(channel))
        self._ws_url = ws_url
        self._api = api if api.endswith("/") else api + "/"
        self._auth_url = auth_url if auth_url.endswith("/") else auth_url + "/"
        self._take = take
        self._report = report
        self._keep = keep_tokens
        self._context = context
        self._backoff = Backoff(backoff_base, backoff_cap, rng)
        self._max_message = max_message
        self._timeout = timeout
        self._closing = False
        self._queue: asyncio.Queue[tuple[int, str | bytes | None, str]] = asyncio.Queue(QUEUE)
        self._sockets: dict[int, ClientConnection] = {}
        self._readers: dict[int, asyncio.Task[None]] = {}
        self._next_conn = 0
        self.broadcaster_id = ""
        self.subscribed: list[str] = []
        self.lines = 0
        self.sessions = 0
        self.state = "starting"
        self._retry_at: float | None = None
        self._listening_since: float | None = None
        self._drop_log = RateLimitedLog(log, f"events {name}: dropped messages", first=1,
                                        every=1000)
        self._trouble_log = RateLimitedLog(log, f"events {name}: Twitch failed again",
                                           first=0, every=100)

    def __repr__(self) -> str:  # never a token
        return f"EventSubReader({self.name!r}, {self.core.state.name})"

    # -- the whole life ----------------------------------------------------------------------
    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        while not self._closing:
            self.state = "authorising"
            if not await self._authorise():
                self.state = "stopped"
                return
            try:
                if not self.broadcaster_id:
                    self.broadcaster_id = await self._user_id()
                    if not self.broadcaster_id:
                        self.state = "stopped"
                        return
                why = await self._session()
            except _Unauthorized:
                self.auth.unauthorized(loop.time())
                continue
            finally:
                await self._close_sockets()
            if self._closing:
                break
            stable = self._listening_since is not None \
                and loop.time() - self._listening_since >= STABLE_AFTER
            self._listening_since = None
            if stable:
                self._backoff.reset()
            await self._wait(self._backoff.next(), why)
        self.state = "closed"

    async def _wait(self, delay: float, why: str) -> None:
        self.state = "waiting"
        self._report(f"events {self.name}: {why}; reconnecting in {delay:.1f} s")
        self._retry_at = asyncio.get_running_loop().time() + delay
        try:
            await asyncio.sleep(delay)  # the glue's backoff wait
        finally:
            self._retry_at = None

    # -- the token ---------------------------------------------------------------------------
    async def _authorise(self) -> bool:
        """Drive the auth core until it is ready (True) or stopped (False)."""
        loop = asyncio.get_running_loop()
        auth = self.auth
        while not self._closing and not auth.ready:
            if auth.stopped:
                return False
            await self._auth_step(loop)
        return not self._closing

    async def _auth_step(self, loop: asyncio.AbstractEventLoop) -> None:
        auth = self.auth
        now = loop.time()
        req = auth.next_request(now)
        if req is None:
            deadline = auth.next_deadline
            await asyncio.sleep(0.0 if deadline is None else max(0.0, deadline - now))
            return
        url = self._auth_url + req.path
        headers = req.headers
        body = b""
        if req.form:
            body = urlencode(req.form).encode("ascii")
            headers = (*headers, ("Content-Type", "application/x-www-form-urlencoded"))
        try:
            status, raw = await request(req.method, url, headers=headers, body=body,
                                        timeout=self._timeout, max_bytes=MAX_ANSWER,
                                        context=self._context)
        except GetFailed as exc:
            self._auth_events(auth.failed(exc.kind, exc.detail, loop.time()))
            return
        self._auth_events(auth.receive(status, _json(raw), loop.time()))

    def _auth_events(self, events: list[ta.Event]) -> None:
        for event in events:
            if isinstance(event, ta.Code):
                minutes = max(1, round(event.expires_in / 60))
                self._report(f"events {self.name}: to let Kansei read this channel's events, "
                             f"open {event.url} and enter the code {event.user_code} (within "
                             f"{minutes} min; once: the token is kept)")
            elif isinstance(event, ta.Tokens):
                self._keep(event)
            elif isinstance(event, ta.Ready):
                log.info("events %s: token of %s, %d scopes, %.0f s left", self.name,
                         event.login, len(event.scopes), event.expires_in)
            elif isinstance(event, ta.Failed):
                self._report(f"events {self.name}: {event.why}; asking for a new approval")
            elif isinstance(event, ta.Retrying):
                line = f"events {self.name}: Twitch login: {event.kind}: {event.detail}; " \
                       f"retrying in {event.delay:.1f} s"
                if event.first:
                    self._report(line)
                else:
                    self._trouble_log("%s", line)
            elif isinstance(event, ta.Stopped):
                self._report(f"events {self.name}: {event.line}; not reading events")

    async def _refresh_if_due(self) -> None:
        """Refresh the token when it is due, while the socket's messages wait on the queue."""
        auth = self.auth
        deadline = auth.next_deadline
        if auth.ready and deadline is not None \
                and asyncio.get_running_loop().time() >= deadline:
            await self._auth_step(asyncio.get_running_loop())  # READY -> REFRESH
            await self._authorise()

    # -- Helix -------------------------------------------------------------------------------
    def _headers(self) -> tuple[tuple[str, str], ...]:
        return (("Authorization", f"Bearer {self.auth.token}"),
                ("Client-Id", self.auth.config.client_id))

    async def _helix(self, method: str, path: str,
                     body: dict[str, Any] | None = None) -> tuple[int, Any]:
        data = b"" if body is None else json.dumps(body).encode("utf-8")
        headers = self._headers()
        if body is not None:
            headers = (*headers, ("Content-Type", "application/json"))
        status, raw = await request(method, self._api + path, headers=headers, body=data,
                                    timeout=self._timeout, max_bytes=MAX_ANSWER,
                                    context=self._context)
        if status == 401:
            raise _Unauthorized
        return status, _json(raw)

    async def _user_id(self) -> str:
        """The channel's user id (an empty string: reported, and not retried)."""
        backoff = Backoff(self._backoff.base, self._backoff.cap)
        while not self._closing:
            try:
                status, body = await self._helix("GET", "users?" + urlencode(
                    {"login": self.channel}))
            except GetFailed as exc:
                status, body = 0, exc.detail
            if status == 200:
                data = body.get("data") if isinstance(body, dict) else None
                first = data[0] if isinstance(data, list) and data else None
                user_id = first.get("id") if isinstance(first, dict) else None
                if isinstance(user_id, str) and user_id:
                    return user_id[:100]
                self._report(f"events {self.name}: there is no Twitch channel "
                             f"{self.channel}; not reading events")
                return ""
            if 400 <= status < 500 and status != 429:
                self._report(f"events {self.name}: Twitch refused to look up {self.channel} "
                             f"(http {status} {ta.message_of(body)}); not reading events")
                return ""
            delay = backoff.next()
            self._report(f"events {self.name}: looking up {self.channel} failed "
                         f"({status or body}); retrying in {delay:.1f} s")
            await asyncio.sleep(delay)
        return ""

    async def _subscribe(self, session: es.Session) -> None:
        self.subscribed = []
        refused: list[str] = []
        for sub in es.SUBSCRIPTIONS:
            body = sub.body(self.broadcaster_id, self.auth.user_id, session.id)
            for attempt in range(_SUB_TRIES):
                try:
                    status, answer = await self._helix("POST", "eventsub/subscriptions", body)
                except GetFailed as exc:
                    status, answer = 0, exc.detail
                if status in (200, 202, 409):  # 409: already subscribed on this session
                    self.subscribed.append(sub.type)
                    break
                if 400 <= status < 500 and status != 429:
                    refused.append(f"{sub.what} ({status} {ta.message_of(answer)})".strip())
                    break
                if attempt + 1 < _SUB_TRIES:
                    await asyncio.sleep(self._backoff.soon())
            else:
                refused.append(f"{sub.what} (Twitch failed: {status or answer})")
        whose = f" (the token is {self.auth.login}'s)" if self.auth.login else ""
        self._report(f"events {self.name}: listening for {len(self.subscribed)} of "
                     f"{len(es.SUBSCRIPTIONS)} kinds of events{whose}")
        if refused:
            self._report(f"events {self.name}: not subscribed: {'; '.join(refused)} (the "
                         "token must be the broadcaster's or a moderator's, with the scopes "
                         "the approval asks for)")

    # -- the WebSockets ----------------------------------------------------------------------
    async def _open(self, url: str) -> int | None:
        parts = urlsplit(url)
        context = self._context if parts.scheme == "wss" else None
        try:
            ws = await connect(url, ssl=context, max_size=self._max_message,
                               ping_interval=None, open_timeout=self._timeout, proxy=None,
                               close_timeout=2.0,
                               compression=None, max_queue=4, user_agent_header="kansei-face")
        except (OSError, TimeoutError, InvalidHandshake, InvalidURI, ssl.SSLError) as exc:
            log.debug("events %s: cannot connect to %s: %s", self.name, parts.hostname, exc)
            return None
        conn = self._next_conn = self._next_conn + 1
        self._sockets[conn] = ws
        self._readers[conn] = asyncio.create_task(self._read(conn, ws),
                                                  name=f"events {self.name} socket {conn}")
        self.core.opened(conn, asyncio.get_running_loop().time())
        return conn

    async def _read(self, conn: int, ws: ClientConnection) -> None:
        why = "the server closed the connection"
        try:
            async for message in ws:
                await self._queue.put((conn, message, ""))
        except ConnectionClosed as exc:
            why = f"the connection closed ({exc.rcvd.code if exc.rcvd else 'no close frame'}"\
                  f"{': ' + exc.rcvd.reason[:100] if exc.rcvd and exc.rcvd.reason else ''})"
            if exc.rcvd is None and exc.sent is not None and exc.sent.code == 1009:
                why = f"a message over {self._max_message // 1024} KiB"
        except OSError as exc:
            why = f"the connection failed ({exc})"
        await self._queue.put((conn, None, why))

    async def _drop(self, conn: int) -> None:
        ws = self._sockets.pop(conn, None)
        task = self._readers.pop(conn, None)
        if ws is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(ws.close(), 2.0)
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task

    async def _close_sockets(self) -> None:
        for conn in list(self._sockets):
            await self._drop(conn)
        self.core.close()
        while not self._queue.empty():
            self._queue.get_nowait()

    async def _session(self) -> str:
        """One session, from connecting to its death; why it died."""
        loop = asyncio.get_running_loop()
        core = self.core
        self.state = "connecting"
        if await self._open(self._ws_url) is None:
            return f"cannot connect to {urlsplit(self._ws_url).hostname}"
        self.sessions += 1
        handed = 0
        while not self._closing:
            await self._refresh_if_due()
            now = loop.time()
            deadlines = [d for d in (core.next_deadline, self.auth.next_deadline)
                         if d is not None]
            timeout = max(0.0, min(deadlines) - now) if deadlines else None
            try:
                # A burst is read off the queue without a timer each (wait_for makes a
                # task per call); only an empty queue waits, until the next deadline.
                conn, message, why = self._queue.get_nowait() if not self._queue.empty() \
                    else await asyncio.wait_for(self._queue.get(), timeout)
            except TimeoutError:
                events = core.timer(loop.time())
            else:
                if message is None:
                    self._sockets.pop(conn, None)
                    self._readers.pop(conn, None)
                    events = core.lost(conn, why, loop.time())
                else:
                    events = core.receive(conn, message, loop.time())
            for event in events:
                dead = await self._handle(event)
                if dead is not None:
                    return dead
            handed += 1
            if handed % _BATCH == 0:
                await asyncio.sleep(0)  # a burst (of anything) must not hold a frame
        return "closed"

    async def _handle(self, event: es.Event) -> str | None:
        """Carry out one event of the session; why the session died, if it did."""
        if isinstance(event, es.Line):
            self.lines += 1
            self._take(event.line)
        elif isinstance(event, es.Welcomed):
            self.state = "subscribing"
            await self._subscribe(event.session)
            self.core.subscribed(asyncio.get_running_loop().time())
            self.state = "listening"
            self._listening_since = asyncio.get_running_loop().time()
        elif isinstance(event, es.MoveTo):
            log.info("events %s: Twitch asked to move to a new connection", self.name)
            if await self._open(event.url) is None:
                self.core.move_failed(asyncio.get_running_loop().time())
        elif isinstance(event, es.Moved):
            await self._drop(event.old)
        elif isinstance(event, es.Revoked):
            self._report(f"events {self.name}: Twitch ended the {event.type} subscription "
                         f"({event.status}); "
                         + _REVOKED.get(event.status, "start Kansei again to subscribe again"))
        elif isinstance(event, es.Dropped):
            self._drop_log("%s: %r", event.reason, event.sample)
        elif isinstance(event, es.Dead):
            return event.why
        return None

    def link(self, now: float) -> LinkStatus:
        name = self.name
        if self._closing:
            return LinkStatus(name, LinkState.STOPPED, "closed")
        if self.state == "listening":
            return LinkStatus(name, LinkState.CONNECTED,
                              f"{len(self.subscribed)} kinds of events, {self.lines} so far")
        if self.state == "authorising":
            return LinkStatus(name, LinkState.AUTHORISING, self.auth.state.value)
        if self.state == "waiting" and self._retry_at is not None:
            return LinkStatus.retrying(name, self._retry_at, now)
        if self.state in ("stopped", "closed"):
            return LinkStatus(name, LinkState.STOPPED, "not reading events (see the log)")
        return LinkStatus(name, LinkState.CONNECTING, self.state)

    def close(self) -> None:
        self._closing = True


#: revocation status -> what to do
_REVOKED: Final = {
    "authorization_revoked": "the streamer took back Kansei's access on Twitch (Settings > "
                             "Connections); start Kansei again to approve it again",
    "user_removed": "the channel no longer exists or was banned",
    "version_removed": "Twitch retired this event version; update Kansei Face",
    "moderator_removed": "the token's user is no longer a moderator of the channel",
}


def _json(raw: bytes) -> Any:
    try:
        return json.loads(raw)
    except (ValueError, RecursionError):
        return None
