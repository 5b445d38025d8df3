"""Streamer.bot in: the sans-I/O client fed any JSON (answers to its own requests, events of
any source and type, Hellos with or without a challenge), in any state, with time passing.

The contract: nothing a server sends raises; every event is one of the client's event types;
a line is a :class:`~streamer.chat.twitch.ChatLine` of bounded size; what waits to be sent
and answered stays bounded; a refused client stays refused.
"""

from __future__ import annotations

import json
from typing import Any

import pytest
from fuzzkit import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from streamer.chat import streamerbot as sb
from streamer.chat.events import ClearChat, ClearMessage

pytestmark = pytest.mark.fuzz

KEYS = ["request", "id", "status", "error", "info", "authentication", "salt", "challenge",
        "event", "source", "type", "data", "message", "user", "text", "username", "role",
        "displayName", "msgId", "reward", "title", "user_login", "actions", "name",
        "messageId", "trigger", "eventId", "isSponsor", "amount", "events", "version"]
WORDS = ["Hello", "ok", "error", "Twitch", "YouTube", "Kick", "Trovo", "General",
         "ChatMessage", "Message", "RewardRedemption", "Custom", "UserBanned", "SuperChat",
         "ChatMessageDeleted", "kansei:1", "kansei:2", "kansei:3", "kansei:4", ""]
_leaf = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20),
                  st.floats(allow_nan=True), st.text(max_size=30), st.sampled_from(WORDS))
_json = st.recursive(_leaf, lambda inner: st.one_of(
    st.lists(inner, max_size=6),
    st.dictionaries(st.sampled_from(KEYS), inner, max_size=8)), max_leaves=60)
_message = st.one_of(_json.map(json.dumps), st.text(max_size=40), st.binary(max_size=40))
EVENTS = (sb.Ready, sb.Line, sb.Actions, sb.UnknownAction, sb.ActionDone, sb.ActionFailed,
          sb.Refused, sb.TimedOut, sb.BadMessage, ClearChat, ClearMessage)


@settings(max_examples=examples(0.5), deadline=None)
@given(st.lists(st.tuples(_message, st.floats(0, 30), st.booleans()), max_size=30),
       st.sampled_from([None, "pw"]))
def test_any_message_in_any_state(steps: list[tuple[Any, float, bool]],
                                  password: str | None) -> None:
    client = sb.StreamerbotClient(sb.Config(password, timeout=5.0), "streamerbot:h:1")
    now = 0.0
    client.opened(now)
    for message, wait, act in steps:
        now += wait
        refused = client.refused
        events = client.receive(message, now) + client.tick(now)
        if act:
            events += client.do_action(sb.Action("A"), now)
        assert all(isinstance(e, EVENTS) for e in events)
        for event in events:
            if isinstance(event, sb.Line):
                assert len(event.line.text) <= sb.MAX_TEXT and len(event.line.user) <= 100
        assert len(client._pending) <= sb.MAX_PENDING
        assert len(client.take_outgoing()) <= sb.MAX_PENDING
        assert len(client.actions) <= sb.MAX_ACTIONS
        assert client.refused or not refused
