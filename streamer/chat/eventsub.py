"""Twitch EventSub over its WebSocket transport, sans I/O: what each message means, which
subscriptions to make, and when the connection is dead.

The glue opens WebSockets and tells :class:`EventSubSession` about them by number
(:meth:`~EventSubSession.opened`, :meth:`~EventSubSession.receive`,
:meth:`~EventSubSession.lost`); it calls :meth:`~EventSubSession.timer` when
:attr:`~EventSubSession.next_deadline` has come, and carries out what comes back. Time is
passed in.

==================  ======================================================================
state               what happens
==================  ======================================================================
``CONNECTING``      a socket is open; its ``session_welcome`` must come within
                    :attr:`Config.welcome_timeout` s
``SUBSCRIBING``     welcomed: the glue makes the subscriptions of :data:`SUBSCRIPTIONS`
                    (``POST /helix/eventsub/subscriptions``) within the 10 s Twitch allows
``LISTENING``       notifications become chat lines; silence longer than
                    ``keepalive_timeout_seconds`` (plus :attr:`Config.keepalive_grace`) means
                    a dead link: :class:`Dead`, and the glue reconnects after a backoff
``MOVING``          ``session_reconnect``: a second socket to ``reconnect_url`` is opened
                    while the old one keeps delivering; its welcome makes it the socket
                    (the subscriptions move with it) and the old one is closed
==================  ======================================================================

Twitch sends a message at least once: message ids are remembered in a bounded table and a
repeat is dropped. A message that is not a JSON object is counted and dropped (the glue logs
it, rate-limited); nothing a server sends raises.

Each notification becomes the :class:`~streamer.chat.twitch.ChatLine` the IRC path makes
for the same thing (``kind`` is the IRC USERNOTICE ``msg-id`` where there is one: ``sub``,
``resub``, ``subgift``, ``submysterygift``, ``raid``; a cheer is a ``message`` with
``bits``), so one policy and one trigger table read both; what IRC has no line for is
``redemption`` (with the reward's id and title), ``follow`` and ``hypetrain_begin`` /
``hypetrain_progress`` / ``hypetrain_end``.
"""

from __future__ import annotations

import enum
import json
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Final

from streamer.chat.twitch import ChatLine, strip_cheermotes

__all__ = [
    "SCOPES",
    "SUBSCRIPTIONS",
    "Config",
    "Dead",
    "Dropped",
    "EventSubSession",
    "Line",
    "MoveTo",
    "Moved",
    "Revoked",
    "Session",
    "State",
    "Subscription",
    "Welcomed",
    "event_line",
]

#: Longest text taken from one event (Twitch chat allows 500 characters).
_MAX_TEXT: Final = 2000
#: More bits, viewers or months than this are read as this.
_MAX_COUNT: Final = 10_000_000


class State(enum.Enum):
    CONNECTING = "connecting"
    SUBSCRIBING = "subscribing"
    LISTENING = "listening"
    MOVING = "moving to a new connection"
    CLOSED = "closed"


@dataclass(frozen=True, slots=True)
class Subscription:
    """One EventSub subscription type: its ``version``, the ``condition`` keys that take the
    broadcaster's id (``moderator_user_id`` takes the token's user), the ``scope`` it needs
    (empty: none) and what it is for people."""

    type: str
    version: str
    condition: tuple[str, ...]
    scope: str
    what: str

    def body(self, broadcaster_id: str, user_id: str, session_id: str) -> dict[str, Any]:
        """The JSON body of ``POST /helix/eventsub/subscriptions``."""
        condition = {key: user_id if key == "moderator_user_id" else broadcaster_id
                     for key in self.condition}
        return {"type": self.type, "version": self.version, "condition": condition,
                "transport": {"method": "websocket", "session_id": session_id}}


