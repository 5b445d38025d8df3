"""The Streamer.bot client core, sans I/O: the login as the docs define it, a recorded session
(our client against the test peer, which npm ``@streamerbot/client`` proves) replayed into
lines with their platforms, DoAction by name and id with "did you mean", and every bad
message a counted event, never an exception."""

from __future__ import annotations

import json
import random
import string
from pathlib import Path
from typing import Any

import pytest
from fixtures.streamerbot_peer import expected_auth

from streamer.chat import streamerbot as sb
from streamer.chat.events import ClearChat, ClearMessage

SESSION = Path(__file__).parent / "data" / "streamerbot_session.jsonl"
HELLO = {"request": "Hello", "info": {"name": "Streamer.bot", "version": "0.2.6"}}


def _client(password: str | None = None, timeout: float = 10.0) -> sb.StreamerbotClient:
    client = sb.StreamerbotClient(sb.Config(password, timeout), "streamerbot:h:1")
    client.opened(0.0)
    return client


def _sent(client: sb.StreamerbotClient) -> list[dict[str, Any]]:
    return [json.loads(m) for m in client.take_outgoing()]


def _ready(client: sb.StreamerbotClient, actions: list[dict[str, Any]] | None = None) -> None:
    client.receive(json.dumps(HELLO), 0.0)
    (listing,) = _sent(client)
    client.receive(json.dumps({"id": listing["id"], "status": "ok", "events": {}}), 0.0)
    sent = _sent(client)
    client.receive(json.dumps({"id": sent[0]["id"], "status": "ok", "events": {}}), 0.0)
    client.receive(json.dumps({"id": sent[1]["id"], "status": "ok",
                               "actions": actions or [], "count": 0}), 0.0)
    assert client.state is sb.State.READY


def test_the_auth_answer_is_the_documented_sha256_base64_scheme() -> None:
    rng = random.Random(7)
    for _ in range(20):
        password, salt, challenge = ("".join(rng.choices(string.printable, k=rng.randint(1, 40)))
                                     for _ in range(3))
        assert sb.auth_response(password, salt, challenge) == expected_auth(password, salt,
                                                                            challenge)


def test_the_recorded_session_replays_into_lines_of_each_platform() -> None:
    client = _client("pw")  # the recording's password; the answers in it say ok
    events: list[sb.Event] = []
    for line in SESSION.read_text(encoding="utf-8").splitlines():
        events += client.receive(line, 1.0)
        client.take_outgoing()
    assert isinstance(events[0], sb.Ready) and events[0].version == "0.2.6"
    assert events[0].authenticated is True
    assert isinstance(events[1], sb.Actions) and events[1].count == 2
    lines = [e for e in events if isinstance(e, sb.Line)]
    assert [(e.source, e.line.user, e.line.kind) for e in lines] == [
        ("twitch", "Aki", "message"), ("youtube", "Mika", "message"),
        ("youtube", "Rich", "superchat"), ("kick", "Kay", "message"),
        ("trovo", "Tro", "message"), ("twitch", "Bo", "redemption"),
        ("sammi", "SAMMI", "custom"), ("streamerbot", "Firebot", "custom")]
    assert lines[0].line.moderator and lines[0].line.msg_id == "t1"
    assert lines[1].line.subscriber and lines[4].line.vip
    assert (lines[2].line.amount, lines[2].line.tier) == ("$5.00", 2)
    assert (lines[5].line.reward, lines[5].line.text) == ("Hug me", "please")
    assert lines[6].named == "hug" and lines[7].line.text == "thanks for the raid!"
    clears = [e for e in events if isinstance(e, ClearChat | ClearMessage)]
    assert isinstance(clears[0], ClearMessage) and clears[0].msg_id == "t1"
    assert isinstance(clears[1], ClearChat) and clears[1].login == "aki"
    assert client.lines == 8


