"""Streamer.bot's WebSocket server as a chat source, sans I/O: what to send, and what each
message means.

Streamer.bot (docs.streamer.bot/api/websocket) greets every client with a ``Hello`` that
carries ``info`` and, when its server has authentication on, ``authentication``
``{challenge, salt}``; the client answers ``Authenticate`` with
``base64(sha256(base64(sha256(password + salt)) + challenge))``. Requests are JSON objects
``{"request": NAME, "id": ID, ...}`` answered ``{"id": ID, "status": "ok"|"error", ...}``;
events come only after ``Subscribe`` as ``{"event": {"source", "type"}, "data": {...}}``.

:class:`StreamerbotClient` is a state machine. The glue calls :meth:`~StreamerbotClient.opened`
when the WebSocket is up, hands each text message to :meth:`~StreamerbotClient.receive`, sends
whatever :meth:`~StreamerbotClient.take_outgoing` returns, and calls
:meth:`~StreamerbotClient.tick` now and then (the Hello and each request have a deadline).
Time is passed in.

==================  =============================================  ======================
state               sent on entering it                            left on
==================  =============================================  ======================
``HELLO``           nothing: the server speaks first               ``Hello``
``AUTHENTICATING``  ``Authenticate``                               its answer
``LISTING``         ``GetEvents`` (what this instance offers)      its answer
``SUBSCRIBING``     ``Subscribe`` (those of :data:`EVENTS` it      its answer
                    offers; all of them if it did not say),
                    ``GetActions``
``READY``           ``DoAction`` for each trigger that asks         the connection's end
``REFUSED``         none: the password was refused (no retry)      never
==================  =============================================  ======================

Chat from each platform Streamer.bot connects becomes a
:class:`~streamer.chat.twitch.ChatLine` with its platform as ``source`` (``twitch``,
``youtube``, ``kick``, ``trovo``); Twitch channel-point redemptions carry the reward's title
as ``reward`` (so ``reward = "Hug me"`` in the trigger table matches them); a
``General.Custom`` event (a Streamer.bot action's "WebSocket broadcast") is read like a
``POST /api/event`` body: ``text``, ``user``, ``trigger``, ``source``.
"""

from __future__ import annotations

import base64
import enum
import hashlib
import json
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Final

from streamer.chat.events import ClearChat, ClearMessage
from streamer.chat.twitch import ChatLine
from streamer.suggest import did_you_mean

__all__ = ["EVENTS", "Action", "ActionDone", "ActionFailed", "Actions", "BadMessage", "Config",
           "Event", "Line", "Ready", "Refused", "State", "StreamerbotClient", "TimedOut",
           "UnknownAction", "auth_response"]

#: What we subscribe to: chat of each platform, its removals, redemptions, custom events.
EVENTS: Final[Mapping[str, tuple[str, ...]]] = {
    "Twitch": ("ChatMessage", "ChatMessageDeleted", "UserBanned", "UserTimedOut",
               "RewardRedemption", "Cheer", "Sub", "ReSub", "GiftSub", "Raid"),
    "YouTube": ("Message", "MessageDeleted", "UserBanned", "SuperChat", "NewSponsor"),
    "Kick": ("ChatMessage", "UserBanned", "UserTimedOut"),
    "Trovo": ("ChatMessage",),
    "General": ("Custom",),
}
#: Longest text taken from one message.
MAX_TEXT: Final = 2000
#: Actions remembered from GetActions (names and ids), and requests awaiting an answer.
MAX_ACTIONS: Final = 5000
MAX_PENDING: Final = 256
#: Twitch roles as Streamer.bot numbers them.
_TWITCH_ROLES: Final = {2: "vip", 3: "moderator", 4: "broadcaster"}


def auth_response(password: str, salt: str, challenge: str) -> str:
    """Streamer.bot's (and obs-websocket's) answer to a challenge."""
    secret = base64.b64encode(hashlib.sha256((password + salt).encode()).digest()).decode()
    return base64.b64encode(hashlib.sha256((secret + challenge).encode()).digest()).decode()


class State(enum.Enum):
    HELLO = "waiting for Streamer.bot's Hello"
    AUTHENTICATING = "logging in"
    LISTING = "asking for its events"
    SUBSCRIBING = "subscribing"
    READY = "reading events"
    REFUSED = "refused"


