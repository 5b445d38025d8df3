"""Matching lines against triggers: pure, the time a parameter.

:meth:`Matcher.match` takes a :class:`Line` (what a trigger may look at, read once from a
text event: :func:`line_of`) and the time ``t`` and returns a :class:`Decision` per trigger
it tried: triggers that match are tried by priority (highest first, then in file order); one
held back by its cooldown is reported and the next is tried; the first that is ready fires,
and the rest are not tried — one line fires at most one trigger.

The cooldowns are a bounded table: one time per trigger, and one per (trigger, viewer) for
triggers with a ``user_cooldown``, at most :data:`MAX_USERS` of those (expired ones are
forgotten first, then the oldest).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from streamer.triggers.spec import Trigger

__all__ = ["MAX_USERS", "NAMED_KEY", "Decision", "Line", "Matcher", "line_of"]

#: meta key of a text event that asks for a trigger by its name (a bot's ``POST /api/event``
#: ``{"trigger": "hug"}``, a Streamer.bot custom event): that trigger is tried whatever its
#: match keys say, with its cooldowns.
NAMED_KEY: Final = "named_trigger"
#: (trigger, viewer) cooldowns remembered at once.
MAX_USERS: Final = 10_000
#: A word: what is left between spaces and punctuation (one C-level scan of the line).
_WORD: Final = re.compile(r"[^\s.,!?;:\"'()\[\]{}<>*~]+")


@dataclass(frozen=True, slots=True)
class Line:
    """What triggers look at in one line."""

    text: str
    user: str = ""  # who, for the per-viewer cooldown (login, else the client)
    kind: str = "message"  # message, action, or a USERNOTICE msg-id
    bits: int = 0
    reward: str = ""
    roles: frozenset[str] = frozenset()
    emotes: tuple[str, ...] = ()
    #: the reward's title, where the platform says it (EventSub): a trigger's ``reward``
    #: matches the id or the title
    reward_title: str = ""
    #: a trigger asked for by name (:data:`NAMED_KEY`)
    named: str = ""


def _roles_of(meta: Mapping[str, Any]) -> frozenset[str]:
    roles = meta.get("roles")
    if isinstance(roles, list | tuple):
        return frozenset(r for r in roles if isinstance(r, str))
    return frozenset()


def line_of(text: str, client: str, meta: Mapping[str, Any]) -> Line:
    """The :class:`Line` of a text event (chat tags are in its ``meta``:
    :func:`streamer.chat.bridge.text_event`)."""
    login = meta.get("login")
    bits = meta.get("bits", 0)
    reward = meta.get("reward", "")
    title = meta.get("reward_title", "")
    kind = meta.get("kind", "message")
    emotes = meta.get("emotes", ())
    named = meta.get(NAMED_KEY, "")
    return Line(
        text=text,
        user=login if isinstance(login, str) and login else client,
        kind=kind if isinstance(kind, str) else "message",
        bits=bits if isinstance(bits, int) and not isinstance(bits, bool) else 0,
        reward=reward if isinstance(reward, str) else "",
        reward_title=title if isinstance(title, str) else "",
        roles=_roles_of(meta),
        emotes=tuple(e for e in emotes if isinstance(e, str))
        if isinstance(emotes, list | tuple) else (),
        named=named if isinstance(named, str) else "",
    )


@dataclass(frozen=True, slots=True)
class Decision:
    """A trigger that matched: it ``fired``, or was ``held`` (``cooldown`` or
    ``user_cooldown``); ``ready_in`` seconds until it may fire again."""

    trigger: Trigger
    fired: bool
    held: str | None = None
    ready_in: float = 0.0


class _Words:
    """A line's words, worked out only if a trigger asks (most lines match nothing)."""

    __slots__ = ("_first", "_line", "_words")

    def __init__(self, line: Line) -> None:
        self._line = line
        self._words: frozenset[str] | None = None
        self._first: str | None = None

    @property
    def first(self) -> str:
        if self._first is None:
            head = self._line.text.lstrip()[:100].split(maxsplit=1)
            self._first = head[0].casefold() if head else ""
        return self._first

    @property
    def words(self) -> frozenset[str]:
        if self._words is None:
            self._words = frozenset(_WORD.findall(self._line.text.casefold()))
        return self._words


def _matches(trigger: Trigger, line: Line, words: _Words) -> bool:
    m = trigger.match
    # Cheapest first: most triggers fail on a field of the line, not on its words.
    if m.reward is not None and m.reward != line.reward and m.reward != line.reward_title:
        return False
    if m.bits and line.bits < m.bits:
        return False
    if m.events and line.kind not in m.events:
        return False
    if m.roles and not (m.roles & line.roles):
        return False
    if m.command is not None and words.first != m.command:
        return False
    if m.word is not None and m.word not in words.words:
        return False
    if m.emote is not None and m.emote not in line.emotes \
            and m.emote.casefold() not in words.words:
        return False
    return m.regex is None or m.regex.search(line.text) is not None