#: What is subscribed to (dev.twitch.tv/docs/eventsub/eventsub-subscription-types).
SUBSCRIPTIONS: Final[tuple[Subscription, ...]] = (
    Subscription("channel.channel_points_custom_reward_redemption.add", "1",
                 ("broadcaster_user_id",), "channel:read:redemptions", "channel-point rewards"),
    Subscription("channel.cheer", "1", ("broadcaster_user_id",), "bits:read", "cheers"),
    Subscription("channel.follow", "2", ("broadcaster_user_id", "moderator_user_id"),
                 "moderator:read:followers", "follows"),
    Subscription("channel.subscribe", "1", ("broadcaster_user_id",),
                 "channel:read:subscriptions", "subs"),
    Subscription("channel.subscription.gift", "1", ("broadcaster_user_id",),
                 "channel:read:subscriptions", "gift subs"),
    Subscription("channel.subscription.message", "1", ("broadcaster_user_id",),
                 "channel:read:subscriptions", "resubs"),
    Subscription("channel.raid", "1", ("to_broadcaster_user_id",), "", "raids"),
    Subscription("channel.hype_train.begin", "2", ("broadcaster_user_id",),
                 "channel:read:hype_train", "hype train start"),
    Subscription("channel.hype_train.progress", "2", ("broadcaster_user_id",),
                 "channel:read:hype_train", "hype train progress"),
    Subscription("channel.hype_train.end", "2", ("broadcaster_user_id",),
                 "channel:read:hype_train", "hype train end"),
)
#: The scopes the one-time approval asks for.
SCOPES: Final[tuple[str, ...]] = tuple(dict.fromkeys(s.scope for s in SUBSCRIPTIONS if s.scope))


@dataclass(frozen=True, slots=True)
class Config:
    channel: str  # the channel's login, without '#'
    max_seen: int = 10_000
    #: seconds a new socket has to say welcome
    welcome_timeout: float = 10.0
    #: seconds past keepalive_timeout_seconds before the link counts as dead (network jitter)
    keepalive_grace: float = 2.0
    #: keepalive_timeout_seconds believed, low and high (Twitch's allowed range is 10-600)
    keepalive_bounds: tuple[float, float] = (1.0, 600.0)


# -- what the session tells the glue ---------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Session:
    id: str
    keepalive: float


@dataclass(frozen=True, slots=True)
class Welcomed:
    """Socket ``conn`` is the session: make the subscriptions now."""

    conn: int
    session: Session


@dataclass(frozen=True, slots=True)
class MoveTo:
    """Twitch asks to move: open a socket to ``url`` (and keep ``old`` until it welcomes)."""

    url: str
    old: int


@dataclass(frozen=True, slots=True)
class Moved:
    """The socket ``conn`` took over; close ``old`` (the subscriptions moved with it)."""

    conn: int
    old: int


@dataclass(frozen=True, slots=True)
class Line:
    line: ChatLine
    type: str


@dataclass(frozen=True, slots=True)
class Revoked:
    """Twitch ended a subscription: ``status`` is its reason (``authorization_revoked``,
    ``user_removed``, ``version_removed``)."""

    type: str
    status: str


@dataclass(frozen=True, slots=True)
class Dropped:
    """A message dropped: ``reason`` is ``malformed``, ``duplicate``, ``unknown`` or
    ``unexpected``; ``sample`` is its start."""

    reason: str
    sample: str


@dataclass(frozen=True, slots=True)
class Dead:
    """The link is dead (``why``): close every socket and connect afresh after a backoff."""

    why: str


Event = Welcomed | MoveTo | Moved | Line | Revoked | Dropped | Dead


@dataclass(slots=True)
class _Seen:
    limit: int
    ids: OrderedDict[str, None] = field(default_factory=OrderedDict)

    def add(self, key: str) -> bool:
        if key in self.ids:
            return False
        self.ids[key] = None
        while len(self.ids) > self.limit:
            self.ids.popitem(last=False)
        return True


def _dict(value: Any) -> Mapping[str, Any]:
    return value if isinstance(value, dict) else {}


def _text(value: Any, limit: int = _MAX_TEXT) -> str:
    return value[:limit] if isinstance(value, str) else ""


def _count(value: Any) -> int:
    if isinstance(value, bool):
        return 0
    if isinstance(value, int):
        return max(0, min(value, _MAX_COUNT))
    if isinstance(value, str) and value.isascii() and value.isdigit() and len(value) < 12:
        return min(int(value), _MAX_COUNT)
    return 0