@dataclass(frozen=True, slots=True)
class Config:
    #: the WebSocket server's password (never logged, never in a repr); None: no auth
    password: str | None = field(default=None, repr=False)
    #: seconds to wait for the Hello, and for each answer
    timeout: float = 10.0


# -- events -------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Ready:
    """Logged in and subscribed: ``name`` and ``version`` of the Streamer.bot instance."""

    name: str
    version: str
    authenticated: bool


@dataclass(frozen=True, slots=True)
class Line:
    """A chat line, redemption or custom event; ``source`` is its platform."""

    line: ChatLine
    source: str
    #: a trigger this event names (a custom event's ``trigger``): fired by name
    named: str = ""


@dataclass(frozen=True, slots=True)
class Actions:
    """GetActions answered: how many actions Streamer.bot has."""

    count: int


@dataclass(frozen=True, slots=True)
class Action:
    """A trigger's ``streamerbot`` action, by name or id."""

    ref: str
    trigger: str = ""


@dataclass(frozen=True, slots=True)
class UnknownAction:
    """A trigger named an action Streamer.bot does not have (not sent); ``line`` says so."""

    ref: str
    line: str


@dataclass(frozen=True, slots=True)
class ActionDone:
    ref: str


@dataclass(frozen=True, slots=True)
class ActionFailed:
    ref: str
    error: str


@dataclass(frozen=True, slots=True)
class Refused:
    """The password was refused: ``line`` says so and the fix; not retried."""

    line: str


@dataclass(frozen=True, slots=True)
class TimedOut:
    """No Hello, or no answer to a request, in time: the glue closes and reconnects."""

    what: str


@dataclass(frozen=True, slots=True)
class BadMessage:
    """A message that is not JSON, or not a shape we know (``kind``); dropped."""

    kind: str
    detail: str


Event = (Ready | Line | Actions | UnknownAction | ActionDone | ActionFailed | Refused
         | TimedOut | BadMessage | ClearChat | ClearMessage)


_Reader = Callable[["StreamerbotClient", Mapping[str, Any]], "Event | None"]


def _text(value: Any, limit: int = MAX_TEXT) -> str:
    return value[:limit] if isinstance(value, str) else ""


def _dict(value: Any) -> Mapping[str, Any]:
    return value if isinstance(value, dict) else {}


def _int(value: Any, high: int = 10_000_000) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return 0
    return int(max(0, min(value, high)))


