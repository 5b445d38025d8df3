"""``--chat twitch:CHANNEL``, ``--chat irc://HOST:PORT/#channel``, ``--chat ircs://...``,
``--chat youtube:VIDEO_ID`` / ``youtube:@handle``: chat lines move the face.

The asyncio glue around the sans-I/O parts in :mod:`streamer.chat`: one connection per
channel (TCP, or TLS with the certificate verified for ``ircs://`` and Twitch), driven by
:class:`~streamer.chat.irc.IrcClient`; each line read into a
:class:`~streamer.chat.twitch.ChatLine`, judged by the :class:`~streamer.chat.policy.ChatPolicy`,
held for the moderation ``delay`` (:class:`~streamer.chat.holdback.Holdback`) and handed to the
engine. A ``CLEARMSG``/``CLEARCHAT`` takes back whatever of it has not moved the face yet
(in the holdback, or in the engine's queues). Each channel is its own mood group
(:mod:`streamer.animation.mood`).

On Twitch the login is anonymous (``justinfanNNNNN``, read-only) unless a token is given in
the environment variable ``KANSEI_TWITCH_TOKEN`` or the secret file ``twitch-token`` in the
user's config folder; the token is sent as ``PASS`` and never logged.

After a drop, a ping timeout or the server's ``RECONNECT`` the connection is made again after
a backoff with jitter (:class:`~streamer.chat.backoff.Backoff`); a refused login or a refused
join is reported once and that channel is left alone. Whatever the server sends — over-long
lines, bytes that are not UTF-8, broken tags, a flood — is dropped with a rate-limited log
line; none of it reaches the frame clock. A server over its inbound budget is also read more
slowly (reading pauses a moment after each step that dropped lines), so a flood costs a few
steps a second, not a core. What we write to a server that does not read it is bounded: over
:data:`WRITE_LIMIT` bytes waiting, the connection is dropped with one line and made again
after the backoff. Every log line a server can cause shares one :class:`~streamer.logs.LogBudget`
of :data:`LOG_LINES_PER_MINUTE`.

A YouTube target is read by :class:`adapters._youtube.YouTubeReader` (the Data API v3, with
the key from ``KANSEI_YOUTUBE_KEY`` or the ``youtube-key`` secret); its lines and withdrawals
go through the same :class:`ChatConnection` policy, holdback and engine path as IRC's.

A Streamer.bot target is read by :class:`adapters._streamerbot.StreamerbotReader` (its
WebSocket server, the password from ``KANSEI_STREAMERBOT_PASSWORD`` or the
``streamerbot-password`` secret); each line keeps its own platform as its ``source``. The
chat input also carries out the triggers' ``streamerbot`` actions (``DoAction``).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import functools
import logging
import os
import random
import socket
import ssl
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Final, cast

from adapters._services import (
    EVENTS_REFRESH_SECRET,
    EVENTS_TOKEN_SECRET,
    EVENTSUB_URL,
    STREAMERBOT_PASSWORD_ENV,
    STREAMERBOT_PASSWORD_SECRET,
    TWITCH_API,
    YOUTUBE_API,
    YOUTUBE_KEY_ENV,
    YOUTUBE_KEY_SECRET,
)
from streamer import checks
from streamer.animation.mood import MoodConfig
from streamer.chat import irc, twitch_auth
from streamer.chat.backoff import Backoff
from streamer.chat.bridge import clear_matcher, text_event
from streamer.chat.commands import DEFAULT_PREFIX, parse_command, parse_correction
from streamer.chat.holdback import Holdback
from streamer.chat.policy import (
    CELEBRATED,
    SHOWN_AS,
    ChatPolicy,
    PolicyConfig,
    Rates,
    Verdict,
    Weights,
)
from streamer.chat.targets import BOTS, TWITCH_SERVER, ChatTarget, parse_target
from streamer.chat.twitch import ChatLine, chat_line
from streamer.contract.frame import TRIGGER_KEY, ActionEvent, TextEvent
from streamer.contract.ports import Control, EventSink, LinkState, LinkStatus
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.endpoint import Endpoint, is_loopback_host
from streamer.errors import ConfigError, KanseiError
from streamer.logs import LogBudget, RateLimitedLog, status
from streamer.options import Option, Section

if TYPE_CHECKING:  # the readers are imported when a target needs one: adapters._services
    from adapters._eventsub import EventSubReader
    from adapters._streamerbot import StreamerbotReader
    from adapters._youtube import YouTubeReader

__all__ = ["LOG_LINES_PER_MINUTE", "SPEC", "TOKEN_ENV", "WRITE_LIMIT", "ChatConnection",
           "ChatInput", "ChatSettings"]

log = logging.getLogger(__name__)

#: Environment variable holding a Twitch OAuth token (optional: anonymous otherwise).
TOKEN_ENV: Final = "KANSEI_TWITCH_TOKEN"
#: Secret file (streamer.userconfig) holding one, if the environment has none.
TOKEN_SECRET: Final = "twitch-token"
#: Seconds to wait for TCP + TLS to come up.
CONNECT_TIMEOUT: Final = 15.0
#: A connection that stayed joined this long resets the backoff.
STABLE_AFTER: Final = 30.0
#: Bytes and lines from the server handled per event-loop iteration: ~13 Twitch lines or 16
#: short untagged ones (~2 ms on the 2-core test machine: ~140 us a line to parse and judge),
#: or one long line; few wakeups a second under a flood, none of them long.
_STEP: Final = 8 * 1024
_STEP_LINES: Final = 16
#: Seconds reading pauses after a step in which the server went over its inbound budget.
_FLOOD_PAUSE: Final = 0.1
#: Bytes we may have waiting for a server that does not read (we send a few lines a minute:
#: registration, JOIN, PONG); over it the connection is dropped and made again.
WRITE_LIMIT: Final = 64 * 1024
#: Log lines all chat connections together may write a minute because of what servers send
#: (bad lines, floods, notices, failures handling a line); the rest is counted.
LOG_LINES_PER_MINUTE: Final = 20
#: Kernel send buffer of a chat socket: we send a few lines a minute, and a small one makes a
#: server that does not read show up in our own buffer (and WRITE_LIMIT) within kilobytes,
#: not after megabytes of kernel memory (Linux grows an unset one to 4 MiB).
_SEND_BUFFER: Final = 16 * 1024


@dataclass(frozen=True, slots=True)
class ChatSettings:
    """Everything about chat but the channels (the ``[inputs.chat]`` table)."""

    nick: str | None = None
    delay: float = 0.0
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    mood: MoodConfig = field(default_factory=MoodConfig)
    twitch_server: Endpoint = TWITCH_SERVER
    ca_file: Path | None = None
    #: a Twitch OAuth token (never logged, never shown in a repr)
    token: str | None = field(default=None, repr=False)
    backoff_base: float = 1.0
    backoff_cap: float = 60.0
    #: obey the broadcaster's and moderators' ``control_prefix`` commands
    control_commands: bool = False
    control_prefix: str = DEFAULT_PREFIX
    write_limit: int = WRITE_LIMIT
    #: PONGs a second at most, however fast a server PINGs (irc.IrcConfig.pong_rate)
    pong_rate: float = 1.0
    youtube_api: str = YOUTUBE_API
    youtube_interval: float = 6.0
    #: the YouTube Data API key (never logged, never shown in a repr)
    youtube_key: str | None = field(default=None, repr=False)
    # -- Twitch EventSub (--events) --
    events: tuple[ChatTarget, ...] = ()
    twitch_client_id: str | None = None
    eventsub_url: str = EVENTSUB_URL
    twitch_api: str = TWITCH_API
    twitch_auth_url: str = twitch_auth.DEFAULT_AUTH
    #: Streamer.bot's WebSocket server password (never logged, never shown in a repr)
    streamerbot_password: str | None = field(default=None, repr=False)


def _report(line: str) -> None:
    # The command line prints status lines as "kansei: <line>", like the start-up lines.
    status("%s", line)


class _Protocol(asyncio.Protocol):
    """Bytes between one TCP/TLS connection and its :class:`IrcClient`."""

    def __init__(self, owner: ChatConnection, client: irc.IrcClient) -> None:
        self._owner = owner
        self._client = client
        owner._protocol = self  # events this connection makes end this connection
        self._transport: asyncio.Transport | None = None
        self._timer: asyncio.TimerHandle | None = None
        self._loop = asyncio.get_running_loop()
        self._backlog = bytearray()
        self._draining = False
        self._paused = False
        #: why the connection ended: (kind, detail); kind is lost, reconnect or fatal
        self.finished: asyncio.Future[tuple[str, str]] = self._loop.create_future()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        # A stream transport (uvloop's are not asyncio.Transport subclasses, so no isinstance).
        self._transport = cast(asyncio.Transport, transport)
        sock = transport.get_extra_info("socket")
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, _SEND_BUFFER)
        self._after(self._client.connection_made(self._loop.time()))

    def data_received(self, data: bytes) -> None:
        self._backlog += data
        if not self._draining:
            self._drain()

    def _drain(self) -> None:
        # At most _STEP bytes and _STEP_LINES lines per loop iteration: a 256 KiB read of
        # chat (~400 lines) handled in one go would hold the frame clock for tens of
        # milliseconds. Reading pauses
        # while a backlog is worked off, so it stays bounded (TCP pushes back), and for
        # _FLOOD_PAUSE after a step over the inbound budget: a flood is read at the pace of
        # the budget, not dropped as fast as the CPU can split lines.
        size = min(_STEP, len(self._backlog))
        end = -1
        for _ in range(_STEP_LINES):
            end = self._backlog.find(b"\n", end + 1, size)
            if end < 0:
                break
        else:
            size = end + 1
        step = bytes(self._backlog[:size])
        del self._backlog[:size]
        events = self._client.receive_data(step, self._loop.time())
        flooded = any(isinstance(event, irc.Flood) for event in events)
        self._after(events)
        transport = self._transport
        if (self._backlog or flooded) and self._client.state != "closed":
            self._draining = True
            if transport is not None and not self._paused:
                transport.pause_reading()
                self._paused = True
            if flooded:
                self._loop.call_later(_FLOOD_PAUSE, self._drain)
            else:
                self._loop.call_soon(self._drain)
            return
        self._backlog.clear()
        self._draining = False
        if transport is not None and self._paused and not transport.is_closing():
            transport.resume_reading()
            self._paused = False

    def eof_received(self) -> bool | None:
        return None  # close our side too

    def connection_lost(self, exc: Exception | None) -> None:
        if self._timer is not None:
            self._timer.cancel()
        self.finish("lost", str(exc) if exc else "the server closed the connection")

    def _on_timer(self) -> None:
        self._timer = None
        self._after(self._client.timer(self._loop.time()))

    def _after(self, events: list[irc.Event]) -> None:
        for event in events:
            self._owner.handle(event)
        if self._transport is None:
            return
        data = self._client.data_to_send()
        if data and not self._transport.is_closing():
            self._transport.write(data)
            waiting = self._transport.get_write_buffer_size()
            if waiting > self._owner.settings.write_limit:
                # Dropped at once (abort frees the buffer): a peer that does not read what
                # little we send would otherwise hold it for as long as it likes.
                self.finish("lost", f"the server is not reading what we send "
                                    f"({waiting // 1024} KiB waiting)")
                self._transport.abort()
                self._cancel_timer()
                return
        if self._client.state == "closed":
            self.close()
            return
        self._cancel_timer()
        deadline = self._client.next_deadline
        if deadline is not None:
            self._timer = self._loop.call_at(deadline, self._on_timer)

    def finish(self, kind: str, detail: str) -> None:
        if not self.finished.done():
            self.finished.set_result((kind, detail))
        if self._client.state != "closed":
            self._client.quit()

    def close(self, reason: str | None = None) -> None:
        """Say QUIT (if still registered) and close."""
        if reason is not None and self._client.state != "closed":
            self._client.quit(reason)
        if self._transport is not None and not self._transport.is_closing():
            data = self._client.data_to_send()
            if data:
                self._transport.write(data)
            self._transport.close()
        self._cancel_timer()

    def _cancel_timer(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None


class ChatConnection:
    """One channel: connects, reconnects with backoff, and feeds the engine."""

    def __init__(self, target: ChatTarget, settings: ChatSettings, policy: ChatPolicy,
                 sink: EventSink, control: Control | None,
                 report: Callable[[str], None] = _report,
                 rng: random.Random | None = None,
                 log_budget: LogBudget | None = None) -> None:
        self.target = target
        self.settings = settings
        self.policy = policy
        self._sink = sink
        self._control = control
        self._report = report
        self._rng = rng or random.Random()
        self._backoff = Backoff(settings.backoff_base, settings.backoff_cap, self._rng)
        self._holdback: Holdback[TextEvent] = Holdback(settings.delay)
        self._hold_timer: asyncio.TimerHandle | None = None
        self._protocol: _Protocol | None = None
        self._closing = False
        self._joined_at: float | None = None
        self.nick = self._first_nick()
        self.state = "starting"
        self._retry_at: float | None = None  # loop time of the next attempt while waiting
        self.connections = 0
        self.lines = 0
        self.submitted = 0
        self.withdrawn = 0
        budget = log_budget or LogBudget(LOG_LINES_PER_MINUTE)
        self._bad_log = RateLimitedLog(log, f"chat {target}: dropped bad lines from the server",
                                       first=5, budget=budget)
        self._flood_log = RateLimitedLog(log, f"chat {target}: server flood, lines dropped",
                                         first=3, budget=budget)
        self._refused_log = RateLimitedLog(log, f"chat {target}: the engine refused a line",
                                           first=3, budget=budget)
        self._bug_log = RateLimitedLog(log, f"chat {target}: failed to handle a line",
                                       first=3, level=logging.ERROR, budget=budget)
        self._notice_log = RateLimitedLog(log, f"chat {target}: notice", first=3,
                                          level=logging.INFO, budget=budget)
        self._removed_log = RateLimitedLog(log, f"chat {target}: removed by a moderator",
                                           first=3, level=logging.INFO, budget=budget)

    # -- identity -----------------------------------------------------------------------
    def _first_nick(self) -> str:
        if self.target.nick:
            return self.target.nick
        if self.settings.nick:
            return self.settings.nick
        if self.target.twitch:
            return f"justinfan{self._rng.randrange(10_000, 100_000)}"
        return f"kansei{self._rng.randrange(100, 1000)}"

    @property
    def login(self) -> str:
        """How we log in, for people (never the token)."""
        if not self.target.twitch:
            return f"as {self.nick}"
        if self.settings.token:
            return f"as {self.nick} (token from {TOKEN_ENV} or the {TOKEN_SECRET} secret)"
        return f"anonymous, read-only, as {self.nick}"

    def _irc_config(self) -> irc.IrcConfig:
        twitch = self.target.twitch
        password = None
        if twitch and self.settings.token:
            token = self.settings.token
            password = token if token.startswith("oauth:") else f"oauth:{token}"
        return irc.IrcConfig(
            channels=(self.target.channel,), nick=self.nick, password=password,
            direct_caps=twitch, send_user=not twitch, max_nick_len=25 if twitch else 9,
            pong_rate=self.settings.pong_rate)

    def _ssl(self) -> ssl.SSLContext | None:
        if not self.target.tls:
            return None
        ca = self.settings.ca_file
        try:
            return ssl.create_default_context(cafile=None if ca is None else str(ca))
        except (OSError, ssl.SSLError) as exc:
            raise ConfigError(f"inputs.chat.ca_file {ca}: {exc}") from None

    # -- the connection loop ------------------------------------------------------------
    async def run(self) -> None:
        """Connect, and reconnect after every drop, until :meth:`close` or a fatal error."""
        loop = asyncio.get_running_loop()
        context = self._ssl()
        while not self._closing:
            client = irc.IrcClient(self._irc_config(), self._rng)
            self.state = "connecting"
            try:
                _, protocol = await asyncio.wait_for(loop.create_connection(
                    functools.partial(_Protocol, self, client), self.target.host,
                    self.target.port,
                    ssl=context, server_hostname=self.target.host if context else None),
                    CONNECT_TIMEOUT)
            except ssl.SSLCertVerificationError as exc:
                await self._retry(f"the TLS certificate of {self.target.host} is not trusted "
                                  f"({exc.verify_message}); set inputs.chat.ca_file if it is "
                                  "your own server's")
                continue
            except (OSError, TimeoutError, ssl.SSLError) as exc:
                await self._retry(f"cannot connect to {self.target.host}:{self.target.port}: "
                                  f"{getattr(exc, 'strerror', None) or exc or 'timed out'}")
                continue
            self._protocol = protocol
            self.connections += 1
            self.state = "registering"
            kind, detail = await protocol.finished
            self._protocol = None
            self.nick = client.nick  # keep the nick the server accepted
            if self._closing:
                break
            stable = self._joined_at is not None and loop.time() - self._joined_at \
                >= STABLE_AFTER
            self._joined_at = None
            if stable:
                self._backoff.reset()
            if kind == "fatal":
                self.state = "stopped"
                self._report(f"chat: {self.target}: {detail}; not reconnecting")
                return
            if kind == "reconnect":
                # A quick move after a connection that worked; one closed by RECONNECT soon
                # after it was made is a failure (a server asking on every connection is a
                # retry loop), so the waits grow like any other.
                await self._wait(self._backoff.soon() if stable else self._backoff.next(),
                                 f"chat: {self.target}: the server asked us to reconnect; "
                                 "reconnecting")
            else:
                await self._retry(f"connection lost ({detail})")
        self.state = "closed"

    async def _retry(self, why: str) -> None:
        await self._wait(self._backoff.next(), f"chat: {self.target}: {why}; retrying")

    async def _wait(self, delay: float, message: str) -> None:
        self.state = "waiting"
        self._report(f"{message} in {delay:.1f} s")
        if not self._closing:
            self._retry_at = asyncio.get_running_loop().time() + delay
            try:
                await asyncio.sleep(delay)  # an I/O backoff in the glue, not logic
            except asyncio.CancelledError:
                if not self._closing:
                    raise
            finally:
                self._retry_at = None

    def link(self, now: float) -> LinkStatus:
        """This channel's link, for the control page."""
        name = str(self.target)
        if self._closing:
            return LinkStatus(name, LinkState.STOPPED, "closed")
        if self.state == "joined":
            return LinkStatus(name, LinkState.CONNECTED, f"in the channel, {self.lines} lines")
        if self.state == "registering":
            return LinkStatus(name, LinkState.AUTHORISING, f"logging in {self.login}")
        if self.state == "waiting" and self._retry_at is not None:
            return LinkStatus.retrying(name, self._retry_at, now)
        if self.state in ("stopped", "closed"):
            return LinkStatus(name, LinkState.STOPPED, "not reconnecting (see the log)")
        return LinkStatus(name, LinkState.CONNECTING, f"{self.target.host}:{self.target.port}")

    async def close(self) -> None:
        self._closing = True
        if self._protocol is not None:
            self._protocol.close("bye")
        if self._hold_timer is not None:
            self._hold_timer.cancel()
            self._hold_timer = None

    # -- events from the IRC client ------------------------------------------------------
    def handle(self, event: irc.Event) -> None:
        handler = _EVENT_HANDLERS.get(type(event))
        if handler is None:
            return
        try:
            handler(self, event)
        except Exception:
            # A line we failed to handle costs that line, not the connection (a server
            # would send it again after every reconnect).
            self._bug_log("%s", type(event).__name__, exc_info=True)

    def _now(self) -> float:
        return asyncio.get_running_loop().time()

    def _on_registered(self, event: irc.Registered) -> None:
        self.nick = event.nick
        log.info("chat %s: registered as %s on %s (caps: %s)", self.target, event.nick,
                 event.server, " ".join(sorted(event.caps)) or "none")

    def _on_joined(self, event: irc.Joined) -> None:
        self.state = "joined"
        self._joined_at = self._now()
        self._report(f"chat: joined {self.target.source} {event.channel} as {self.nick}")

    def _on_join_failed(self, event: irc.JoinFailed) -> None:
        self._end("fatal", f"cannot join {event.channel}: {event.reason} ({event.code})")

    def _on_parted(self, event: irc.Parted) -> None:
        self._end("fatal", f"out of {event.channel}: {event.reason}")

    def _on_registration_failed(self, event: irc.RegistrationFailed) -> None:
        self._end("fatal", f"login refused: {event.reason}")

    def _on_server_error(self, event: irc.ServerError) -> None:
        self._end("lost", f"the server closed the link: {event.text}")

    def _on_timed_out(self, event: irc.TimedOut) -> None:
        self._end("lost", f"no answer: {event.what}")

    def _on_reconnect(self, event: irc.Reconnect) -> None:
        self._end("reconnect", "RECONNECT")

    def _on_bad_line(self, event: irc.BadLine) -> None:
        self._bad_log("%s: %s", event.reason, event.sample)

    def _on_flood(self, event: irc.Flood) -> None:
        self._flood_log("%d lines over the budget just now", event.dropped,
                        occurrences=event.dropped)

    def _on_notice(self, event: irc.Notice) -> None:
        self._notice_log("%s", event.text)

    def _end(self, kind: str, detail: str) -> None:
        if self._protocol is not None:
            self._protocol.finish(kind, detail)

    def _on_line(self, event: irc.Message | irc.UserNotice) -> None:
        self.take(chat_line(event))

    def take(self, line: ChatLine, source: str | None = None, asked: str = "") -> None:
        """One line from this channel, whatever its platform: judged, held, handed on.
        ``source``: its platform when the channel carries several (Streamer.bot);
        ``asked``: a trigger it asks for by name."""
        self.lines += 1
        now = self._now()
        source = source or self.target.source
        control = self._control
        # Who may move the face at all comes first; then the streamer's own commands and
        # triggers (a trigger is a command, a reward or a sub: it must not be dropped as
        # one), then the policy's rules and rates for ordinary chat.
        refused = self.policy.screen(line)
        if refused is not None:
            self._reject(line, refused, source=source)
            return
        seen = text_event(line, Verdict(True, "taken", self.policy.text_of(line) or line.text,
                                        self.settings.policy.weights.of(line)),
                          source, self.target.group, mood=self.settings.mood.enabled,
                          named=asked)
        held: str | None = None  # a trigger the line matched, held back by its cooldown
        if control is not None:
            if self._command(line, seen):
                return
            after = control.match_triggers(seen)
            if after is None:
                return
            if after.speak:  # a speak trigger: read and mouthed, past the rates
                self._hold_or_submit(after, now)
                return
            named = after.meta.get(TRIGGER_KEY)
            held = named if isinstance(named, str) else None
        verdict = self.policy.judge(line, now)
        if not verdict.taken:
            self._reject(line, verdict.reason, held, source)
            return
        text = text_event(line, verdict, source, self.target.group,
                          mood=self.settings.mood.enabled)
        if held is not None:
            text = dataclasses.replace(text, meta=MappingProxyType({**text.meta,
                                                                    TRIGGER_KEY: held}))
        self._hold_or_submit(text, now)

    def _reject(self, line: ChatLine, reason: str, trigger: str | None = None,
                source: str | None = None) -> None:
        if self._control is None:
            return
        event = text_event(line, Verdict(False, reason, line.text),
                           source or self.target.source, self.target.group, mood=False)
        self._control.reject(event, SHOWN_AS.get(reason, reason), trigger)

    def _command(self, line: ChatLine, event: TextEvent) -> bool:
        """A broadcaster's or moderator's ``!kansei`` command: obeyed, and the line taken."""
        settings = self.settings
        if not settings.control_commands or self._control is None:
            return False
        if not (line.broadcaster or line.moderator):
            return False
        control = self._control
        try:
            if self._correction(line):
                control.reject(event, "command")
                return True
            changes = parse_command(line.text, settings.control_prefix,
                                    control.controls_dict().get("off", ()))
            if changes is None:
                return False
            control.set_controls(changes, "chat", line.login or line.user)
        except ConfigError as exc:
            log.info("chat %s: %s's command refused: %s", self.target, line.user, exc)
        else:
            log.info("chat %s: %s: %s", self.target, line.user, line.text[:100])
        control.reject(event, "command")
        return True

    def _correction(self, line: ChatLine) -> bool:
        """A ``!kansei correct``/``uncorrect`` command, taken (or refused: one log line);
        False if the line is not one."""
        command = parse_correction(line.text, self.settings.control_prefix)
        if command is None:
            return False
        control, who = self._control, line.login or line.user
        desk = control.corrections if control is not None else None
        if desk is None:
            raise ConfigError("corrections are a default-model feature; this server reads "
                              "words as the paper did (--mode paper)")
        channel = self.target.group
        if command.undo:
            gone = desk.undo(channel, source="chat", user=who)
            log.info("chat %s: %s took back correction %d (%r)", self.target, line.user,
                     gone.number, gone.text[:60])
        else:
            made = desk.correct(command.emotion, line=command.line, channel=channel,
                                source="chat", user=who)
            log.info("chat %s: %s: %r was %s", self.target, line.user, made.text[:60],
                     made.label)
        return True

    def _hold_or_submit(self, text: TextEvent, now: float) -> None:
        if self.settings.delay <= 0:
            self._submit(text)
            return
        for early in self._holdback.push(text, now):
            self._submit(early)
        self._arm_holdback()

    def clear(self, event: irc.ClearChat | irc.ClearMessage) -> None:
        """A moderator's removal (Twitch CLEARMSG/CLEARCHAT, a YouTube deletion or ban)."""
        self._on_clear(event)

    def _on_clear(self, event: irc.ClearChat | irc.ClearMessage) -> None:
        match = clear_matcher(event, self.target.group)
        gone: list[TextEvent] = []

        def held(text: TextEvent) -> bool:
            if match(text):
                gone.append(text)
                return True
            return False

        removed = self._holdback.withdraw(held)
        if self._control is not None:
            for text in gone:
                self._control.reject(text, "removed")
        if self._control is not None:
            removed += self._control.withdraw(match)
        self.withdrawn += removed
        if removed:
            self._removed_log("%d line(s) before they showed", removed)

    # -- the holdback ---------------------------------------------------------------------
    def _arm_holdback(self) -> None:
        deadline = self._holdback.next_deadline
        if self._hold_timer is not None or deadline is None:
            return
        self._hold_timer = asyncio.get_running_loop().call_at(deadline, self._release)

    def _release(self) -> None:
        self._hold_timer = None
        for text in self._holdback.due(self._now()):
            self._submit(text)
        self._arm_holdback()

    def _submit(self, text: TextEvent) -> None:
        try:
            self._sink(text)
            self.submitted += 1
        except KanseiError as exc:
            self._refused_log("%s", exc)


