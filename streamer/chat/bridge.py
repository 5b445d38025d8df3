"""From chat to the engine: a taken :class:`~streamer.chat.twitch.ChatLine` becomes a
:class:`~streamer.contract.frame.TextEvent`, and a moderator's clear becomes a matcher for the
texts it takes back.

The event says who sent it (``user``: the display name) and carries in ``meta`` what a
viewer, a recording or a bot on the WebSocket may want: the channel, login, kind, Twitch ids,
badges, emotes, bits and weight, plus ``chat`` (the channel's name among all chat inputs)
and, when the channel's mood is on, ``mood`` (the same name: its mood group).
"""

from __future__ import annotations

from collections.abc import Callable
from types import MappingProxyType
from typing import Any, Final

from streamer.animation.mood import MOOD_KEY, WEIGHT_KEY
from streamer.chat.events import ClearChat, ClearMessage
from streamer.chat.policy import Verdict
from streamer.chat.twitch import ChatLine
from streamer.contract.frame import TextEvent
from streamer.triggers.matcher import NAMED_KEY

__all__ = ["CHAT_KEY", "clear_matcher", "text_event"]

#: meta key: which chat input and channel a text came from (:attr:`ChatTarget.group`).
CHAT_KEY: Final = "chat"


def text_event(line: ChatLine, verdict: Verdict, source: str, chat: str,
               mood: bool = True, named: str = "") -> TextEvent:
    meta: dict[str, Any] = {CHAT_KEY: chat, "channel": line.channel, "login": line.login,
                            "kind": line.kind, WEIGHT_KEY: round(verdict.weight, 3)}
    if mood:
        meta[MOOD_KEY] = chat
    optional: dict[str, Any] = {"id": line.msg_id, "user_id": line.user_id,
                                "badges": list(line.badges), "emotes": list(line.emotes),
                                "bits": line.bits, "first": line.first,
                                "roles": list(line.roles), "reward": line.reward,
                                "reward_title": line.reward_title,
                                "amount": line.amount, "tier": line.tier}
    meta.update({k: v for k, v in optional.items() if v})
    if named:
        meta[NAMED_KEY] = named
    return TextEvent(verdict.text, None, source, f"{line.channel}/{line.login or line.user}",
                     user=line.user, meta=MappingProxyType(meta))


def clear_matcher(clear: ClearChat | ClearMessage, chat: str) -> Callable[[TextEvent], bool]:
    """Which texts of chat input ``chat`` a CLEARMSG (one line) or CLEARCHAT (one user's
    lines, or all of them) takes back."""
    if isinstance(clear, ClearMessage):
        msg_id = clear.msg_id
        return lambda e: e.meta.get(CHAT_KEY) == chat and e.meta.get("id") == msg_id
    login, user_id = clear.login, clear.tags.get("target-user-id", "")
    if login is None:
        return lambda e: e.meta.get(CHAT_KEY) == chat

    def by_user(e: TextEvent) -> bool:
        return e.meta.get(CHAT_KEY) == chat and (
            e.meta.get("login") == login or bool(user_id and e.meta.get("user_id") == user_id))

    return by_user
