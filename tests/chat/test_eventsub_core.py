"""The sans-I/O EventSub session and the device code flow: time is an argument, every
answer a value, nothing a server sends raises."""

from __future__ import annotations

import json
import random
from typing import Any

import pytest
from fixtures.eventsub_peer import sample_event

from streamer.chat import eventsub as es
from streamer.chat import twitch_auth as ta
from streamer.triggers.matcher import Line, Matcher, line_of
from streamer.triggers.spec import parse_triggers


def _msg(kind: str, payload: dict[str, Any] | None = None, msg_id: str = "") -> str:
    return json.dumps({"metadata": {"message_id": msg_id or f"id-{random.random()}",
                                    "message_type": kind}, "payload": payload or {}})


def _welcome(session: str = "s1", keepalive: Any = 10) -> str:
    return _msg("session_welcome", {"session": {"id": session, "status": "connected",
                                                "keepalive_timeout_seconds": keepalive}})


def _note(kind: str, msg_id: str = "", **event: Any) -> str:
    return _msg("notification", {"subscription": {"type": kind},
                                 "event": {**sample_event(kind), **event}}, msg_id)


def _listening(keepalive: int = 10) -> es.EventSubSession:
    core = es.EventSubSession(es.Config("streamer", max_seen=3))
    core.opened(1, 0.0)
    [welcomed] = core.receive(1, _welcome(keepalive=keepalive), 0.5)
    assert isinstance(welcomed, es.Welcomed) and welcomed.session.keepalive == keepalive
    core.subscribed(1.0)
    return core


def test_no_welcome_within_the_timeout_is_a_dead_link() -> None:
    core = es.EventSubSession(es.Config("streamer"))
    core.opened(1, 100.0)
    assert core.timer(109.9) == []
    [dead] = core.timer(110.0)
    assert isinstance(dead, es.Dead) and "welcome" in dead.why


def test_keepalive_silence_is_dead_and_any_message_resets_it() -> None:
    core = _listening(keepalive=10)
    assert core.next_deadline == pytest.approx(0.5 + 10 + 2)
    core.receive(1, _msg("session_keepalive"), 11.0)
    assert core.next_deadline == pytest.approx(23.0)
    assert core.timer(22.9) == []
    [dead] = core.timer(23.0)
    assert isinstance(dead, es.Dead) and "keepalive timeout 10" in dead.why
    assert core.state is es.State.CLOSED


def test_reconnect_keeps_the_old_socket_until_the_new_welcome() -> None:
    core = _listening()
    [move] = core.receive(1, _msg("session_reconnect", {"session": {
        "id": "s1", "status": "reconnecting", "reconnect_url": "wss://x.test/ws?r=1"}}), 2.0)
    assert move == es.MoveTo("wss://x.test/ws?r=1", 1)
    core.opened(2, 2.1)
    # the old socket still delivers while the new one has not said welcome
    [line] = core.receive(1, _note("channel.follow"), 2.2)
    assert isinstance(line, es.Line)
    [moved] = core.receive(2, _welcome(), 2.3)
    assert moved == es.Moved(2, 1) and core.conn == 2 and core.state is es.State.LISTENING
    assert core.receive(1, _note("channel.follow"), 2.4) == []  # the old one is gone
    assert isinstance(core.receive(2, _note("channel.follow"), 2.5)[0], es.Line)
    assert core.lost(1, "closed by us", 2.6) == []


def test_an_old_socket_closed_before_the_new_welcome_waits_for_it() -> None:
    core = _listening()
    core.receive(1, _msg("session_reconnect", {"session": {"reconnect_url": "ws://x/"}}), 2.0)
    core.opened(2, 2.1)
    assert core.lost(1, "4004", 2.2) == []
    assert isinstance(core.receive(2, _welcome(), 2.3)[0], es.Welcomed)


def test_a_reconnect_socket_that_fails_leaves_the_old_one_on() -> None:
    core = _listening()
    core.receive(1, _msg("session_reconnect", {"session": {"reconnect_url": "ws://x/"}}), 2.0)
    core.move_failed(2.1)
    assert core.state is es.State.LISTENING
    assert isinstance(core.receive(1, _note("channel.raid"), 2.2)[0], es.Line)
    bad = _msg("session_reconnect", {"session": {"reconnect_url": "http://elsewhere/"}})
    assert isinstance(core.receive(1, bad, 2.3)[0], es.Dropped)