class StreamerbotClient:
    def __init__(self, config: Config, group: str) -> None:
        self.config = config
        self.group = group
        self.state = State.HELLO
        self.deadline: float | None = None
        self.info_name = ""
        self.version = ""
        self.actions: dict[str, str] = {}  # casefolded name -> the name
        self.action_ids: set[str] = set()
        self.actions_known = False
        self.events = 0
        self.lines = 0
        self._next_id = 0
        self._outgoing: list[str] = []
        #: request id -> (request name, its action ref, deadline)
        self._pending: OrderedDict[str, tuple[str, str, float]] = OrderedDict()

    # -- to the glue ------------------------------------------------------------------------
    @property
    def refused(self) -> bool:
        return self.state is State.REFUSED

    @property
    def has_outgoing(self) -> bool:
        return bool(self._outgoing)

    def take_outgoing(self) -> list[str]:
        out, self._outgoing = self._outgoing, []
        return out

    def opened(self, now: float) -> None:
        """A new connection: wait for its Hello."""
        if self.state is State.REFUSED:
            return
        self.state = State.HELLO
        self._pending.clear()
        self._outgoing.clear()
        self.deadline = now + self.config.timeout

    def tick(self, now: float) -> list[Event]:
        """Deadlines: a missing Hello or a request left unanswered is a timeout."""
        if self.state is State.HELLO and self.deadline is not None and now >= self.deadline:
            self.deadline = None
            return [TimedOut("Hello")]
        for req_id, (name, ref, due) in list(self._pending.items()):
            if now < due:
                break  # in order of sending: the rest are later
            del self._pending[req_id]
            if name == "DoAction":
                return [ActionFailed(ref, "no answer in time")]
            return [TimedOut(name)]
        return []

    def do_action(self, action: Action, now: float) -> list[Event]:
        """Run a Streamer.bot action (by name, or by id): sent when connected, else
        reported as failed (a trigger is of the moment: it is not queued)."""
        if self.state is not State.READY:
            return [ActionFailed(action.ref, f"not connected ({self.state.value})")]
        ref = action.ref
        by_id = ref in self.action_ids
        if self.actions_known and not by_id and ref.casefold() not in self.actions:
            hint = did_you_mean(ref, self.actions.values())
            return [UnknownAction(ref, f"Streamer.bot has no action {ref!r}{hint}; "
                                  "the trigger's streamerbot = must name one of its actions "
                                  "(or its id)")]
        target = {"id": ref} if by_id or (not self.actions_known and _looks_like_id(ref)) \
            else {"name": ref}
        args = {"kanseiTrigger": action.trigger} if action.trigger else {}
        self._request("DoAction", now, ref, action=target, args=args)
        return []

    # -- from the server --------------------------------------------------------------------
    def receive(self, message: str | bytes, now: float) -> list[Event]:
        if self.state is State.REFUSED:
            return []
        try:
            body = json.loads(message)
        except (ValueError, RecursionError):
            return [BadMessage("malformed", "a message that is not JSON")]
        if not isinstance(body, dict):
            return [BadMessage("malformed", "a message that is not a JSON object")]
        if body.get("request") == "Hello" or (self.state is State.HELLO and "info" in body):
            return self._hello(body, now)
        if "status" in body and "id" in body:
            return self._answer(body, now)
        event = body.get("event")
        if isinstance(event, dict):
            return self._event(_text(event.get("source"), 60), _text(event.get("type"), 60),
                               body.get("data"))
        return [BadMessage("unknown", "a message with no request, answer or event")]

    def _hello(self, body: Mapping[str, Any], now: float) -> list[Event]:
        if self.state is not State.HELLO:
            return [BadMessage("unexpected", "a second Hello")]
        info = _dict(body.get("info"))
        self.info_name = _text(info.get("name"), 100) or "Streamer.bot"
        self.version = _text(info.get("version"), 40)
        self.deadline = None
        auth = body.get("authentication")
        if isinstance(auth, dict):
            password = self.config.password
            if not password:
                self.state = State.REFUSED
                return [Refused("Streamer.bot's WebSocket server asks for a password: set "
                                "KANSEI_STREAMERBOT_PASSWORD or put it in the "
                                "streamerbot-password secret (see docs/streaming/"
                                "streamerbot.md)")]
            salt, challenge = _text(auth.get("salt"), 200), _text(auth.get("challenge"), 200)
            self.state = State.AUTHENTICATING
            self._request("Authenticate", now, authentication=auth_response(
                password, salt, challenge))
            return []
        self._list(now)
        return []

    def _list(self, now: float) -> None:
        self.state = State.LISTING
        self._request("GetEvents", now)

    def _subscribe(self, offered: Any, now: float) -> None:
        """Subscribe to the events of :data:`EVENTS` the instance offers (an older
        Streamer.bot has no Kick, say, and refuses a Subscribe that names it)."""
        offered = _dict(offered)
        events = {source: [k for k in kinds if isinstance(offered.get(source), list)
                           and k in offered[source]] for source, kinds in EVENTS.items()
                  } if offered else {k: list(v) for k, v in EVENTS.items()}
        self.state = State.SUBSCRIBING
        self._request("Subscribe", now, events={k: v for k, v in events.items() if v})
        self._request("GetActions", now)

    def _answer(self, body: Mapping[str, Any], now: float) -> list[Event]:
        req_id = _text(body.get("id"), 200)
        pending = self._pending.pop(req_id, None)
        if pending is None:
            return []  # an answer to a request of a connection before this one
        name, ref, _ = pending
        ok = body.get("status") == "ok"
        error = _text(body.get("error"), 200) or "no reason given"
        if name == "Authenticate":
            if not ok:
                self.state = State.REFUSED
                return [Refused(f"Streamer.bot refused the password ({error}): check "
                                "KANSEI_STREAMERBOT_PASSWORD or the streamerbot-password "
                                "secret against Servers/Clients > WebSocket Server > "
                                "Authentication in Streamer.bot")]
            self._list(now)
            return []
        if name == "GetEvents":
            self._subscribe(body.get("events") if ok else None, now)
            return []
        if name == "Subscribe":
            if not ok:
                return [BadMessage("refused", f"Subscribe was refused: {error}")]
            self.state = State.READY
            return [Ready(self.info_name, self.version, self.config.password is not None)]
        if name == "GetActions":
            return self._actions(body) if ok else [BadMessage("refused",
                                                              f"GetActions: {error}")]
        if name == "DoAction":
            return [ActionDone(ref)] if ok else [ActionFailed(ref, error)]
        return []

    def _actions(self, body: Mapping[str, Any]) -> list[Event]:
        items = body.get("actions")
        self.actions.clear()
        self.action_ids.clear()
        for item in items[:MAX_ACTIONS] if isinstance(items, list) else ():
            item = _dict(item)
            name, action_id = _text(item.get("name"), 200), _text(item.get("id"), 100)
            if name:
                self.actions[name.casefold()] = name
            if action_id:
                self.action_ids.add(action_id)
        self.actions_known = True
        return [Actions(len(self.actions))]

    def _request(self, name: str, now: float, ref: str = "", **fields: Any) -> None:
        if len(self._outgoing) >= MAX_PENDING:
            return  # the socket is not taking what we write; the glue reconnects
        self._next_id += 1
        req_id = f"kansei:{self._next_id}"
        while len(self._pending) >= MAX_PENDING:
            self._pending.popitem(last=False)
        self._pending[req_id] = (name, ref, now + self.config.timeout)
        self._outgoing.append(json.dumps({"request": name, "id": req_id, **fields}))

    # -- events -----------------------------------------------------------------------------
    def _event(self, source: str, kind: str, data: Any) -> list[Event]:
        self.events += 1
        reader = _READERS.get((source, kind))
        if reader is None:
            return []  # an event we did not ask for, or do not use
        data = _dict(data)
        out = reader(self, data)
        if out is None:
            return [BadMessage("shape", f"a {source}.{kind} event without what it needs")]
        if isinstance(out, Line):
            self.lines += 1
        return [out]

    def _line(self, source: str, data: Mapping[str, Any], named: str = "",
              **fields: Any) -> Line:
        return Line(ChatLine(channel=self.group, **fields), source, named)

    def _twitch_chat(self, data: Mapping[str, Any]) -> Event | None:
        m = _dict(data.get("message"))
        if m:  # the shape @streamerbot/client types: everything under "message"
            text = _text(m.get("message"))
            login = _text(m.get("username"), 100)
            role = _int(m.get("role"), 10)
            badges = tuple(_text(_dict(b).get("name"), 60) for b in m.get("badges") or ()
                           if isinstance(b, dict)) if isinstance(m.get("badges"), list) else ()
            emotes = tuple(_text(_dict(e).get("name"), 100) for e in m.get("emotes") or ()
                           if isinstance(e, dict)) if isinstance(m.get("emotes"), list) else ()
            return self._line(
                "twitch", data, login=login.lower(), user=_text(m.get("displayName"), 100)
                or login, text=" ".join(text.split()), kind="action" if m.get("isMe") is True
                else "message", user_id=_text(m.get("userId"), 100),
                msg_id=_text(m.get("msgId"), 100), badges=badges, emotes=emotes,
                bits=_int(m.get("bits")), first=m.get("firstMessage") is True,
                moderator=role == 3, vip=role == 2, broadcaster=role == 4,
                subscriber=m.get("subscriber") is True) if text and login else None
        return self._generic_chat("twitch", data)

    def _generic_chat(self, source: str, data: Mapping[str, Any]) -> Event | None:
        """The shape Streamer.bot's newer platforms (Kick, Trovo) send: ``user`` and ``text``
        (or ``message``)."""
        user = _dict(data.get("user"))
        text = _text(data.get("text")) or _text(data.get("message"))
        login = _text(user.get("login"), 100) or _text(user.get("name"), 100) \
            or _text(data.get("username"), 100)
        if not text or not login:
            return None
        role = user.get("role")
        role_name = _TWITCH_ROLES.get(_int(role, 10)) if not isinstance(role, str) \
            else role.lower()
        return self._line(
            source, data, login=login.lower(), user=_text(user.get("name"), 100) or login,
            text=" ".join(text.split()), user_id=_text(user.get("id"), 100),
            msg_id=_text(data.get("messageId"), 100) or _text(data.get("id"), 100),
            moderator=role_name == "moderator", vip=role_name == "vip",
            broadcaster=role_name == "broadcaster",
            subscriber=user.get("subscribed") is True or user.get("subscriber") is True)

    def _youtube_chat(self, data: Mapping[str, Any]) -> Event | None:
        user = _dict(data.get("user"))
        text = _text(data.get("message"))
        user_id = _text(user.get("id"), 100)
        name = _text(user.get("name"), 100)
        if not text or not (user_id or name):
            return None
        member = user.get("isSponsor") is True
        return self._line(
            "youtube", data, login=user_id or name, user=name or user_id,
            text=" ".join(text.split()), user_id=user_id,
            msg_id=_text(data.get("eventId"), 200) or _text(data.get("id"), 200),
            badges=tuple(b for b, on in (("owner", user.get("isOwner") is True),
                                         ("moderator", user.get("isModerator") is True),
                                         ("member", member)) if on),
            moderator=user.get("isModerator") is True, subscriber=member,
            broadcaster=user.get("isOwner") is True)

    def _super_chat(self, data: Mapping[str, Any]) -> Event | None:
        user = _dict(data.get("user"))
        user_id = _text(user.get("id"), 100)
        return self._line(
            "youtube", data, login=user_id or _text(user.get("name"), 100),
            user=_text(user.get("name"), 100) or user_id,
            text=" ".join(_text(data.get("message")).split()), kind="superchat",
            user_id=user_id, msg_id=_text(data.get("eventId"), 200),
            amount=_text(data.get("amount"), 50), tier=_int(data.get("tier"), 100))

    def _new_sponsor(self, data: Mapping[str, Any]) -> Event | None:
        user = _dict(data.get("user"))
        user_id = _text(user.get("id"), 100)
        return self._line("youtube", data, login=user_id, user=_text(user.get("name"), 100)
                          or user_id, text="", kind="membership", user_id=user_id,
                          subscriber=True, amount=_text(data.get("levelName"), 100))

    def _redemption(self, data: Mapping[str, Any]) -> Event | None:
        reward = _dict(data.get("reward"))
        title = _text(reward.get("title"), 100)
        login = _text(data.get("user_login"), 100)
        if not title:
            return None
        return self._line(
            "twitch", data, login=login.lower(), user=_text(data.get("user_name"), 100)
            or login, text=" ".join(_text(data.get("user_input")).split()),
            kind="redemption", user_id=_text(data.get("user_id"), 100),
            msg_id=_text(data.get("id"), 100), reward=title)

    @staticmethod
    def _twitch_notice(kind: str) -> _Reader:
        def read(self: StreamerbotClient, data: Mapping[str, Any]) -> Event | None:
            user = _dict(data.get("user"))
            login = next((_text(v, 100) for v in (
                user.get("login"), data.get("username"), data.get("userName"),
                data.get("user_login"), data.get("from_broadcaster_user_login")) if
                _text(v, 100)), "")
            name = next((_text(v, 100) for v in (
                user.get("name"), data.get("displayName"), data.get("user_name"),
                data.get("from_broadcaster_user_name")) if _text(v, 100)), login)
            if not login:
                return None
            text = _text(data.get("message")) or _text(data.get("text"))
            # A cheer is a chat line with bits, as on Twitch's IRC; the rest are notices
            # with Twitch's msg-ids (sub, resub, subgift, raid), celebrated like theirs.
            return self._line("twitch", data, login=login.lower(), user=name,
                              text=" ".join(text.split()),
                              kind="message" if kind == "cheer" else kind,
                              bits=_int(data.get("bits")) if kind == "cheer" else 0,
                              msg_id=_text(data.get("msgId"), 100))
        return read

    @staticmethod
    def _deleted(source: str) -> _Reader:
        def read(self: StreamerbotClient, data: Mapping[str, Any]) -> Event | None:
            msg_id = _text(data.get("messageId"), 200) or _text(data.get("targetMessageId"),
                                                                200)
            if not msg_id:
                return None
            return ClearMessage(self.group, msg_id, "", {})
        return read

    @staticmethod
    def _banned(source: str) -> _Reader:
        def read(self: StreamerbotClient, data: Mapping[str, Any]) -> Event | None:
            user = _dict(data.get("user")) or _dict(data.get("bannedUser"))
            login = (_text(user.get("login"), 100) or _text(data.get("user_login"), 100)
                     or _text(data.get("targetUser"), 100)).lower()
            user_id = _text(user.get("id"), 100) or _text(data.get("user_id"), 100)
            if source == "youtube":
                login = user_id or login
            if not login and not user_id:
                return None
            return ClearChat(self.group, login or user_id,
                             {"target-user-id": user_id} if user_id else {})
        return read

    def _custom(self, data: Mapping[str, Any]) -> Event | None:
        """A ``General.Custom`` event: a Streamer.bot action's "WebSocket broadcast" (or
        C# ``CPH.WebsocketBroadcastJson``) of ``{"text", "user", "trigger", "source"}``."""
        body = _dict(data.get("data")) if isinstance(data.get("data"), dict) else data
        if isinstance(data.get("data"), str):
            try:
                body = _dict(json.loads(data["data"][:MAX_TEXT * 4]))
            except (ValueError, RecursionError):
                return None
        text = _text(body.get("text"))
        trigger = _text(body.get("trigger"), 60)
        if not text and not trigger:
            return None
        user = _text(body.get("user"), 100) or "streamer.bot"
        source = _text(body.get("source"), 30).lower() or "streamerbot"
        return self._line(source, data, login=user.lower(), user=user,
                          text=" ".join(text.split()), kind=_text(body.get("event"), 60)
                          or "custom", reward=_text(body.get("reward"), 100),
                          named=trigger)