class EventSubSession:
    def __init__(self, config: Config) -> None:
        self.config = config
        self.state = State.CLOSED
        self.conn: int | None = None  # the socket that is the session
        self.moving: int | None = None  # the socket being moved to
        self.session: Session | None = None
        self.next_deadline: float | None = None
        self.notifications = 0
        self.duplicates = 0
        self.malformed = 0
        self.revoked: list[Revoked] = []
        self._seen = _Seen(config.max_seen)
        self._last_heard = 0.0

    # -- sockets ------------------------------------------------------------------------------
    def opened(self, conn: int, now: float) -> None:
        """Socket ``conn`` connected (a fresh one, or the one a :class:`MoveTo` asked for)."""
        if self.state is State.MOVING:
            self.moving = conn  # the old socket's keepalives still count until it welcomes
            return
        self.state = State.CONNECTING
        self.conn = conn
        self._last_heard = now
        self.next_deadline = now + self.config.welcome_timeout

    def lost(self, conn: int, why: str, now: float) -> list[Event]:
        """Socket ``conn`` closed."""
        if conn == self.moving:
            # The new socket failed: the old one goes on until Twitch closes it (4004).
            self.moving = None
            self.state = State.LISTENING
            self._arm(now)
            return []
        if conn != self.conn or self.state is State.CLOSED:
            return []
        if self.state is State.MOVING and self.moving is not None:
            # The old socket closed before the new one welcomed: keep waiting for the new one.
            self.conn, self.moving = self.moving, None
            self.state = State.CONNECTING
            self.next_deadline = now + self.config.welcome_timeout
            return []
        return self._dead(why)

    def move_failed(self, now: float) -> None:
        """The socket a :class:`MoveTo` asked for could not be opened: the old one goes on
        until Twitch closes it."""
        if self.state is State.MOVING and self.moving is None:
            self.state = State.LISTENING
            self._arm(now)

    def subscribed(self, now: float) -> None:
        """The glue made the subscriptions."""
        if self.state is State.SUBSCRIBING:
            self.state = State.LISTENING
            self._arm(now)

    def close(self) -> None:
        self.state = State.CLOSED
        self.conn = self.moving = None
        self.next_deadline = None

    def timer(self, now: float) -> list[Event]:
        if self.next_deadline is None or now < self.next_deadline:
            return []
        if self.state is State.CONNECTING:
            return self._dead(f"no welcome within {self.config.welcome_timeout:g} s")
        if self.state in (State.LISTENING, State.MOVING, State.SUBSCRIBING):
            keepalive = self.session.keepalive if self.session else 10.0
            return self._dead(f"no message for {now - self._last_heard:.0f} s (keepalive "
                              f"timeout {keepalive:g} s)")
        return []

    def _dead(self, why: str) -> list[Event]:
        self.close()
        return [Dead(why)]

    def _arm(self, now: float) -> None:
        keepalive = self.session.keepalive if self.session else 10.0
        self.next_deadline = self._last_heard + keepalive + self.config.keepalive_grace
        self.next_deadline = max(self.next_deadline, now)

    # -- messages -----------------------------------------------------------------------------
    def receive(self, conn: int, text: str | bytes, now: float) -> list[Event]:
        """One WebSocket message on socket ``conn``."""
        if conn not in (self.conn, self.moving) or self.state is State.CLOSED:
            return []
        try:
            message = json.loads(text)
        except (ValueError, RecursionError):
            message = None
        if not isinstance(message, dict):
            self.malformed += 1
            return [Dropped("malformed", _sample(text))]
        meta = _dict(message.get("metadata"))
        kind = meta.get("message_type")
        handler = _MESSAGES.get(kind) if isinstance(kind, str) else None
        if handler is None:
            return [Dropped("unknown", _sample(text))]
        if conn == self.conn:
            self._last_heard = now
            if self.state is State.LISTENING:
                self._arm(now)
        msg_id = meta.get("message_id")
        if kind in ("notification", "revocation") and isinstance(msg_id, str) and msg_id \
                and not self._seen.add(msg_id[:200]):
            self.duplicates += 1
            return [Dropped("duplicate", msg_id[:200])]
        return handler(self, conn, _dict(message.get("payload")), now)

    def _on_welcome(self, conn: int, payload: Mapping[str, Any], now: float) -> list[Event]:
        data = _dict(payload.get("session"))
        session_id = data.get("id")
        if not isinstance(session_id, str) or not session_id:
            return [Dropped("malformed", "a welcome with no session id")]
        low, high = self.config.keepalive_bounds
        raw = data.get("keepalive_timeout_seconds")
        keepalive = float(raw) if isinstance(raw, int | float) and not isinstance(raw, bool) \
            else 10.0
        keepalive = max(low, min(high, keepalive))
        if conn == self.moving and self.state is State.MOVING:
            # The subscriptions moved with the session: the old socket can go.
            old = self.conn
            self.conn, self.moving = conn, None
            keep = self.session.keepalive if self.session else keepalive
            self.session = Session(session_id[:200], keep)
            self.state = State.LISTENING
            self._last_heard = now
            self._arm(now)
            return [Moved(conn, old if old is not None else conn)]
        if conn != self.conn or self.state is not State.CONNECTING:
            return [Dropped("unexpected", "a second welcome")]
        self.session = Session(session_id[:200], keepalive)
        self.state = State.SUBSCRIBING
        self._last_heard = now
        # Twitch closes a socket with no subscription after ``keepalive`` seconds (4003).
        self.next_deadline = now + keepalive + self.config.keepalive_grace
        return [Welcomed(conn, self.session)]

    def _on_keepalive(self, conn: int, payload: Mapping[str, Any], now: float) -> list[Event]:
        return []

    def _on_reconnect(self, conn: int, payload: Mapping[str, Any], now: float) -> list[Event]:
        url = _dict(payload.get("session")).get("reconnect_url")
        if conn != self.conn or not isinstance(url, str) \
                or not url.startswith(("wss://", "ws://")) or len(url) > 2000:
            return [Dropped("unexpected", "a reconnect with no usable reconnect_url")]
        if self.state is State.MOVING:
            return []
        self.state = State.MOVING
        return [MoveTo(url, conn)]

    def _on_notification(self, conn: int, payload: Mapping[str, Any],
                         now: float) -> list[Event]:
        sub_type = _text(_dict(payload.get("subscription")).get("type"), 200)
        line = event_line(sub_type, _dict(payload.get("event")), self.config.channel)
        if line is None:
            return [Dropped("unknown", f"notification {sub_type}")]
        self.notifications += 1
        return [Line(line, sub_type)]

    def _on_revocation(self, conn: int, payload: Mapping[str, Any], now: float) -> list[Event]:
        sub = _dict(payload.get("subscription"))
        event = Revoked(_text(sub.get("type"), 200), _text(sub.get("status"), 100))
        if len(self.revoked) < len(SUBSCRIPTIONS) * 4:
            self.revoked.append(event)
        return [event]