def test_duplicates_are_dropped_by_a_bounded_table() -> None:
    core = _listening()
    for i in range(5):
        assert isinstance(core.receive(1, _note("channel.follow", f"m{i}"), 1.0)[0], es.Line)
    assert isinstance(core.receive(1, _note("channel.follow", "m4"), 1.0)[0], es.Dropped)
    assert len(core._seen.ids) == 3
    assert core.duplicates == 1
    # m0 was forgotten (bounded): read again
    assert isinstance(core.receive(1, _note("channel.follow", "m0"), 1.0)[0], es.Line)


@pytest.mark.parametrize("data", [
    "{not json", "[]", "null", "1e999999", '"text"', '{"metadata": 5}', b"\xff\xfe",
    '{"metadata": {"message_type": "notification"}, "payload": []}',
    '{"metadata": {"message_type": "notification"}, "payload": {"event": 5}}',
    '{"metadata": {"message_type": "session_welcome"}, "payload": {"session": 3}}',
    '{"metadata": {"message_type": "mystery"}}', "[" * 100_000,
])
def test_whatever_a_server_sends_is_dropped_never_raised(data: str | bytes) -> None:
    core = _listening()
    for event in core.receive(1, data, 2.0):
        assert isinstance(event, es.Dropped)
    assert core.state is es.State.LISTENING


def test_hostile_event_fields_are_bounded() -> None:
    core = _listening()
    [line] = core.receive(1, _note("channel.cheer", bits=10**30, message="x" * 10**6,
                                   user_name=["no"], user_login=None), 1.0)
    assert isinstance(line, es.Line)
    assert line.line.bits == 10_000_000 and len(line.line.text) <= 2000
    assert line.line.user == "someone"


def test_subscription_bodies_follow_the_reference() -> None:
    follow = next(s for s in es.SUBSCRIPTIONS if s.type == "channel.follow")
    assert follow.body("1337", "99", "sess") == {
        "type": "channel.follow", "version": "2",
        "condition": {"broadcaster_user_id": "1337", "moderator_user_id": "99"},
        "transport": {"method": "websocket", "session_id": "sess"}}
    raid = next(s for s in es.SUBSCRIPTIONS if s.type == "channel.raid")
    assert raid.body("1337", "99", "s")["condition"] == {"to_broadcaster_user_id": "1337"}
    assert "channel:read:redemptions" in es.SCOPES and "" not in es.SCOPES


def test_a_redemption_fires_the_trigger_named_by_its_title() -> None:
    from streamer.chat.bridge import text_event
    from streamer.chat.policy import Verdict

    line = es.event_line("channel.channel_points_custom_reward_redemption.add",
                         sample_event("channel.channel_points_custom_reward_redemption.add"),
                         "streamer")
    assert line is not None
    event = text_event(line, Verdict(True, "taken", ""), "twitch", "twitch:#streamer")
    seen = line_of(event.text, "c", event.meta)
    for key in ("Hug me", "rew-hug"):  # by its title, or by its id as on IRC
        matcher = Matcher(parse_triggers([{"name": "other", "reward": "Boop",
                                           "emotion": "anger"},
                                          {"name": "hug", "reward": key,
                                           "emotion": "happiness"}], "triggers"))
        assert [d.trigger.name for d in matcher.match(seen, 0.0)] == ["hug"]
    # IRC gives only the id: a title trigger does not match an IRC line by accident
    matcher = Matcher(parse_triggers([{"reward": "Hug me", "emotion": "anger"}], "t"))
    assert not matcher.match(Line("", reward="some-id"), 0.0)


# -- the device code flow -------------------------------------------------------------------
def _auth(access: str | None = None, refresh: str | None = None) -> ta.TwitchAuth:
    return ta.TwitchAuth(ta.Config("cid", ("bits:read", "channel:read:redemptions")),
                         access, refresh, random.Random(1))


def _approve(auth: ta.TwitchAuth, now: float = 0.0) -> list[ta.Event]:
    req = auth.next_request(now)
    assert req is not None and req.path == "device"
    return auth.receive(200, {"device_code": "dc", "user_code": "ABCD", "interval": 5,
                              "expires_in": 1800,
                              "verification_uri": "https://www.twitch.tv/activate"}, now)