def _looks_like_id(ref: str) -> bool:
    """A Streamer.bot action id is a GUID (8-4-4-4-12 hex digits)."""
    parts = ref.split("-")
    return [len(p) for p in parts] == [8, 4, 4, 4, 12] and all(
        c in "0123456789abcdefABCDEF" for p in parts for c in p)


#: (event source, event type) -> how its data becomes our event.
_READERS: Final[Mapping[tuple[str, str], _Reader]] = {
    ("Twitch", "ChatMessage"): StreamerbotClient._twitch_chat,
    ("Twitch", "RewardRedemption"): StreamerbotClient._redemption,
    ("Twitch", "ChatMessageDeleted"): StreamerbotClient._deleted("twitch"),
    ("Twitch", "UserBanned"): StreamerbotClient._banned("twitch"),
    ("Twitch", "UserTimedOut"): StreamerbotClient._banned("twitch"),
    ("Twitch", "Cheer"): StreamerbotClient._twitch_notice("cheer"),
    ("Twitch", "Sub"): StreamerbotClient._twitch_notice("sub"),
    ("Twitch", "ReSub"): StreamerbotClient._twitch_notice("resub"),
    ("Twitch", "GiftSub"): StreamerbotClient._twitch_notice("subgift"),
    ("Twitch", "Raid"): StreamerbotClient._twitch_notice("raid"),
    ("YouTube", "Message"): StreamerbotClient._youtube_chat,
    ("YouTube", "SuperChat"): StreamerbotClient._super_chat,
    ("YouTube", "NewSponsor"): StreamerbotClient._new_sponsor,
    ("YouTube", "MessageDeleted"): StreamerbotClient._deleted("youtube"),
    ("YouTube", "UserBanned"): StreamerbotClient._banned("youtube"),
    ("Kick", "ChatMessage"): lambda c, d: c._generic_chat("kick", d),
    ("Kick", "UserBanned"): StreamerbotClient._banned("kick"),
    ("Kick", "UserTimedOut"): StreamerbotClient._banned("kick"),
    ("Trovo", "ChatMessage"): lambda c, d: c._generic_chat("trovo", d),
    ("General", "Custom"): StreamerbotClient._custom,
}