def _sample(text: str | bytes) -> str:
    head = text[:80]
    return head.decode("utf-8", "replace") if isinstance(head, bytes) else head


_MESSAGES: Final[Mapping[str, Callable[[EventSubSession, int, Mapping[str, Any], float],
                                       list[Event]]]] = {
    "session_welcome": EventSubSession._on_welcome,
    "session_keepalive": EventSubSession._on_keepalive,
    "session_reconnect": EventSubSession._on_reconnect,
    "notification": EventSubSession._on_notification,
    "revocation": EventSubSession._on_revocation,
}


# -- notifications -> chat lines -------------------------------------------------------------
def _user(event: Mapping[str, Any], prefix: str = "user") -> tuple[str, str, str]:
    """(login, display name, id) of the ``user_*`` (or ``PREFIX_*``) fields."""
    login = _text(event.get(f"{prefix}_login"), 100).lower()
    name = _text(event.get(f"{prefix}_name"), 100).strip() or login
    return login, name, _text(event.get(f"{prefix}_id"), 100)


def _message_text(event: Mapping[str, Any]) -> str:
    message = event.get("message")
    if isinstance(message, dict):
        message = message.get("text")
    return " ".join(_text(message).split())


def _redemption(e: Mapping[str, Any]) -> dict[str, Any]:
    reward = _dict(e.get("reward"))
    return {"kind": "redemption", "text": " ".join(_text(e.get("user_input")).split()),
            "reward": _text(reward.get("id"), 100),
            "reward_title": " ".join(_text(reward.get("title"), 100).split()),
            "amount": str(_count(reward.get("cost"))) if reward.get("cost") is not None
            else ""}


