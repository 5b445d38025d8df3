"""The Twitch dialect of IRC: what a chat line's tags say about it and its sender.

Twitch (and any server that speaks its dialect) tags each ``PRIVMSG``/``USERNOTICE`` with
``display-name``, ``user-id``, ``badges``, ``emotes``, ``bits``, ``first-msg``, ``mod``,
``subscriber`` and a message ``id`` (the one a later ``CLEARMSG`` names). :func:`chat_line`
reads them into a :class:`ChatLine`; on a plain IRC server the same function gives the nick
and the text with everything else empty.

Emotes: the ``emotes`` tag lists ranges of code points (``25:0-4,12-16/1902:6-10``: emote 25
at characters 0–4 and 12–16). :func:`emote_words` puts each emote's *name* there as a word of
its own — with Twitch's modifier suffixes (``_HF``, ``_SG``...) removed, since
``PogChamp_SG`` means what ``PogChamp`` means — so the text rules read it from their emote
lexicon. Ranges that do not fit the text or cut a word (a broken tag: Twitch emotes are always words
of their own) are ignored, never trusted. In a line with
bits, cheermotes (``Cheer100``, ``BibleThump50``) lose their amount: the name is the word.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Final

from streamer.chat.events import Message, Tags, UserNotice

__all__ = ["MODIFIER_SUFFIXES", "ChatLine", "chat_line", "emote_words", "parse_badges",
           "strip_cheermotes"]

#: Twitch's emote modifiers, appended to an emote's name (horizontal flip, sunglasses...).
MODIFIER_SUFFIXES: Final = ("_BW", "_HF", "_SG", "_SQ", "_TK")
#: A cheermote in a line with bits: a name and an amount (``Cheer100``, ``BibleThump50``).
_CHEERMOTE: Final = re.compile(r"^([A-Za-z]+)(\d+)$")
#: More bits than this in one line are read as this (a tag is not trusted with a huge int).
_MAX_BITS: Final = 1_000_000


@dataclass(frozen=True, slots=True)
class ChatLine:
    """One line of chat, whichever server it came from. ``user`` is the display name
    (``login`` when the server gives none); ``kind`` is ``message``, ``action`` (``/me``)
    or a USERNOTICE ``msg-id`` (``resub``, ``raid``...)."""

    channel: str
    login: str
    user: str
    text: str
    kind: str = "message"
    user_id: str = ""
    msg_id: str = ""
    badges: tuple[str, ...] = ()
    emotes: tuple[str, ...] = ()
    bits: int = 0
    first: bool = False
    moderator: bool = False
    subscriber: bool = False
    vip: bool = False
    broadcaster: bool = False
    #: a paid celebration's amount as the platform shows it (YouTube: "$5.00") and tier
    amount: str = ""
    tier: int = 0
    #: the channel-point reward redeemed with this line (``custom-reward-id``), else ""
    reward: str = ""
    #: that reward's title, where the platform says it (EventSub does; IRC does not)
    reward_title: str = ""

    @property
    def roles(self) -> tuple[str, ...]:
        """What the sender is: ``broadcaster``, ``moderator``, ``vip``, ``subscriber``."""
        return tuple(name for name, on in (
            ("broadcaster", self.broadcaster), ("moderator", self.moderator),
            ("vip", self.vip), ("subscriber", self.subscriber)) if on)


def parse_badges(value: str) -> tuple[str, ...]:
    """Badge names of a ``badges`` tag (``broadcaster/1,subscriber/12`` -> both names)."""
    return tuple(name for part in value.split(",") if (name := part.partition("/")[0]))


def _uint(text: str) -> int | None:
    # str.isdigit() is true for "²" too, which int() refuses.
    return int(text) if text.isascii() and text.isdigit() else None


def _emote_name(name: str) -> str:
    for suffix in MODIFIER_SUFFIXES:
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)]
    return name


def _ranges(value: str, text: str) -> list[tuple[int, int]]:
    spans: list[tuple[int, int]] = []
    for group in value.split("/"):
        _, sep, ranges = group.partition(":")
        if not sep:
            continue
        for item in ranges.split(","):
            first, _, last = item.partition("-")
            a, b = _uint(first), _uint(last)
            if a is not None and b is not None and a <= b < len(text) \
                    and (a == 0 or text[a - 1].isspace()) \
                    and (b + 1 == len(text) or text[b + 1].isspace()):
                spans.append((a, b + 1))
    spans.sort()
    # Overlapping ranges mean a broken tag: keep the first of each overlap.
    kept: list[tuple[int, int]] = []
    for span in spans:
        if not kept or span[0] >= kept[-1][1]:
            kept.append(span)
    return kept


def emote_words(text: str, emotes: str) -> tuple[str, tuple[str, ...]]:
    """``text`` with each emote range of the ``emotes`` tag replaced by the emote's name as
    a word of its own, and the names in order."""
    spans = _ranges(emotes, text) if emotes else []
    if not spans:
        return text, ()
    parts: list[str] = []
    names: list[str] = []
    at = 0
    for a, b in spans:
        name = _emote_name(text[a:b])
        names.append(name)
        parts.append(text[at:a])
        parts.append(f" {name} ")
        at = b
    parts.append(text[at:])
    return " ".join("".join(parts).split()), tuple(names)


def strip_cheermotes(text: str) -> str:
    """``text`` of a line with bits, each cheermote (``Cheer100``) read as its name."""
    return " ".join(_CHEERMOTE.sub(r"\1", word) for word in text.split())


def _flag(tags: Tags, key: str) -> bool:
    return tags.get(key, "0") == "1"


def _bits(tags: Mapping[str, str]) -> int:
    value = _uint(tags.get("bits", ""))
    return 0 if value is None else min(value, _MAX_BITS)


def chat_line(event: Message | UserNotice) -> ChatLine:
    """The :class:`ChatLine` of a channel message or a USERNOTICE."""
    tags = event.tags
    if isinstance(event, Message):
        login = event.nick.lower()
        kind = "action" if event.action else "message"
    else:
        login = tags.get("login", "").lower()
        kind = tags.get("msg-id", "usernotice") or "usernotice"
    text, emotes = emote_words(event.text, tags.get("emotes", ""))
    bits = _bits(tags)
    if bits:
        text = strip_cheermotes(text)
    badges = parse_badges(tags.get("badges", ""))
    return ChatLine(
        channel=event.channel,
        login=login,
        user=tags.get("display-name", "").strip() or login,
        text=text,
        kind=kind,
        user_id=tags.get("user-id", ""),
        msg_id=tags.get("id", ""),
        badges=badges,
        emotes=emotes,
        bits=bits,
        first=_flag(tags, "first-msg"),
        moderator=_flag(tags, "mod") or "moderator" in badges,
        subscriber=_flag(tags, "subscriber") or "subscriber" in badges or "founder" in badges,
        vip=_flag(tags, "vip") or "vip" in badges,
        broadcaster="broadcaster" in badges,
        reward=tags.get("custom-reward-id", "")[:100],
    )