_EVENT_HANDLERS: Final[Mapping[type, Callable[[ChatConnection, Any], None]]] = {
    irc.Registered: ChatConnection._on_registered,
    irc.Joined: ChatConnection._on_joined,
    irc.JoinFailed: ChatConnection._on_join_failed,
    irc.Parted: ChatConnection._on_parted,
    irc.RegistrationFailed: ChatConnection._on_registration_failed,
    irc.ServerError: ChatConnection._on_server_error,
    irc.TimedOut: ChatConnection._on_timed_out,
    irc.Reconnect: ChatConnection._on_reconnect,
    irc.BadLine: ChatConnection._on_bad_line,
    irc.Flood: ChatConnection._on_flood,
    irc.Notice: ChatConnection._on_notice,
    irc.Message: ChatConnection._on_line,
    irc.UserNotice: ChatConnection._on_line,
    irc.ClearChat: ChatConnection._on_clear,
    irc.ClearMessage: ChatConnection._on_clear,
}


class ChatInput:
    """Every ``--chat`` channel: an :class:`~streamer.contract.ports.Input`."""

    def __init__(self, targets: tuple[ChatTarget, ...], settings: ChatSettings | None = None,
                 control: Control | None = None,
                 report: Callable[[str], None] = _report,
                 rng: random.Random | None = None) -> None:
        self.targets = targets
        self.settings = settings or ChatSettings()
        self.policy = ChatPolicy(self.settings.policy)
        self._control = control
        self._report = report
        self._rng = rng or random.Random()
        self.connections: list[ChatConnection] = []
        self.readers: list[YouTubeReader] = []
        self.event_readers: list[EventSubReader] = []
        #: the connection (policy, holdback, engine path) each event reader hands lines to
        self.event_connections: list[ChatConnection] = []
        self.bots: list[StreamerbotReader] = []
        self._no_bot = RateLimitedLog(log, "trigger: a streamerbot action with no "
                                      "--chat streamerbot://... to run it", first=1)
        self._tasks: list[asyncio.Task[None]] = []
        self.log_budget = LogBudget(LOG_LINES_PER_MINUTE)
        self._sink: EventSink | None = None
        #: bots' lines (POST /api/event), made when the first comes
        self.bots_channel: ChatConnection | None = None

    async def start(self, sink: EventSink) -> None:
        self._sink = sink
        for target in self.targets:
            if self._control is not None and self.settings.mood.enabled:
                self._control.configure_mood(target.group, self.settings.mood)
            conn = ChatConnection(target, self.settings, self.policy, sink, self._control,
                                  self._report, self._rng, self.log_budget)
            context = conn._ssl()  # a bad ca_file is a start-up error, not a retry loop
            self.connections.append(conn)
            if target.youtube:
                reader = self._youtube(target, conn, context)
                self.readers.append(reader)
                self._tasks.append(asyncio.create_task(reader.run(), name=f"chat {target}"))
                continue
            if target.streamerbot:
                from adapters._streamerbot import StreamerbotReader
                from streamer.chat.streamerbot import Config as StreamerbotConfig

                s = self.settings
                bot = StreamerbotReader(
                    str(target), target.url, StreamerbotConfig(s.streamerbot_password),
                    target.group, conn.take, conn.clear, self._report, rng=self._rng,
                    backoff_base=s.backoff_base, backoff_cap=s.backoff_cap)
                self.bots.append(bot)
                self._tasks.append(asyncio.create_task(bot.run(), name=f"chat {target}"))
                continue
            self._tasks.append(asyncio.create_task(conn.run(), name=f"chat {target}"))
        for target in self.settings.events:
            if self._control is not None and self.settings.mood.enabled:
                self._control.configure_mood(target.group, self.settings.mood)
            conn = ChatConnection(target, self.settings, self.policy, sink, self._control,
                                  self._report, self._rng, self.log_budget)
            events = self._eventsub(target, conn)
            self.event_connections.append(conn)
            self.event_readers.append(events)
            self._tasks.append(asyncio.create_task(events.run(), name=f"events {target}"))

    def status(self, now: float) -> tuple[LinkStatus, ...]:
        """One link per channel (:class:`~streamer.contract.ports.Reporting`)."""
        bots = {bot.name: bot for bot in self.bots}
        return (*(_bot_link(bots[str(conn.target)], now) if str(conn.target) in bots
                  else conn.link(now) for conn in self.connections),
                *(reader.link(now) for reader in self.event_readers))

    def _eventsub(self, target: ChatTarget, conn: ChatConnection) -> EventSubReader:
        from adapters._eventsub import EventSubReader
        from streamer.chat.eventsub import SCOPES as EVENTSUB_SCOPES

        s = self.settings
        if not s.twitch_client_id:
            raise ConfigError(_no_client_id(target))
        auth = twitch_auth.TwitchAuth(
            twitch_auth.Config(s.twitch_client_id, EVENTSUB_SCOPES, s.backoff_base,
                               s.backoff_cap),
            _read_secret(EVENTS_TOKEN_SECRET), _read_secret(EVENTS_REFRESH_SECRET), self._rng)
        return EventSubReader(f"twitch:{target.channel.lstrip('#')}", target.channel.lstrip("#"),
                              auth, ws_url=s.eventsub_url, api=s.twitch_api,
                              auth_url=s.twitch_auth_url, take=conn.take, report=self._report,
                              keep_tokens=_keep_tokens, context=conn._ssl(), rng=self._rng,
                              backoff_base=s.backoff_base, backoff_cap=s.backoff_cap)

    def take_bot(self, event: TextEvent, trigger: str) -> None:
        """A bot's line (``POST /api/event``, the WebSocket's ``event``): judged as chat by
        the same policy (bot filter, allow/deny, rates, roles, mood, triggers), in a channel
        of its own, ``bots`` (:class:`~streamer.contract.ports.BotGate`)."""
        conn = self.bots_channel
        if conn is None:
            if self._sink is None:
                return
            if self._control is not None and self.settings.mood.enabled:
                self._control.configure_mood(BOTS.group, self.settings.mood)
            conn = self.bots_channel = ChatConnection(
                BOTS, self.settings, self.policy, self._sink, self._control, self._report,
                self._rng, self.log_budget)
        user = event.user or event.source
        conn.take(ChatLine(channel=BOTS.channel, login=user.casefold(), user=user,
                           text=event.text), event.source, trigger)

    def send_action(self, action: ActionEvent) -> None:
        """A trigger's ``streamerbot`` action: run by every Streamer.bot connection
        (:class:`~streamer.contract.ports.ActionTaker`)."""
        if action.kind != "streamerbot":
            return
        if not self.bots:
            self._no_bot("trigger %s names Streamer.bot action %r: add --chat "
                         "streamerbot://127.0.0.1:8080 to run it", action.trigger, action.name)
        for bot in self.bots:
            bot.do_action(action)

    def _youtube(self, target: ChatTarget, conn: ChatConnection,
                 context: ssl.SSLContext | None) -> YouTubeReader:
        from adapters._youtube import YouTubeReader
        from streamer.chat.youtube import Config as YouTubeConfig

        s = self.settings
        if not s.youtube_key:
            raise ConfigError(_no_youtube_key(target))
        config = YouTubeConfig(target.channel, min_interval=s.youtube_interval,
                               backoff_base=s.backoff_base, backoff_cap=s.backoff_cap)
        return YouTubeReader(str(target), config, s.youtube_api, s.youtube_key, conn.take,
                             conn.clear, self._report, context=context, rng=self._rng)

    async def close(self) -> None:
        for reader in self.readers:
            reader.close()
        for events in self.event_readers:
            events.close()
        for bot in self.bots:
            bot.close()
        for conn in self.connections:
            await conn.close()
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        self._tasks.clear()