class _Index:
    """Which triggers a line can match at all, from its most selective field: a trigger
    with a reward, a notice, a command, a word or an emote is only tried on lines that have
    it (one dict lookup per field, not one test per trigger); the others (bits, regular
    expressions, roles alone) are tried on every line."""

    def __init__(self, ordered: Sequence[Trigger]) -> None:
        self.reward: dict[str, list[int]] = {}
        self.kind: dict[str, list[int]] = {}
        self.command: dict[str, list[int]] = {}
        self.word: dict[str, list[int]] = {}
        self.bits: list[int] = []
        self.always: list[int] = []
        for rank, trigger in enumerate(ordered):
            m = trigger.match
            if m.reward is not None:
                self.reward.setdefault(m.reward, []).append(rank)
            elif m.events:
                for kind in m.events:
                    self.kind.setdefault(kind, []).append(rank)
            elif m.command is not None:
                self.command.setdefault(m.command, []).append(rank)
            elif m.word is not None:
                self.word.setdefault(m.word, []).append(rank)
            elif m.emote is not None:  # by its name, as a word or in the emotes tag
                self.word.setdefault(m.emote.casefold(), []).append(rank)
            elif m.bits:
                self.bits.append(rank)
            else:
                self.always.append(rank)
        self.words = frozenset(self.word)

    def candidates(self, line: Line, words: _Words) -> list[int]:
        out = list(self.always)
        if self.reward and line.reward:
            out += self.reward.get(line.reward, ())
        if self.reward and line.reward_title and line.reward_title != line.reward:
            out += self.reward.get(line.reward_title, ())
        if self.kind:
            out += self.kind.get(line.kind, ())
        if self.command:
            out += self.command.get(words.first, ())
        if line.bits and self.bits:
            out += self.bits
        if self.word:
            index = self.word
            for word in self.words.intersection(words.words):
                out += index[word]
            for emote in line.emotes:
                hit = index.get(emote.casefold())
                if hit is not None:
                    out += hit
        if len(out) > 1:
            out = sorted(set(out))
        return out


class Matcher:
    """The triggers, compiled once, and their cooldowns."""

    def __init__(self, triggers: Sequence[Trigger] = ()) -> None:
        self.triggers = tuple(sorted(triggers, key=lambda t: (-t.priority, t.index)))
        self._index = _Index(self.triggers)
        self._names = {t.name: rank for rank, t in enumerate(self.triggers)}
        self._last: dict[str, float] = {}
        self._users: dict[tuple[str, str], float] = {}
        self.fired: dict[str, int] = {t.name: 0 for t in self.triggers}
        self.held: dict[str, int] = {t.name: 0 for t in self.triggers}

    def replaced(self, triggers: Sequence[Trigger]) -> Matcher:
        """A matcher of ``triggers`` keeping the cooldowns and counts of those it shares
        (a hot reload must not re-arm every cooldown)."""
        new = Matcher(triggers)
        names = {t.name for t in new.triggers}
        new._last = {k: v for k, v in self._last.items() if k in names}
        new._users = {k: v for k, v in self._users.items() if k[0] in names}
        for name in names:
            new.fired[name] = self.fired.get(name, 0)
            new.held[name] = self.held.get(name, 0)
        return new

    def match(self, line: Line, t: float) -> list[Decision]:
        if not self.triggers:
            return []
        words = _Words(line)
        out: list[Decision] = []
        triggers = self.triggers
        if line.named:
            ranks = [self._names[line.named]] if line.named in self._names else []
        else:
            ranks = self._index.candidates(line, words)
        for rank in ranks:
            trigger = triggers[rank]
            if not line.named and not _matches(trigger, line, words):
                continue
            wait = self._last.get(trigger.name, -1e18) + trigger.cooldown - t
            if wait > 0.0:
                self.held[trigger.name] += 1
                out.append(Decision(trigger, False, "cooldown", wait))
                continue
            if trigger.user_cooldown is not None and line.user:
                user_wait = self._users.get((trigger.name, line.user), -1e18) \
                    + trigger.user_cooldown - t
                if user_wait > 0.0:
                    self.held[trigger.name] += 1
                    out.append(Decision(trigger, False, "user_cooldown", user_wait))
                    continue
                self._remember(trigger.name, line.user, t)
            self._last[trigger.name] = t
            self.fired[trigger.name] += 1
            out.append(Decision(trigger, True))
            break
        return out

    def _remember(self, name: str, user: str, t: float) -> None:
        users = self._users
        if len(users) >= MAX_USERS:
            longest = max((tr.user_cooldown or 0.0) for tr in self.triggers)
            self._users = users = {k: v for k, v in users.items() if t - v < longest}
            if len(users) >= MAX_USERS:
                self._users = users = dict(list(users.items())[MAX_USERS // 2:])
        users.pop((name, user), None)
        users[(name, user)] = t

    def ready_in(self, trigger: Trigger, t: float) -> float:
        return max(0.0, self._last.get(trigger.name, -1e18) + trigger.cooldown - t)

    def status(self, t: float) -> list[dict[str, Any]]:
        """The control page's ``triggers`` list (file order)."""
        return [{"name": tr.name, "cooldown": tr.cooldown,
                 "ready_in": round(self.ready_in(tr, t), 3),
                 "fired": self.fired.get(tr.name, 0), "held": self.held.get(tr.name, 0)}
                for tr in sorted(self.triggers, key=lambda tr: tr.index)]