def test_login_sends_authenticate_then_subscribe_and_get_actions() -> None:
    client = _client("pw")
    client.receive(json.dumps({**HELLO, "authentication": {"salt": "s", "challenge": "c"}}),
                   0.0)
    (auth,) = _sent(client)
    assert auth == {"request": "Authenticate", "id": auth["id"],
                    "authentication": expected_auth("pw", "s", "c")}
    assert client.receive(json.dumps({"id": auth["id"], "status": "ok"}), 0.0) == []
    (listing,) = _sent(client)
    assert listing["request"] == "GetEvents"
    # An older instance without Kick: what it does not offer is not asked for.
    offered = {"Twitch": ["ChatMessage", "RewardRedemption", "Follow"],
               "YouTube": ["Message"], "General": ["Custom"]}
    client.receive(json.dumps({"id": listing["id"], "status": "ok", "events": offered}), 0.0)
    subscribe, actions = _sent(client)
    assert subscribe["request"] == "Subscribe" and actions["request"] == "GetActions"
    assert subscribe["events"] == {"Twitch": ["ChatMessage", "RewardRedemption"],
                                   "YouTube": ["Message"], "General": ["Custom"]}


def test_an_open_server_is_subscribed_to_at_once_and_a_refused_password_stops() -> None:
    client = _client()
    client.receive(json.dumps(HELLO), 0.0)
    (listing,) = _sent(client)
    # GetEvents refused: subscribe to everything we read.
    client.receive(json.dumps({"id": listing["id"], "status": "error", "error": "no"}), 0.0)
    subscribe, actions = _sent(client)
    assert (subscribe["request"], actions["request"]) == ("Subscribe", "GetActions")
    assert set(subscribe["events"]) == set(sb.EVENTS)
    refused = _client("wrong")
    refused.receive(json.dumps({**HELLO, "authentication": {"salt": "s", "challenge": "c"}}),
                    0.0)
    (auth,) = _sent(refused)
    (event,) = refused.receive(json.dumps({"id": auth["id"], "status": "error",
                                           "error": "Authentication failed"}), 0.0)
    assert isinstance(event, sb.Refused) and "KANSEI_STREAMERBOT_PASSWORD" in event.line
    assert refused.refused and refused.receive(json.dumps(HELLO), 1.0) == []
    refused.opened(2.0)
    assert refused.refused  # no retry loop: a refused password stays refused


def test_silence_and_unanswered_requests_time_out() -> None:
    client = _client(timeout=5.0)
    assert client.tick(4.9) == []
    assert client.tick(5.0) == [sb.TimedOut("Hello")]
    client.opened(10.0)
    client.receive(json.dumps(HELLO), 10.0)
    assert client.tick(14.9) == []
    assert client.tick(15.0) == [sb.TimedOut("GetEvents")]


def test_do_action_by_name_by_id_unknown_and_not_connected() -> None:
    client = _client()
    (early,) = client.do_action(sb.Action("Hug me"), 0.0)
    assert isinstance(early, sb.ActionFailed) and "not connected" in early.error
    _ready(client, [{"id": "6c2f1a0e-1b2c-4d5e-8f90-0a1b2c3d4e5f", "name": "Hug me"},
                    {"id": "9c6203fd-363f-4834-983e-b10423c568ea", "name": "Confetti"}])
    assert client.do_action(sb.Action("hug ME", "hug"), 1.0) == []
    assert client.do_action(sb.Action("9c6203fd-363f-4834-983e-b10423c568ea"), 1.0) == []
    by_name, by_id = _sent(client)
    assert by_name["action"] == {"name": "hug ME"} and by_name["args"] == {"kanseiTrigger": "hug"}
    assert by_id["action"] == {"id": "9c6203fd-363f-4834-983e-b10423c568ea"}
    (unknown,) = client.do_action(sb.Action("Confeti"), 1.0)
    assert isinstance(unknown, sb.UnknownAction)
    assert "did you mean 'Confetti'?" in unknown.line and client.take_outgoing() == []
    (failed,) = client.receive(json.dumps({"id": by_id["id"], "status": "error",
                                           "error": "Action not found"}), 1.0)
    assert failed == sb.ActionFailed("9c6203fd-363f-4834-983e-b10423c568ea",
                                     "Action not found")
    assert client.receive(json.dumps({"id": by_name["id"], "status": "ok"}), 1.0) == [
        sb.ActionDone("hug ME")]