def _cheer(e: Mapping[str, Any]) -> dict[str, Any]:
    # Like IRC's PRIVMSG with a bits tag: cheermotes lose their amount.
    return {"kind": "message", "text": strip_cheermotes(_message_text(e)),
            "bits": _count(e.get("bits")), "anonymous": e.get("is_anonymous") is True}


def _follow(e: Mapping[str, Any]) -> dict[str, Any]:
    return {"kind": "follow", "text": ""}


def _tier(e: Mapping[str, Any]) -> int:
    # "1000", "2000", "3000" (Prime is "1000" too) -> 1, 2, 3
    return min(_count(e.get("tier")) // 1000, 3)


def _subscribe(e: Mapping[str, Any]) -> dict[str, Any] | None:
    if e.get("is_gift") is True:
        return None  # the gifter's channel.subscription.gift is the one event of a gift
    return {"kind": "sub", "text": "", "tier": _tier(e), "subscriber": True}


def _gift(e: Mapping[str, Any]) -> dict[str, Any]:
    total = _count(e.get("total"))
    return {"kind": "subgift" if total == 1 else "submysterygift", "text": "",
            "tier": _tier(e), "amount": str(total), "anonymous": e.get("is_anonymous") is True}


def _resub(e: Mapping[str, Any]) -> dict[str, Any]:
    return {"kind": "resub", "text": _message_text(e), "tier": _tier(e), "subscriber": True,
            "amount": str(_count(e.get("cumulative_months")))}


def _raid(e: Mapping[str, Any]) -> dict[str, Any]:
    return {"kind": "raid", "text": "", "prefix": "from_broadcaster_user",
            "amount": str(_count(e.get("viewers")))}


def _hype(kind: str) -> Callable[[Mapping[str, Any]], dict[str, Any]]:
    def read(e: Mapping[str, Any]) -> dict[str, Any]:
        return {"kind": kind, "text": "", "amount": str(_count(e.get("level"))),
                "broadcaster": True}
    return read


#: subscription type -> how its event reads as a line (None: not a line of its own).
_EVENTS: Final[Mapping[str, Callable[[Mapping[str, Any]], dict[str, Any] | None]]] = {
    "channel.channel_points_custom_reward_redemption.add": _redemption,
    "channel.cheer": _cheer,
    "channel.follow": _follow,
    "channel.subscribe": _subscribe,
    "channel.subscription.gift": _gift,
    "channel.subscription.message": _resub,
    "channel.raid": _raid,
    "channel.hype_train.begin": _hype("hypetrain_begin"),
    "channel.hype_train.progress": _hype("hypetrain_progress"),
    "channel.hype_train.end": _hype("hypetrain_end"),
}


def event_line(sub_type: str, event: Mapping[str, Any], channel: str) -> ChatLine | None:
    """The chat line of one notification's ``event``, or None (a type not read, or an event
    that is not a line of its own)."""
    reader = _EVENTS.get(sub_type)
    fields = reader(event) if reader is not None else None
    if fields is None:
        return None
    if fields.get("broadcaster"):  # a hype train is the channel's own
        login, name, user_id = _user(event, "broadcaster_user")
    elif fields.get("anonymous"):
        login, name, user_id = "", "anonymous", ""
    else:
        login, name, user_id = _user(event, fields.get("prefix", "user"))
    ident = _text(event.get("id"), 200)
    return ChatLine(
        channel=f"#{channel}", login=login, user=name or login or "someone",
        text=fields["text"], kind=fields["kind"], user_id=user_id, msg_id=ident,
        bits=fields.get("bits", 0), subscriber=fields.get("subscriber", False),
        broadcaster=bool(fields.get("broadcaster")), amount=fields.get("amount", ""),
        tier=fields.get("tier", 0), reward=fields.get("reward", ""),
        reward_title=fields.get("reward_title", ""))