def _bot_link(bot: StreamerbotReader, now: float) -> LinkStatus:
    if bot.state == "connected":
        return LinkStatus(bot.name, LinkState.CONNECTED, f"{bot.core.lines} lines")
    if bot.state == "logging in":
        return LinkStatus(bot.name, LinkState.AUTHORISING, bot.core.state.value)
    if bot.state == "retrying" and bot.retry_at is not None:
        return LinkStatus.retrying(bot.name, bot.retry_at, now)
    if bot.state == "stopped":
        return LinkStatus(bot.name, LinkState.STOPPED, "not reconnecting (see the log)")
    return LinkStatus(bot.name, LinkState.CONNECTING, bot.url)


# -- settings ---------------------------------------------------------------------------------
def _targets(value: Any, what: str) -> tuple[ChatTarget, ...]:
    items = [value] if isinstance(value, str) else value
    targets = checks.list_of(parse_target, items, what, max_items=100)
    if not targets:
        raise ConfigError(f"{what} lists no channel")
    return targets


def _names(value: Any, what: str) -> tuple[str, ...]:
    return checks.list_of(lambda v, w: checks.text(v, w, max_len=200), value, what)


def _table(build: Callable[[Mapping[str, Any]], Any]) -> Callable[[Any, str], Any]:
    def check(value: Any, what: str) -> Any:
        if not isinstance(value, dict):
            raise ConfigError(f"{what} must be a table, e.g. {what.rsplit('.', 1)[-1]} = "
                              "{ key = value }")
        try:
            return build(value)
        except TypeError as exc:
            raise ConfigError(f"{what}: {exc}") from None
    return check