BAD: list[str | bytes] = [
    "{not json", "[1, 2]", "42", '"text"', "null", "{}", '{"event": 3}',
    "[" * 100_000 + "]" * 100_000, b"\xff\xfe", '{"id": "nope", "status": "ok"}',
    '{"event": {"source": "Twitch", "type": "ChatMessage"}, "data": {"message": {}}}',
    '{"event": {"source": "Twitch", "type": "ChatMessage"}, "data": 7}',
    '{"event": {"source": "YouTube", "type": "Message"}, "data": {"user": []}}',
    '{"event": {"source": "General", "type": "Custom"}, "data": {"data": "{bad"}}',
    '{"event": {"source": "Nope", "type": "Nothing"}, "data": {}}',
]


@pytest.mark.parametrize("message", BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_bad_messages_are_events_never_exceptions(message: str | bytes) -> None:
    client = _client()
    _ready(client)
    events = client.receive(message, 1.0)
    assert all(isinstance(e, sb.BadMessage) for e in events)
    assert client.state is sb.State.READY


def test_what_waits_to_be_sent_and_answered_is_bounded() -> None:
    client = _client()
    _ready(client, [{"id": "x", "name": "A"}])
    for _ in range(sb.MAX_PENDING * 3):
        client.do_action(sb.Action("A"), 1.0)
    assert len(client.take_outgoing()) == sb.MAX_PENDING
    for _ in range(sb.MAX_PENDING * 3):
        client.do_action(sb.Action("A"), 1.0)
        client.take_outgoing()
    assert len(client._pending) <= sb.MAX_PENDING


def test_long_texts_are_cut() -> None:
    client = _client()
    _ready(client)
    (event,) = client.receive(json.dumps({
        "event": {"source": "Kick", "type": "ChatMessage"},
        "data": {"text": "a" * 100_000, "user": {"login": "k" * 1000}}}), 1.0)
    assert isinstance(event, sb.Line)
    assert len(event.line.text) == sb.MAX_TEXT and len(event.line.login) == 100


def test_cheers_subs_and_raids_read_as_twitchs_own() -> None:
    client = _client()
    _ready(client)

    def one(kind: str, data: dict[str, Any]) -> sb.Line:
        (event,) = client.receive(json.dumps({"event": {"source": "Twitch", "type": kind},
                                              "data": data}), 1.0)
        assert isinstance(event, sb.Line)
        return event

    cheer = one("Cheer", {"msgId": "c1", "username": "Bitty", "displayName": "Bitty",
                          "message": "cheer100 great stream", "bits": 100, "role": 1})
    assert (cheer.line.kind, cheer.line.bits, cheer.line.login) == ("message", 100, "bitty")
    sub = one("Sub", {"subTier": 1000, "message": "", "userId": "1", "userName": "newbie",
                      "displayName": "Newbie", "role": 1})
    assert (sub.line.kind, sub.line.user) == ("sub", "Newbie")
    raid = one("Raid", {"from_broadcaster_user_login": "friend",
                        "from_broadcaster_user_name": "Friend", "viewers": 12})
    assert (raid.line.kind, raid.line.login) == ("raid", "friend")
    (nobody,) = client.receive(json.dumps({"event": {"source": "Twitch", "type": "Sub"},
                                           "data": {"subTier": 1000}}), 1.0)
    assert isinstance(nobody, sb.BadMessage)
