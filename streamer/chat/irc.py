"""A sans-I/O IRC client that reads channels: registration, capabilities, keepalive, joins.

Feed it what happens — :meth:`IrcClient.connection_made`, :meth:`~IrcClient.receive_data`,
:meth:`~IrcClient.timer` — each with the time ``now``; it returns :data:`Event` s and queues
the bytes to send (:meth:`~IrcClient.data_to_send`). It never reads a clock and never
sleeps: every timeout is a deadline (:attr:`~IrcClient.next_deadline`) at which the glue calls
:meth:`~IrcClient.timer`.

Registration, as IRCv3 capability negotiation describes it: ``CAP LS 302``, ``NICK`` and
``USER`` go out at once; a server that knows CAP holds registration until ``CAP END``, after
we have requested the capabilities we want (:data:`WANTED_CAPS`) among those it offers. A
server without CAP answers ``421`` or just registers us; one that never answers is given
``cap_timeout`` seconds, then ``CAP END`` goes out anyway — registration cannot hang on a
silent server. Twitch does not negotiate: with ``direct_caps`` the client sends
``CAP REQ`` for them straight away, then ``PASS``/``NICK``, as Twitch's documentation says.

A rejected nick (``432``/``433``/``436``/``437``) during registration is followed by the next
candidate of :class:`NickPicker` (9 characters at most by default, the RFC 2812 limit that
servers such as ngircd keep); after ``max_nick_tries`` the registration fails.
Join errors (``403``, ``405``, ``471``, ``473``, ``474``, ``475``, ``477``, and Twitch's
``NOTICE`` for a suspended or missing channel) become one :class:`JoinFailed` each.

We only ever send what a read-only client needs: ``CAP``, ``PASS`` (a Twitch token),
``NICK``, ``USER``, ``JOIN``, ``PING``/``PONG`` and ``QUIT``. Nothing received is answered
but ``PING``.

What a server sends has a budget in bytes and in lines a second (:class:`IrcConfig`); a line
beyond it — ``PING`` too — is dropped before it is parsed and counted (:class:`Flood`). PONGs
have a budget of their own: a server flooding ``PING`` gets one ``PONG`` a second at most,
for the newest of them, so what we owe it stays one line however fast it asks.
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Final

from irctokens.line import Line, build

from streamer.chat.events import (
    NO_TAGS,
    BadLine,
    ClearChat,
    ClearMessage,
    Event,
    Flood,
    Joined,
    JoinFailed,
    Message,
    Notice,
    Parted,
    Reconnect,
    Registered,
    RegistrationFailed,
    ServerError,
    Tags,
    TimedOut,
    UserNotice,
)
from streamer.chat.framing import MAX_LINE_BYTES, BadInput, LineReader, parse_line
from streamer.contract.ratelimit import RateConfig, TokenBucket

__all__ = [
    "JOIN_ERRORS",
    "WANTED_CAPS",
    "BadLine",
    "ClearChat",
    "ClearMessage",
    "Event",
    "Flood",
    "IrcClient",
    "IrcConfig",
    "JoinFailed",
    "Joined",
    "Message",
    "NickPicker",
    "Notice",
    "Parted",
    "Reconnect",
    "Registered",
    "RegistrationFailed",
    "ServerError",
    "TimedOut",
    "UserNotice",
    "normalise_channel",
    "strip_formatting",
]

#: Capabilities requested wherever a server offers them: tags on every line, and Twitch's
#: tags (display names, badges, emotes, bits...) and commands (CLEARCHAT, CLEARMSG,
#: USERNOTICE, RECONNECT, NOTICE ids).
WANTED_CAPS: Final[tuple[str, ...]] = ("message-tags", "twitch.tv/tags", "twitch.tv/commands")

#: Numeric -> what it means, for the replies that refuse a JOIN.
JOIN_ERRORS: Final[Mapping[str, str]] = MappingProxyType({
    "403": "no such channel",
    "405": "joined too many channels",
    "471": "the channel is full",
    "473": "the channel is invite-only",
    "474": "banned from the channel",
    "475": "the channel needs a key",
    "477": "the channel needs a registered nick",
})
#: Twitch NOTICE msg-ids that mean the JOIN went nowhere.
_TWITCH_JOIN_NOTICES: Final[Mapping[str, str]] = MappingProxyType({
    "msg_channel_suspended": "the channel does not exist or has been suspended",
    "msg_banned": "banned from the channel",
    "msg_requires_verified_phone_number": "the channel needs a verified account",
})
#: Numerics that reject our nick during registration.
_NICK_ERRORS: Final = frozenset({"432", "433", "436", "437"})
#: Numerics that end registration for good.
_FATAL_NUMERICS: Final[Mapping[str, str]] = MappingProxyType({
    "464": "the server password is wrong",
    "465": "banned from this server",
})
#: Twitch says this in a NOTICE when the token is refused.
_AUTH_FAILED: Final = ("login authentication failed", "improperly formatted auth",
                       "login unsuccessful")

_FORMATTING: Final = re.compile(
    r"\x03(?:\d{1,2}(?:,\d{1,2})?)?"  # mIRC colour, optional fg[,bg]
    r"|\x04(?:[0-9a-fA-F]{6}(?:,[0-9a-fA-F]{6})?)?"  # hex colour
    r"|[\x02\x0f\x11\x16\x1d\x1e\x1f]"  # bold, reset, monospace, reverse, italic, strike, underline
)
_CTCP: Final = "\x01"


def strip_formatting(text: str) -> str:
    """``text`` without IRC colour and style codes."""
    return _FORMATTING.sub("", text)


def normalise_channel(name: str) -> str:
    """``#name`` in lower case (IRC channel names are case-insensitive)."""
    name = name.strip()
    if not name.startswith(("#", "&")):
        name = "#" + name
    return name.lower()