def _prefix(value: Any, what: str) -> str:
    prefix = checks.text(value, what, max_len=30).strip()
    if len(prefix.split()) != 1:
        raise ConfigError(f"{what} must be one word, like !kansei, not {prefix!r}")
    return prefix


def _api_url(value: Any, what: str) -> str:
    url = checks.text(value, what, max_len=500)
    if not url.startswith(("https://", "http://")) or " " in url:
        raise ConfigError(f"{what} must be an http(s) address like {YOUTUBE_API}, not {url!r}")
    return url


def _nick(value: Any, what: str) -> str:
    nick = checks.text(value, what, max_len=50)
    if not nick.replace("_", "").replace("-", "").isalnum() or not nick.isascii():
        raise ConfigError(f"{what}: {nick!r} is not a nick (letters, digits, _ and -)")
    return nick


def _token(ctx: BuildContext) -> str | None:
    from streamer.userconfig import read_secret

    token = os.environ.get(TOKEN_ENV, "").strip()
    return token or read_secret(TOKEN_SECRET)


def _secret_path(name: str) -> Path:
    from streamer.userconfig import secret_path

    return secret_path(name)


def _youtube_key() -> str | None:
    from streamer.userconfig import read_secret

    return os.environ.get(YOUTUBE_KEY_ENV, "").strip() or read_secret(YOUTUBE_KEY_SECRET)


