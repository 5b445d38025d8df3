"""The streamer's chat policy: which chat lines may move the face, and how much each counts.

Pure: :meth:`ChatPolicy.judge` takes a :class:`~streamer.chat.twitch.ChatLine` and the time
``now`` and returns a :class:`Verdict`. The rules, in the order they are tried (the first
that applies decides; its name is the verdict's ``reason`` and is counted):

============  =====================================================================
reason        the line is dropped when...
============  =====================================================================
``deny``      the sender is on the ``deny`` list
``allow``     an ``allow`` list is set and the sender is not on it
``bot``       the sender is a known bot (Nightbot, StreamElements, Streamlabs, Moobot,
              Fossabot, Wizebot) or on the ``bots`` list
``command``   the line starts with a command prefix (``!``), with ``ignore_commands``
``empty``     nothing is left to read (an empty USERNOTICE that is not celebrated)
``user rate`` the sender used up their own rate (default 1 line per 2 s, burst 2); never
              the broadcaster's own lines
``channel     the channel used up its rate (default 10 lines/s, burst 20): in a busy
rate``        channel the face reads a steady sample of it
============  =====================================================================

A line that passes is ``taken`` with a weight: the product of the factors for what the
sender is (subscriber, moderator, VIP, broadcaster, first message in the channel), plus
``bits_per_100`` for each 100 bits cheered, capped at ``max``. Weights decide how much a line
counts in the channel's mood (:mod:`streamer.animation.mood`); a line shown on its own is
shown as it is.

Sub, resub, gift and raid notices (and YouTube's Super Chats, Super Stickers and new
members) without a message of their own are *celebrated* (with ``celebrate``): they read
as ``celebrate_text``, so the face lights up when someone subscribes.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Final

from streamer import checks
from streamer.chat.twitch import ChatLine
from streamer.contract.ratelimit import RateConfig, TokenBucket
from streamer.errors import ConfigError

__all__ = ["KNOWN_BOTS", "REASONS", "SHOWN_AS", "ChatPolicy", "PolicyConfig", "Rates", "Verdict",
           "Weights"]

#: Chat bots whose lines never move the face (logins, lower case).
KNOWN_BOTS: Final[tuple[str, ...]] = ("nightbot", "streamelements", "streamlabs", "moobot",
                                      "fossabot", "wizebot")
#: Every reason a verdict can carry, "taken" first.
REASONS: Final[tuple[str, ...]] = ("taken", "deny", "allow", "bot", "command", "empty",
                                   "user rate", "channel rate", "total rate")
#: Each policy reason as the reason the engine tells (:data:`streamer.contract.controls.REASONS`).
SHOWN_AS: Final[Mapping[str, str]] = {
    "deny": "denied", "allow": "denied", "bot": "bot", "command": "command", "empty": "calm",
    "user rate": "rate", "channel rate": "rate", "total rate": "rate",
}
#: Users whose rate buckets are kept at once; beyond it the idle ones are forgotten.
_MAX_TRACKED_USERS: Final = 10_000
#: Largest chat rate (lines a second) or burst: far beyond any channel.
_MAX_RATE: Final = 100_000.0
#: Largest weight of a line (and ``max``).
_MAX_WEIGHT: Final = 1_000.0


def _check_numbers(obj: Any, section: str, high: float) -> None:
    # Tables come from TOML: refuse bools, strings and nan/inf up front.
    for f in dataclasses.fields(obj):
        checks.number(getattr(obj, f.name), f"{section}.{f.name}", low=0.0, high=high,
                      strict=True)


def _from_table(cls: Any, table: Mapping[str, Any], section: str) -> Any:
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(f"unknown key {section}.{unknown[0]}; known: {', '.join(sorted(known))}")
    return cls(**table)


@dataclass(frozen=True, slots=True)
class Rates:
    """Lines per second (and bursts) that may move the face: per user, per channel, and in
    all the channels read together (``total``: several busy channels at once)."""

    user: float = 0.5
    user_burst: int = 2
    channel: float = 10.0
    channel_burst: int = 20
    total: float = 20.0
    total_burst: int = 40

    def __post_init__(self) -> None:
        _check_numbers(self, "inputs.chat.rates", _MAX_RATE)
        if min(self.user, self.channel, self.total) <= 0 \
                or min(self.user_burst, self.channel_burst, self.total_burst) < 1:
            raise ConfigError("inputs.chat.rates: rates must be > 0 and bursts >= 1")
        for name in ("user_burst", "channel_burst", "total_burst"):
            if not isinstance(getattr(self, name), int):
                raise ConfigError(f"inputs.chat.rates.{name} must be a whole number")

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> Rates:
        return _from_table(cls, table, "inputs.chat.rates")  # type: ignore[no-any-return]


@dataclass(frozen=True, slots=True)
class Weights:
    """How much a line counts in the mood, by what its sender is."""

    subscriber: float = 1.5
    moderator: float = 1.5
    vip: float = 1.25
    broadcaster: float = 1.0
    first_message: float = 2.0
    bits_per_100: float = 0.5
    max: float = 4.0

    def __post_init__(self) -> None:
        _check_numbers(self, "inputs.chat.weights", _MAX_WEIGHT)

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> Weights:
        return _from_table(cls, table, "inputs.chat.weights")  # type: ignore[no-any-return]

    def of(self, line: ChatLine) -> float:
        """The weight of ``line``."""
        w = 1.0
        for applies, factor in ((line.subscriber, self.subscriber),
                                (line.moderator, self.moderator), (line.vip, self.vip),
                                (line.broadcaster, self.broadcaster),
                                (line.first, self.first_message)):
            if applies:
                w *= factor
        # A YouTube Super Chat's tier counts as 100 bits (tiers are YouTube's own steps).
        w += self.bits_per_100 * (line.bits / 100.0 + line.tier)
        return min(self.max, w)


#: Kinds celebrated by default: Twitch USERNOTICE msg-ids, then YouTube's paid and member
#: events (:mod:`streamer.chat.youtube`), then Twitch EventSub's own
#: (:mod:`streamer.chat.eventsub`; a hype train's progress and a redemption are not: a
#: trigger names the rewards that move the face).
CELEBRATED: Final = ("sub", "resub", "subgift", "submysterygift", "raid", "superchat",
                     "supersticker", "membership", "milestone", "giftmembership",
                     "follow", "hypetrain_begin", "hypetrain_end")


@dataclass(frozen=True, slots=True)
class PolicyConfig:
    ignore_commands: bool = True
    command_prefixes: tuple[str, ...] = ("!",)
    ignore_known_bots: bool = True
    bots: tuple[str, ...] = ()
    allow: tuple[str, ...] = ()
    deny: tuple[str, ...] = ()
    rates: Rates = field(default_factory=Rates)
    weights: Weights = field(default_factory=Weights)
    celebrate: tuple[str, ...] = CELEBRATED
    celebrate_text: str = "yay, thank you!"

    @property
    def all_bots(self) -> frozenset[str]:
        return frozenset((*(KNOWN_BOTS if self.ignore_known_bots else ()),
                          *(b.lower() for b in self.bots)))


@dataclass(frozen=True, slots=True)
class Verdict:
    """``taken`` lines move the face with ``text`` and ``weight``; others name ``reason``."""

    taken: bool
    reason: str
    text: str = ""
    weight: float = 1.0


def _names(line: ChatLine) -> tuple[str, str]:
    return line.login, line.user.lower()


Rule = Callable[["ChatPolicy", ChatLine, str], bool]


class ChatPolicy:
    def __init__(self, config: PolicyConfig | None = None) -> None:
        self.config = config or PolicyConfig()
        c = self.config
        self._bots = c.all_bots
        self._allow = frozenset(name.lower() for name in c.allow)
        self._deny = frozenset(name.lower() for name in c.deny)
        self._user_rate = RateConfig(c.rates.user, c.rates.user_burst)
        self._users: dict[str, TokenBucket] = {}
        self._channels: dict[str, TokenBucket] = {}
        self._total: TokenBucket | None = None
        self.counts: dict[str, int] = dict.fromkeys(REASONS, 0)

    # -- rules (see _RULES) -------------------------------------------------------------
    def _denied(self, line: ChatLine, text: str) -> bool:
        return any(name in self._deny for name in _names(line))

    def _not_allowed(self, line: ChatLine, text: str) -> bool:
        return bool(self._allow) and not any(name in self._allow for name in _names(line))

    def _bot(self, line: ChatLine, text: str) -> bool:
        return any(name in self._bots for name in _names(line))

    def _command(self, line: ChatLine, text: str) -> bool:
        return self.config.ignore_commands and text.lstrip().startswith(
            self.config.command_prefixes)

    def _empty(self, line: ChatLine, text: str) -> bool:
        return not text.strip()

    # -- judging ------------------------------------------------------------------------
    def text_of(self, line: ChatLine) -> str:
        """What the face reads of ``line``: its text, or the celebration of a notice."""
        if line.text.strip() or line.kind in ("message", "action"):
            return line.text
        return self.config.celebrate_text if line.kind in self.config.celebrate else ""

    def screen(self, line: ChatLine) -> str | None:
        """The reason ``line``'s sender may not move the face at all (``deny``, ``allow``,
        ``bot``; counted), else None: what is tried before triggers and commands."""
        text = self.text_of(line)
        for reason, rule in _RULES[:_SENDER_RULES]:
            if rule(self, line, text):
                return self._verdict(False, reason).reason
        return None

    def judge(self, line: ChatLine, now: float) -> Verdict:
        text = self.text_of(line)
        for reason, rule in _RULES:
            if rule(self, line, text):
                return self._verdict(False, reason)
        if not line.broadcaster and not self._user_bucket(line.login or line.user,
                                                          now).take(now):
            return self._verdict(False, "user rate")
        channel = self._channels.get(line.channel)
        if channel is None:
            rates = self.config.rates
            channel = self._channels[line.channel] = TokenBucket(
                RateConfig(rates.channel, rates.channel_burst), now)
        if not channel.take(now):
            return self._verdict(False, "channel rate")
        if self._total is None:
            rates = self.config.rates
            self._total = TokenBucket(RateConfig(rates.total, rates.total_burst), now)
        if not self._total.take(now):
            return self._verdict(False, "total rate")
        return self._verdict(True, "taken", text, self.config.weights.of(line))

    def _verdict(self, taken: bool, reason: str, text: str = "", weight: float = 1.0) -> Verdict:
        self.counts[reason] += 1
        return Verdict(taken, reason, text, weight)

    def _user_bucket(self, name: str, now: float) -> TokenBucket:
        bucket = self._users.get(name)
        if bucket is None:
            if len(self._users) >= _MAX_TRACKED_USERS:
                self._users = {k: b for k, b in self._users.items() if not b.full(now)}
                if len(self._users) >= _MAX_TRACKED_USERS:
                    # Every tracked user is mid-burst: forget the oldest half.
                    self._users = dict(list(self._users.items())[_MAX_TRACKED_USERS // 2:])
            bucket = self._users[name] = TokenBucket(self._user_rate, now)
        return bucket

    @property
    def tracked_users(self) -> int:
        return len(self._users)


#: The first rules are about the sender (:meth:`ChatPolicy.screen`).
_SENDER_RULES: Final = 3
#: The filters, in order (the rates come after them, so a dropped line spends no token).
_RULES: Final[tuple[tuple[str, Rule], ...]] = (
    ("deny", ChatPolicy._denied),
    ("allow", ChatPolicy._not_allowed),
    ("bot", ChatPolicy._bot),
    ("command", ChatPolicy._command),
    ("empty", ChatPolicy._empty),
)