def test_device_flow_pending_slow_down_then_tokens_then_validated() -> None:
    auth = _auth()
    [code] = _approve(auth)
    assert code == ta.Code("https://www.twitch.tv/activate", "ABCD", 1800.0)
    assert auth.next_request(4.9) is None
    poll = auth.next_request(5.0)
    assert poll is not None and dict(poll.form)["grant_type"] == ta.DEVICE_GRANT
    assert auth.receive(400, {"status": 400, "message": "authorization_pending"}, 5.0) == []
    assert auth.next_deadline == 10.0
    auth.next_request(10.0)
    assert auth.receive(400, {"message": "slow_down"}, 10.0) == []
    assert auth.next_deadline == 20.0  # 5 s slower
    auth.next_request(20.0)
    [tokens] = auth.receive(200, {"access_token": "tok-secret-1", "refresh_token": "RT"},
                            20.0)
    assert tokens == ta.Tokens("tok-secret-1", "RT") and "tok-secret" not in repr(tokens)
    validate = auth.next_request(20.0)
    assert validate is not None and validate.path == "validate"
    assert "tok-secret" not in repr(validate) and "tok-secret" not in repr(auth)
    [ready] = auth.receive(200, {"client_id": "cid", "login": "streamer", "user_id": "1",
                                 "scopes": ["bits:read", "channel:read:redemptions"],
                                 "expires_in": 14400}, 21.0)
    assert isinstance(ready, ta.Ready) and auth.ready
    assert auth.next_deadline == pytest.approx(21.0 + 14400 - ta.REFRESH_BEFORE)


def test_denied_stops_and_expired_asks_again() -> None:
    auth = _auth()
    _approve(auth)
    auth.next_request(5.0)
    [stopped] = auth.receive(400, {"message": "access_denied"}, 5.0)
    assert isinstance(stopped, ta.Stopped) and "denied" in stopped.line
    again = _auth()
    _approve(again)
    again.next_request(5.0)
    [failed] = again.receive(400, {"message": "expired_token"}, 5.0)
    assert isinstance(failed, ta.Failed) and again.state is ta.State.DEVICE


def test_a_bad_client_id_stops_with_the_fix() -> None:
    auth = _auth()
    auth.next_request(0.0)
    [stopped] = auth.receive(400, {"status": 400, "message": "invalid client"}, 0.0)
    assert isinstance(stopped, ta.Stopped) and "twitch_client_id" in stopped.line


def test_kept_tokens_refresh_on_401_and_when_due() -> None:
    auth = _auth("old", "r1")
    auth.next_request(0.0)
    assert auth.receive(401, {"status": 401, "message": "invalid access token"}, 0.0) == []
    refresh = auth.next_request(0.0)
    assert refresh is not None and dict(refresh.form) == {
        "client_id": "cid", "grant_type": "refresh_token", "refresh_token": "r1"}
    [tokens] = auth.receive(200, {"access_token": "new", "refresh_token": "r2"}, 0.0)
    assert tokens == ta.Tokens("new", "r2")
    auth.next_request(0.0)
    auth.receive(200, {"client_id": "cid", "scopes": list(auth.config.scopes),
                       "expires_in": 3600}, 0.0)
    auth.unauthorized(5.0)  # Helix said 401
    req = auth.next_request(5.0)
    assert req is not None and dict(req.form)["refresh_token"] == "r2"
    [failed] = auth.receive(400, {"message": "Invalid refresh token"}, 5.0)
    assert isinstance(failed, ta.Failed) and auth.state is ta.State.DEVICE


def test_missing_scopes_and_5xx() -> None:
    auth = _auth("tok")
    auth.next_request(0.0)
    [failed] = auth.receive(200, {"client_id": "cid", "scopes": ["bits:read"]}, 0.0)
    assert isinstance(failed, ta.Failed) and "channel:read:redemptions" in failed.why
    auth.next_request(0.0)
    [retry] = auth.receive(500, {"message": "boom"}, 0.0)
    assert isinstance(retry, ta.Retrying) and retry.first and retry.delay > 0
    [retry2] = auth.failed("timeout", "no answer", 1.0)
    assert isinstance(retry2, ta.Retrying) and retry2.first  # another kind