def _no_youtube_key(target: object) -> str:
    return (f"--chat {target} needs a YouTube Data API key: set {YOUTUBE_KEY_ENV} or put the "
            f"key in {_secret_path(YOUTUBE_KEY_SECRET)} (see docs/streaming/youtube.md)")


def _no_client_id(target: object) -> str:
    return (f"--events {target} needs a Twitch app's client id: register an app (Public "
            "client) at dev.twitch.tv/console and set inputs.chat.twitch_client_id or "
            "--twitch-client-id (see docs/streaming/eventsub.md)")


def _read_secret(name: str) -> str | None:
    from streamer.userconfig import read_secret

    return read_secret(name)


def _keep_tokens(tokens: twitch_auth.Tokens) -> None:
    from streamer.userconfig import write_secret

    write_secret(EVENTS_TOKEN_SECRET, tokens.access)
    if tokens.refresh:
        write_secret(EVENTS_REFRESH_SECRET, tokens.refresh)


def _event_targets(value: Any, what: str) -> tuple[ChatTarget, ...]:
    items = [value] if isinstance(value, str) else value
    targets = checks.list_of(_event_target, items, what, max_items=20)
    if not targets:
        raise ConfigError(f"{what} lists no channel")
    return targets


def _event_target(value: Any, what: str) -> ChatTarget:
    target = parse_target(value, what)
    if not target.twitch:
        raise ConfigError(f"{what}: {value!r} is not twitch:CHANNEL (EventSub is Twitch's)")
    return target