# -- configuration ----------------------------------------------------------------------------
#: Nick of last resort when the configured one is refused as erroneous (432).
FALLBACK_NICK: Final = "kansei"


@dataclass(frozen=True, slots=True)
class IrcConfig:
    channels: tuple[str, ...]
    nick: str = FALLBACK_NICK
    username: str = "kansei"
    realname: str = "Kansei Face (read-only)"
    #: sent as PASS (a Twitch token as ``oauth:...``); never logged
    password: str | None = field(default=None, repr=False)
    wanted_caps: tuple[str, ...] = WANTED_CAPS
    #: request ``wanted_caps`` with CAP REQ at once, no LS (Twitch's own endpoint)
    direct_caps: bool = False
    #: send USER (Twitch ignores it and its docs leave it out)
    send_user: bool = True
    max_nick_len: int = 9
    max_nick_tries: int = 8
    cap_timeout: float = 5.0
    register_timeout: float = 30.0
    #: after 001, join at the end of the MOTD, or after this long without one
    motd_timeout: float = 3.0
    #: seconds of silence from the server before we PING it, then seconds for any answer
    ping_after: float = 90.0
    ping_timeout: float = 30.0
    max_line_bytes: int = MAX_LINE_BYTES
    #: inbound budget in bytes/s (and burst) and in lines/s (and burst): a line beyond
    #: either is dropped unparsed and counted, PING like any other (512 KiB/s is ~700
    #: Twitch lines a second; the line budget bounds the parsing a flood of tiny lines costs)
    flood_rate: float = 512 * 1024
    flood_burst: int = 1024 * 1024
    flood_lines: float = 1000.0
    flood_lines_burst: int = 2000
    #: PONGs per second at most (and burst): a PING that finds none is answered later, once
    #: for all the PINGs that came meanwhile (one PONG a burst shows we are alive)
    pong_rate: float = 1.0
    pong_burst: int = 2

    def __post_init__(self) -> None:
        if not self.channels:
            raise ValueError("IrcConfig needs at least one channel")
        object.__setattr__(self, "channels",
                           tuple(dict.fromkeys(normalise_channel(c) for c in self.channels)))


