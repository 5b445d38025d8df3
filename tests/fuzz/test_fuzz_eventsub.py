"""Twitch EventSub in: the sans-I/O session fed any message on any socket in any order, and
the device code flow fed any status and any JSON.

The contract: nothing a server sends raises; the session's id table stays bounded, every
line it makes is a :class:`~streamer.chat.twitch.ChatLine` of bounded size, and a session
that is not closed always has a deadline; the auth flow always has a next step or has
stopped, and never polls faster than once a second.
"""

from __future__ import annotations

import json
import random
from typing import Any

import pytest
from fuzzkit import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from streamer.chat import eventsub as es
from streamer.chat import twitch_auth as ta

pytestmark = pytest.mark.fuzz

KEYS = ["metadata", "payload", "message_id", "message_type", "session", "id",
        "keepalive_timeout_seconds", "reconnect_url", "subscription", "type", "status",
        "event", "user_login", "user_name", "user_id", "reward", "title", "user_input",
        "bits", "message", "text", "tier", "total", "is_gift", "viewers", "level",
        "from_broadcaster_user_name", "cumulative_months", "is_anonymous"]
TYPES = ["session_welcome", "session_keepalive", "session_reconnect", "notification",
         "revocation", "", *[s.type for s in es.SUBSCRIPTIONS], "ws://x/", "wss://y/ws",
         "1000", "m1", "m2"]
_leaf = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20),
                  st.floats(allow_nan=True), st.text(max_size=30), st.sampled_from(TYPES))
_json = st.recursive(_leaf, lambda inner: st.one_of(
    st.lists(inner, max_size=5),
    st.dictionaries(st.sampled_from(KEYS), inner, max_size=8)), max_leaves=60)
_step = st.one_of(
    st.tuples(st.just("msg"), st.integers(1, 3), _json),
    st.tuples(st.just("raw"), st.integers(1, 3), st.binary(max_size=40)),
    st.tuples(st.just("open"), st.integers(1, 3), st.none()),
    st.tuples(st.just("lost"), st.integers(1, 3), st.none()),
    st.tuples(st.just("timer"), st.integers(0, 30), st.none()),
    st.tuples(st.just("subscribed"), st.just(0), st.none()))


@settings(max_examples=examples(0.5), deadline=None)
@given(st.lists(_step, max_size=30))
def test_any_message_on_any_socket(steps: list[tuple[str, int, Any]]) -> None:
    core = es.EventSubSession(es.Config("streamer", max_seen=5))
    core.opened(1, 0.0)
    now = 0.0
    for kind, n, data in steps:
        now += 0.5
        if kind == "msg":
            events = core.receive(n, json.dumps(data), now)
        elif kind == "raw":
            events = core.receive(n, data, now)
        elif kind == "open":
            core.opened(n, now)
            events = []
        elif kind == "lost":
            events = core.lost(n, "gone", now)
        elif kind == "timer":
            now += n
            events = core.timer(now)
        else:
            core.subscribed(now)
            events = []
        assert len(core._seen.ids) <= 5
        for event in events:
            if isinstance(event, es.Line):
                line = event.line
                assert len(line.text) <= 2000 and len(line.user) <= 100
                assert 0 <= line.bits <= 10_000_000 and 0 <= line.tier <= 3
        if core.state is not es.State.CLOSED:
            assert core.next_deadline is not None
        else:
            core.opened(1, now)  # the glue connects afresh after a Dead


_status = st.sampled_from([200, 200, 400, 401, 403, 404, 429, 500, 503])


@settings(max_examples=examples(0.5), deadline=None)
@given(st.lists(st.tuples(_status, _json, st.booleans()), max_size=25),
       st.sampled_from([(None, None), ("tok", None), ("tok", "ref"), (None, "ref")]))
def test_any_answer_to_the_auth_flow(answers: list[tuple[int, Any, bool]],
                                     kept: tuple[str | None, str | None]) -> None:
    auth = ta.TwitchAuth(ta.Config("cid", es.SCOPES), *kept, rng=random.Random(2))
    now = 0.0
    last_poll: float | None = None
    for status, body, fail in answers:
        if auth.stopped:
            assert auth.next_request(now + 1e9) is None
            break
        if auth.next_deadline is None:
            assert auth.ready  # a token that never expires: nothing to do
            break
        now = max(now, auth.next_deadline)
        request = auth.next_request(now)
        assert request is not None
        if auth.state is ta.State.POLL:
            assert last_poll is None or now - last_poll >= 1.0
            last_poll = now
        else:
            last_poll = None
        if fail:
            auth.failed("timeout", "x", now)
        else:
            auth.receive(status, body, now)