def _client_id(value: Any, what: str) -> str:
    client_id = checks.text(value, what, max_len=100).strip()
    if not client_id.isascii() or not client_id.isalnum():
        raise ConfigError(f"{what}: {client_id!r} is not a Twitch client id (letters and "
                          "digits, from dev.twitch.tv/console)")
    return client_id


def _ws_url(value: Any, what: str) -> str:
    url = checks.text(value, what, max_len=500)
    if not url.startswith(("wss://", "ws://")) or " " in url:
        raise ConfigError(f"{what} must be a ws(s) address like {EVENTSUB_URL}, not {url!r}")
    return url
def _streamerbot_password() -> str | None:
    from streamer.userconfig import read_secret

    return (os.environ.get(STREAMERBOT_PASSWORD_ENV, "")
            or read_secret(STREAMERBOT_PASSWORD_SECRET))


def settings_from(values: Mapping[str, Any], token: str | None = None,
                  youtube_key: str | None = None,
                  streamerbot_password: str | None = None) -> ChatSettings:
    policy = PolicyConfig(
        ignore_commands=values["ignore_commands"],
        command_prefixes=tuple(values["command_prefixes"]),
        ignore_known_bots=values["ignore_known_bots"],
        bots=tuple(values["bots"]), allow=tuple(values["allow"]), deny=tuple(values["deny"]),
        rates=values["rates"], weights=values["weights"],
        celebrate=tuple(values["celebrate"]), celebrate_text=values["celebrate_text"])
    return ChatSettings(nick=values["nick"], delay=values["delay"], policy=policy,
                        mood=values["mood"], twitch_server=values["twitch_server"],
                        ca_file=values["ca_file"], token=token,
                        control_commands=values["control_commands"],
                        control_prefix=values["control_prefix"],
                        youtube_api=values["youtube_api"],
                        youtube_interval=values["youtube_interval"], youtube_key=youtube_key,
                        events=values.get("events") or (),
                        twitch_client_id=values.get("twitch_client_id"),
                        eventsub_url=values.get("eventsub_url", EVENTSUB_URL),
                        twitch_api=values.get("twitch_api", TWITCH_API),
                        twitch_auth_url=values.get("twitch_auth_url",
                                                   twitch_auth.DEFAULT_AUTH),
                        streamerbot_password=streamerbot_password)