class NickPicker:
    """Nick candidates: the configured nick (cut to ``max_len``), then variants with three
    random digits; after a ``432`` (erroneous nickname) the variants are built from
    :data:`FALLBACK_NICK` instead."""

    def __init__(self, nick: str, max_len: int, rng: random.Random) -> None:
        self.max_len = max_len
        self._base = nick
        self._rng = rng
        self.current = nick[:max_len]
        self.tries = 1

    def next(self, erroneous: bool) -> str:
        if erroneous:
            self._base = FALLBACK_NICK
        stem = self._base[: max(1, self.max_len - 3)]
        self.current = f"{stem}{self._rng.randrange(1000):03d}"
        self.tries += 1
        return self.current


def _nick_of(source: str | None) -> str:
    return "" if source is None else source.partition("!")[0]


def _tags(line: Line) -> Tags:
    return MappingProxyType(dict(line.tags)) if line.tags else NO_TAGS


# -- the client -------------------------------------------------------------------------------
class IrcClient:
    """One connection's IRC state. ``state``: idle -> negotiating (CAP) -> registering ->
    registered -> closed (after QUIT, a fatal error, a timeout or RECONNECT: a new
    connection needs a new client)."""

    def __init__(self, config: IrcConfig, rng: random.Random | None = None) -> None:
        self.config = config
        self.state = "idle"
        self.caps: set[str] = set()
        self.server = ""
        self.joined: set[str] = set()
        #: channels still wanted (a refused JOIN removes one)
        self.channels: list[str] = list(config.channels)
        self._nicks = NickPicker(config.nick, config.max_nick_len, rng or random.Random())
        self._reader = LineReader(config.max_line_bytes)
        self._out: list[str] = []
        self._events: list[Event] = []
        self._offered: dict[str, str] = {}
        self._joins_sent = False
        self._flood = TokenBucket(RateConfig(config.flood_rate, config.flood_burst), 0.0)
        self._flood_lines = TokenBucket(
            RateConfig(config.flood_lines, config.flood_lines_burst), 0.0)
        self._pongs = TokenBucket(RateConfig(config.pong_rate, config.pong_burst), 0.0)
        self._flood_dropped = 0
        #: the newest unanswered PING's parameters, while the PONG budget is spent
        self._pong_owed: list[str] | None = None
        self._pong_send_deadline: float | None = None
        # deadlines (None: not armed)
        self._cap_deadline: float | None = None
        self._register_deadline: float | None = None
        self._join_deadline: float | None = None
        self._ping_deadline: float | None = None
        self._pong_deadline: float | None = None
        self.lines_received = 0
        self.bad_lines = 0

    @property
    def nick(self) -> str:
        return self._nicks.current

    # -- inputs -------------------------------------------------------------------------
    def connection_made(self, now: float) -> list[Event]:
        """The transport is up: queue the registration."""
        if self.state != "idle":
            raise RuntimeError(f"connection_made in state {self.state}")
        c = self.config
        self._flood = TokenBucket(RateConfig(c.flood_rate, c.flood_burst), now)
        self._flood_lines = TokenBucket(RateConfig(c.flood_lines, c.flood_lines_burst), now)
        self._pongs = TokenBucket(RateConfig(c.pong_rate, c.pong_burst), now)
        if c.direct_caps:
            if c.wanted_caps:
                self._send("CAP", "REQ", " ".join(c.wanted_caps))
            self.state = "registering"
        else:
            self._send("CAP", "LS", "302")
            self.state = "negotiating"
            self._cap_deadline = now + c.cap_timeout
        if c.password is not None:
            self._send("PASS", c.password)
        self._send("NICK", self.nick)
        if c.send_user:
            self._send("USER", c.username, "0", "*", c.realname)
        self._register_deadline = now + c.register_timeout
        self._ping_deadline = now + c.ping_after
        return self._take_events()

    def receive_data(self, data: bytes, now: float) -> list[Event]:
        """Bytes from the server; the events they make."""
        if self.state == "closed":
            return []
        for item in self._reader.feed(data):
            if self.state == "closed":
                break  # ERROR, RECONNECT or a failure earlier in this chunk: the rest is moot
            # Every line, bad or PING, spends the budget before it costs any parsing.
            if not (self._flood_lines.take(now)
                    and (isinstance(item, BadInput) or self._flood.take(now, len(item)))):
                self._flood_dropped += 1
                continue
            if isinstance(item, BadInput):
                self._bad(item)
                continue
            line = parse_line(item)
            if isinstance(line, BadInput):
                self._bad(line)
                continue
            self.lines_received += 1
            self._alive(now)
            handler = _HANDLERS.get(line.command)
            if handler is not None:
                handler(self, line, now)
        if self._flood_dropped:
            self._events.append(Flood(self._flood_dropped))
            self._flood_dropped = 0
        return self._take_events()

    def timer(self, now: float) -> list[Event]:
        """Call at (or after) :attr:`next_deadline`."""
        if self.state == "closed":
            return []
        c = self.config
        if self._cap_deadline is not None and now >= self._cap_deadline:
            self._end_caps()  # a server that never answered CAP LS
        if self._register_deadline is not None and now >= self._register_deadline:
            self._fail(TimedOut(f"registration ({c.register_timeout:g} s)"))
            return self._take_events()
        if self._join_deadline is not None and now >= self._join_deadline:
            self._join_all()
        if self._pong_deadline is not None and now >= self._pong_deadline:
            self._fail(TimedOut(f"the server's answer to PING ({c.ping_timeout:g} s)"))
            return self._take_events()
        if self._pong_send_deadline is not None and now >= self._pong_send_deadline:
            self._pong_send_deadline = None
            self._answer_ping(now)
        if self._ping_deadline is not None and now >= self._ping_deadline:
            self._send("PING", "kansei")
            self._ping_deadline = None
            self._pong_deadline = now + c.ping_timeout
        return self._take_events()

    @property
    def next_deadline(self) -> float | None:
        armed = [d for d in (self._cap_deadline, self._register_deadline, self._join_deadline,
                             self._ping_deadline, self._pong_deadline,
                             self._pong_send_deadline) if d is not None]
        return min(armed, default=None)

    def quit(self, reason: str = "bye") -> None:
        """Queue QUIT and stop (nothing else is sent or reported after it)."""
        if self.state not in ("idle", "closed"):
            self._send("QUIT", reason)
        self._close()

    def data_to_send(self) -> bytes:
        """Everything queued since the last call, as bytes to write."""
        if not self._out:
            return b""
        data = "".join(self._out).encode("utf-8")
        self._out.clear()
        return data

    # -- helpers ------------------------------------------------------------------------
    def _send(self, command: str, *params: str) -> None:
        self._out.append(build(command, list(params)).format() + "\r\n")

    def _take_events(self) -> list[Event]:
        events, self._events = self._events, []
        return events

    def _bad(self, item: BadInput) -> None:
        self.bad_lines += 1
        self._events.append(BadLine(item.reason, item.sample))

    def _alive(self, now: float) -> None:
        self._pong_deadline = None
        self._ping_deadline = now + self.config.ping_after

    def _close(self) -> None:
        self.state = "closed"
        self._cap_deadline = self._register_deadline = self._join_deadline = None
        self._ping_deadline = self._pong_deadline = self._pong_send_deadline = None
        self._pong_owed = None

    def _fail(self, event: Event) -> None:
        self._events.append(event)
        self._close()

    def _ours(self, channel: str) -> str | None:
        name = channel.lower()
        return name if name in self.config.channels else None

    def _end_caps(self) -> None:
        if self.state == "negotiating":
            self._send("CAP", "END")
            self.state = "registering"
        self._cap_deadline = None

    def _join_all(self) -> None:
        self._join_deadline = None
        if self._joins_sent:
            return
        self._joins_sent = True
        for channel in self.channels:
            self._send("JOIN", channel)

    # -- handlers (see _HANDLERS) -------------------------------------------------------
    def _answer_ping(self, now: float) -> None:
        if self._pong_owed is None:
            return
        if self._pongs.take(now):
            self._send("PONG", *self._pong_owed)
            self._pong_owed = None
        elif self._pong_send_deadline is None:
            wait = (1.0 - self._pongs.available(now)) / self.config.pong_rate
            self._pong_send_deadline = now + max(wait, 1e-3)

    def _on_ping(self, line: Line, now: float) -> None:
        # The newest token replaces an unanswered one: a burst of PINGs is one PONG.
        self._pong_owed = list(line.params) or ["kansei"]
        self._answer_ping(now)

    def _on_cap(self, line: Line, now: float) -> None:
        params = line.params
        if len(params) < 3:
            return
        sub = params[1].upper()
        if sub == "LS" and self.state == "negotiating":
            more = len(params) > 3 and params[2] == "*"
            for token in params[-1].split():
                name, _, value = token.partition("=")
                if name in self.config.wanted_caps:  # a server may offer without end
                    self._offered[name] = value
            if more:
                return
            wanted = [cap for cap in self.config.wanted_caps if cap in self._offered]
            if wanted:
                self._send("CAP", "REQ", " ".join(wanted))
                self._cap_deadline = now + self.config.cap_timeout
            else:
                self._end_caps()
        elif sub == "ACK":
            # Only what we asked for: an ACK of anything else (or ACKs without end) is not ours.
            self.caps.update(c for c in params[-1].split() if c in self.config.wanted_caps)
            self._end_caps()
        elif sub == "NAK":
            self._end_caps()

    def _on_unknown_command(self, line: Line, now: float) -> None:
        # 421 CAP: a server from before capability negotiation; it registers us as is.
        if len(line.params) >= 2 and line.params[1].upper() == "CAP":
            self._cap_deadline = None
            if self.state == "negotiating":
                self.state = "registering"

    def _on_welcome(self, line: Line, now: float) -> None:
        if self.state not in ("negotiating", "registering"):
            return
        self.state = "registered"
        self._cap_deadline = self._register_deadline = None
        if line.params:
            self._nicks.current = line.params[0]
        self.server = line.source or ""
        self._events.append(Registered(self.nick, self.server, frozenset(self.caps)))
        self._join_deadline = now + self.config.motd_timeout

    def _on_motd_end(self, line: Line, now: float) -> None:
        if self.state == "registered":
            self._join_all()

    def _on_nick_error(self, line: Line, now: float) -> None:
        if self.state not in ("negotiating", "registering"):
            return
        if self._nicks.tries >= self.config.max_nick_tries:
            self._fail(RegistrationFailed(
                f"no nick accepted after {self._nicks.tries} tries (last: {self.nick}, "
                f"{line.params[-1] if line.params else line.command})"))
            return
        self._send("NICK", self._nicks.next(erroneous=line.command == "432"))

    def _on_fatal_numeric(self, line: Line, now: float) -> None:
        self._fail(RegistrationFailed(_FATAL_NUMERICS[line.command]))

    def _on_join_error(self, line: Line, now: float) -> None:
        channel = self._ours(line.params[1]) if len(line.params) >= 2 else None
        if channel is None:
            return
        self._refused(channel, line.command, JOIN_ERRORS[line.command],
                      line.params[-1] if len(line.params) >= 3 else "")

    def _refused(self, channel: str, code: str, reason: str, text: str) -> None:
        if channel in self.channels:
            self.channels.remove(channel)
        self.joined.discard(channel)
        self._events.append(JoinFailed(channel, code, reason, text))

    def _on_join(self, line: Line, now: float) -> None:
        if not line.params or _nick_of(line.source).lower() != self.nick.lower():
            return
        channel = self._ours(line.params[0])
        if channel is not None and channel not in self.joined:
            self.joined.add(channel)
            self._events.append(Joined(channel))

    def _on_part(self, line: Line, now: float) -> None:
        if not line.params or _nick_of(line.source).lower() != self.nick.lower():
            return
        channel = self._ours(line.params[0])
        if channel is not None and channel in self.joined:
            self.joined.discard(channel)
            self._events.append(Parted(channel, line.params[-1] if len(line.params) > 1
                                       else "parted"))

    def _on_kick(self, line: Line, now: float) -> None:
        if len(line.params) < 2 or line.params[1].lower() != self.nick.lower():
            return
        channel = self._ours(line.params[0])
        if channel is not None:
            self.joined.discard(channel)
            if channel in self.channels:
                self.channels.remove(channel)
            reason = line.params[2] if len(line.params) > 2 else ""
            self._events.append(Parted(channel, f"kicked by {_nick_of(line.source)}"
                                       + (f": {reason}" if reason else "")))

    def _on_privmsg(self, line: Line, now: float) -> None:
        if len(line.params) < 2:
            return
        channel = self._ours(line.params[0])
        if channel is None:
            return  # private messages and channels we did not ask for
        text = line.params[1]
        action = False
        if text.startswith(_CTCP):
            body = text.strip(_CTCP)
            verb, _, rest = body.partition(" ")
            if verb.upper() != "ACTION":
                return  # other CTCP requests are not chat, and we never answer them
            text, action = rest, True
        self._events.append(Message(channel, _nick_of(line.source), strip_formatting(text),
                                    _tags(line), action))

    def _on_usernotice(self, line: Line, now: float) -> None:
        channel = self._ours(line.params[0]) if line.params else None
        if channel is not None:
            text = line.params[1] if len(line.params) > 1 else ""
            self._events.append(UserNotice(channel, strip_formatting(text), _tags(line)))

    def _on_clearchat(self, line: Line, now: float) -> None:
        channel = self._ours(line.params[0]) if line.params else None
        if channel is not None:
            login = line.params[1].lower() if len(line.params) > 1 and line.params[1] else None
            self._events.append(ClearChat(channel, login, _tags(line)))

    def _on_clearmsg(self, line: Line, now: float) -> None:
        channel = self._ours(line.params[0]) if line.params else None
        tags = _tags(line)
        msg_id = tags.get("target-msg-id", "")
        if channel is not None and msg_id:
            self._events.append(ClearMessage(channel, msg_id, tags.get("login", "").lower(),
                                             tags))

    def _on_notice(self, line: Line, now: float) -> None:
        if not line.params:
            return
        target, text = line.params[0], line.params[-1]
        tags = _tags(line)
        msg_id = tags.get("msg-id", "")
        channel = self._ours(target)
        if channel is not None and msg_id in _TWITCH_JOIN_NOTICES:
            self._refused(channel, msg_id, _TWITCH_JOIN_NOTICES[msg_id], text)
            return
        if self.state != "registered" and text.strip().lower() in _AUTH_FAILED:
            self._fail(RegistrationFailed(f"the server refused the login: {text}"))
            return
        self._events.append(Notice(target, text, tags))

    def _on_reconnect(self, line: Line, now: float) -> None:
        self._fail(Reconnect())

    def _on_error(self, line: Line, now: float) -> None:
        self._fail(ServerError(line.params[-1] if line.params else "closing"))


Handler = Callable[[IrcClient, Line, float], None]

#: Command -> handler. Everything else is read and ignored.
_HANDLERS: Final[Mapping[str, Handler]] = MappingProxyType({
    "PING": IrcClient._on_ping,
    "CAP": IrcClient._on_cap,
    "421": IrcClient._on_unknown_command,
    "001": IrcClient._on_welcome,
    "376": IrcClient._on_motd_end,
    "422": IrcClient._on_motd_end,
    **dict.fromkeys(_NICK_ERRORS, IrcClient._on_nick_error),
    **dict.fromkeys(_FATAL_NUMERICS, IrcClient._on_fatal_numeric),
    **dict.fromkeys(JOIN_ERRORS, IrcClient._on_join_error),
    "JOIN": IrcClient._on_join,
    "PART": IrcClient._on_part,
    "KICK": IrcClient._on_kick,
    "PRIVMSG": IrcClient._on_privmsg,
    "USERNOTICE": IrcClient._on_usernotice,
    "CLEARCHAT": IrcClient._on_clearchat,
    "CLEARMSG": IrcClient._on_clearmsg,
    "NOTICE": IrcClient._on_notice,
    "RECONNECT": IrcClient._on_reconnect,
    "ERROR": IrcClient._on_error,
})