def _build(values: Mapping[str, Any], ctx: BuildContext) -> ChatInput:
    targets: tuple[ChatTarget, ...] = values["channels"] or ()
    settings = settings_from(values, _token(ctx) if any(t.twitch for t in targets) else None,
                             _youtube_key() if any(t.youtube for t in targets) else None,
                             _streamerbot_password() if any(t.streamerbot for t in targets)
                             else None)
    if settings.token and not settings.nick:
        raise ConfigError(f"{TOKEN_ENV} is set: set [inputs.chat] nick (or --chat-nick) to "
                          "the Twitch login the token belongs to")
    youtube = next((t for t in targets if t.youtube), None)
    if youtube is not None and not settings.youtube_key:
        raise ConfigError(_no_youtube_key(youtube))
    events = next(iter(settings.events), None)
    if events is not None and not settings.twitch_client_id:
        raise ConfigError(_no_client_id(events))
    for target in targets:
        if target.streamerbot and not settings.streamerbot_password \
                and not is_loopback_host(target.host):
            log.warning("%s is on another computer and Kansei Face has no password for it: "
                        "turn on Authentication in Streamer.bot's WebSocket Server settings "
                        "and set %s (or the %s secret)", target, STREAMERBOT_PASSWORD_ENV,
                        STREAMERBOT_PASSWORD_SECRET)
    server = settings.twitch_server
    targets = tuple(
        ChatTarget(t.source, server.host, server.port, t.channel, t.tls, t.nick)
        if t.twitch else t for t in targets)
    return ChatInput(targets, settings, ctx.control)


def _describe(chat: ChatInput) -> str:
    lines = []
    for conn in chat.connections:
        t = conn.target
        if t.youtube:
            key = f"key from {YOUTUBE_KEY_ENV} or the {YOUTUBE_KEY_SECRET} secret"
            lines.append(f"chat: {t} (YouTube Data API at {chat.settings.youtube_api}, {key})")
            continue
        if t.streamerbot:
            password = (f"password from {STREAMERBOT_PASSWORD_ENV} or the "
                        f"{STREAMERBOT_PASSWORD_SECRET} secret"
                        if chat.settings.streamerbot_password else "no password")
            lines.append(f"chat: {t} (Streamer.bot's WebSocket server, {password})")
            continue
        lines.append(f"chat: {t} ({t.host}:{t.port}, {'TLS' if t.tls else 'plain TCP'}, "
                     f"{conn.login})")
    s = chat.settings
    for t in s.events:
        lines.append(f"events: {t} (Twitch EventSub at {s.eventsub_url}, client id "
                     f"{s.twitch_client_id}, token in the {EVENTS_TOKEN_SECRET} secret)")
    mood = f"mood after lines < {s.mood.quiet_gap:g} s apart" if s.mood.enabled else "no mood"
    delay = f", held {s.delay:g} s for moderators" if s.delay > 0 else ""
    rates = s.policy.rates
    total = f", {rates.total:g}/s in all" if len(chat.connections) > 1 else ""
    lines.append(f"chat policy: {mood}; at most {rates.channel:g} lines/s per "
                 f"channel, {rates.user:g}/s per user{total}{delay}")
    return "\n".join(lines)


SPEC: Final = AdapterSpec(
    name="chat",
    role="input",
    section=Section("inputs.chat", "chat (Twitch, YouTube, Streamer.bot, IRC)", (
        Option("channels", _targets,
               "read this chat: twitch:CHANNEL, youtube:VIDEO_ID, youtube:@handle, "
               "streamerbot://HOST[:PORT] (Streamer.bot's WebSocket server), "
               "irc://HOST[:PORT]/#channel or ircs://HOST[:PORT]/#channel (repeatable)", None,
               flag="--chat", metavar="URL", takes="append", toml="array of strings"),
        Option("nick", _nick, "IRC nick (default kanseiNNN; on Twitch: justinfanNNNNN, "
               "or the login a KANSEI_TWITCH_TOKEN belongs to)", None, flag="--chat-nick",
               metavar="NICK"),
        Option("delay", lambda v, w: checks.number(v, w, low=0.0, high=60.0),
               "seconds a chat line waits before it moves the face, so moderators can "
               "remove it first", 0.0, flag="--chat-delay", metavar="SECONDS", toml="number"),
        Option("ignore_commands", checks.boolean, "ignore lines that are bot commands",
               True, toml="boolean"),
        Option("command_prefixes", _names, "what bot commands start with", ("!",),
               toml="array of strings"),
        Option("ignore_known_bots", checks.boolean, "ignore Nightbot, StreamElements, "
               "Streamlabs, Moobot, Fossabot and Wizebot", True, toml="boolean"),
        Option("bots", _names, "more bot logins to ignore", (), toml="array of strings"),
        Option("allow", _names, "only these users move the face (empty: everyone)", (),
               toml="array of strings"),
        Option("deny", _names, "these users never move the face", (),
               toml="array of strings"),
        Option("rates", _table(Rates.from_table),
               "lines per second that may move the face: user, user_burst, channel, "
               "channel_burst, total, total_burst (all channels together)", Rates(),
               toml="table"),
        Option("weights", _table(Weights.from_table),
               "how much a line counts in the mood: subscriber, moderator, vip, broadcaster, "
               "first_message (factors), bits_per_100 (added), max", Weights(), toml="table"),
        Option("mood", _table(MoodConfig.from_table),
               "how a busy channel blends: enabled, quiet_gap, half_life, rise, attack, "
               "release, neutral_weight, gain", MoodConfig(), toml="table"),
        Option("celebrate", _names, "Twitch notices (msg-id), YouTube events (superchat, "
               "supersticker, membership, milestone, giftmembership) and Twitch EventSub "
               "events (follow, hypetrain_begin, hypetrain_progress, hypetrain_end, "
               "redemption) that light the face up without a message of their own",
               CELEBRATED, toml="array of strings"),
        Option("celebrate_text", lambda v, w: checks.text(v, w, max_len=500),
               "what a celebrated notice reads as", "yay, thank you!"),
        Option("control_commands", checks.boolean, "obey the broadcaster's and moderators' "
               "chat commands (!kansei pause, resume, cap EMOTION X, off/on EMOTION, hold S, "
               "fade S, mood W)", False, flag="--chat-commands", takes="switch",
               toml="boolean"),
        Option("control_prefix", _prefix, "what those commands start with", DEFAULT_PREFIX),
        Option("twitch_server", checks.endpoint, "Twitch's IRC endpoint (TLS)", TWITCH_SERVER),
        Option("youtube_api", _api_url, "the YouTube Data API's address", YOUTUBE_API),
        Option("youtube_interval", lambda v, w: checks.number(v, w, low=1.0, high=60.0),
               "seconds at least between two reads of a YouTube chat (each costs 5 quota "
               "units; the default 6 keeps a 3-hour stream within the 10,000 a day)", 6.0,
               flag="--youtube-interval", metavar="SECONDS", toml="number"),
        Option("ca_file", checks.path, "trust this CA file (PEM) instead of the system's "
               "for TLS chat servers; in a config file, relative to the file", None,
               relative_path=True),
        # -- Twitch EventSub (docs/streaming/eventsub.md) --
        Option("events", _event_targets, "read this Twitch channel's events over EventSub: "
               "twitch:CHANNEL (redemptions, cheers, follows, subs, gifts, raids, hype "
               "trains; repeatable)", None, flag="--events", metavar="twitch:CHANNEL",
               takes="append", toml="array of strings"),
        Option("twitch_client_id", _client_id, "the client id of your Twitch app (a public "
               "client), for --events", None, flag="--twitch-client-id", metavar="ID"),
        Option("eventsub_url", _ws_url, "Twitch's EventSub WebSocket address", EVENTSUB_URL),
        Option("twitch_api", _api_url, "the Twitch Helix API's address", TWITCH_API),
        Option("twitch_auth_url", _api_url, "Twitch's OAuth address",
               twitch_auth.DEFAULT_AUTH),
    ), primary="channels"),
    build=_build,
    describe=_describe,
    order=30,
    enabled_by=("events",),
)
