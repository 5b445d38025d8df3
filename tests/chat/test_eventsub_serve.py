"""``--events twitch:CHANNEL`` against the EventSub test peer over loopback: the device code
flow (one line, tokens kept owner-only, never logged), subscriptions, every kind of event
through the chat policy, a reconnect that loses nothing, duplicates, revocation, malformed
and 10 MB messages, keepalive silence, 500s and 401s."""

from __future__ import annotations

import asyncio
import json
import logging
import os
import random
import stat
from collections.abc import AsyncIterator, Iterator
from contextlib import asynccontextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from chatpeers import said_all, said_until
from fixtures.eventsub_peer import CLIENT_ID, EventSubPeer, running_peer, sample_event

from adapters._services import EVENTS_REFRESH_SECRET as REFRESH_SECRET
from adapters._services import EVENTS_TOKEN_SECRET as TOKEN_SECRET
from adapters.chat import ChatInput, ChatSettings
from streamer.chat import eventsub as es
from streamer.chat.policy import PolicyConfig, Rates
from streamer.chat.targets import parse_target
from streamer.contract.frame import TextEvent
from streamer.userconfig import read_secret, secret_path

OPEN = PolicyConfig(rates=Rates(user=100.0, user_burst=100, channel=1e5, channel_burst=10**5,
                                total=1e5, total_burst=10**5))
SESSION = Path(__file__).parent / "data" / "eventsub_session.json"


@pytest.fixture(autouse=True)
def config_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(tmp_path))
    return tmp_path


@pytest.fixture
def peer() -> Iterator[EventSubPeer]:
    with running_peer(keepalive=2, keepalive_every=0.5) as peer:
        yield peer


def _settings(peer: EventSubPeer, **changes: Any) -> ChatSettings:
    base = ChatSettings(policy=OPEN, backoff_base=0.05, backoff_cap=0.2,
                        events=(parse_target("twitch:streamer", "--events"),),
                        twitch_client_id=CLIENT_ID, eventsub_url=peer.ws_url,
                        twitch_api=peer.api, twitch_auth_url=peer.auth)
    return replace(base, **changes)


async def _until(check: Any, timeout: float = 15.0) -> None:
    async def poll() -> None:
        while not check():
            await asyncio.sleep(0.02)
    await asyncio.wait_for(poll(), timeout)


def _keep(peer: EventSubPeer, **grant: Any) -> tuple[str, str]:
    from streamer.userconfig import write_secret

    access, refresh = peer.grant(**grant)
    write_secret(TOKEN_SECRET, access)
    write_secret(REFRESH_SECRET, refresh)
    return access, refresh


@asynccontextmanager
async def reading(peer: EventSubPeer, **changes: Any) -> AsyncIterator[
        tuple[ChatInput, list[TextEvent], list[str]]]:
    events: list[TextEvent] = []
    reports: list[str] = []
    chat = ChatInput((), _settings(peer, **changes), None, report=reports.append,
                     rng=random.Random(5))
    await chat.start(events.append)
    try:
        yield chat, events, reports
    finally:
        await chat.close()


def _listening(chat: ChatInput) -> bool:
    return bool(chat.event_readers) and chat.event_readers[0].state == "listening"


async def test_device_code_flow_one_line_tokens_kept_and_never_logged(
        peer: EventSubPeer, config_dir: Path, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG)
    async with reading(peer) as (chat, events, reports):
        await _until(lambda: any("enter the code" in r for r in reports))
        codes = [r for r in reports if "enter the code" in r]
        assert len(codes) == 1
        code = next(iter(peer.devices.values())).user_code
        assert "https://www.twitch.tv/activate" in codes[0] and code in codes[0]
        await asyncio.sleep(1.5)  # authorization_pending, polled at the interval
        assert not _listening(chat)
        peer.approve()
        await _until(lambda: _listening(chat))
        assert sorted(peer.subscribed_types()) == sorted(s.type for s in es.SUBSCRIPTIONS)
        assert any("listening for 10 of 10 kinds of events (the token is streamer's)" in r
                   for r in reports)
        # with no trigger for it, a redemption reads as its text (none: not shown)
        peer.notify("channel.channel_points_custom_reward_redemption.add")
        peer.notify("channel.channel_points_custom_reward_redemption.add", {
            **_event("channel.channel_points_custom_reward_redemption.add"),
            "user_input": "a big hug please", "id": "red2"})
        await _until(lambda: events)
        await asyncio.sleep(0.2)
    assert len(events) == 1
    access, refresh = read_secret(TOKEN_SECRET), read_secret(REFRESH_SECRET)
    assert access in peer.tokens and refresh in peer.refresh_tokens
    if os.name == "posix":
        assert stat.S_IMODE(secret_path(TOKEN_SECRET).stat().st_mode) == 0o600
    said = "\n".join(reports) + "\n".join(r.getMessage() for r in caplog.records) \
        + repr(chat.event_readers) + repr(chat.settings)
    assert access and refresh and access not in said and refresh not in said
    event = events[0]
    assert event.source == "twitch" and event.user == "Viewer"
    assert event.text == "a big hug please" and event.meta["id"] == "red2"
    assert event.meta["kind"] == "redemption" and event.meta["reward_title"] == "Hug me"
    assert event.meta["reward"] == "rew-hug" and event.meta["chat"] == "twitch:#streamer"


async def test_each_kind_reads_as_the_irc_path_would(peer: EventSubPeer) -> None:
    _keep(peer)
    async with reading(peer) as (chat, events, _reports):
        await _until(lambda: _listening(chat))
        for kind in ("channel.cheer", "channel.follow", "channel.subscribe",
                     "channel.subscription.gift", "channel.subscription.message",
                     "channel.raid", "channel.hype_train.begin", "channel.hype_train.end"):
            peer.notify(kind)
        # a gifted sub's own channel.subscribe is not a second celebration of the gift
        peer.notify("channel.subscribe", {**_event("channel.subscribe"), "is_gift": True})
        await _until(lambda: len(events) >= 8)
        await asyncio.sleep(0.2)
    got = [(e.meta["kind"], e.text) for e in events]
    assert got == [("message", "Cheer great stream"), ("follow", "yay, thank you!"),
                   ("sub", "yay, thank you!"), ("submysterygift", "yay, thank you!"),
                   ("resub", "two years already!"), ("raid", "yay, thank you!"),
                   ("hypetrain_begin", "yay, thank you!"), ("hypetrain_end", "yay, thank you!")]
    assert events[0].meta["bits"] == 100
    assert events[3].meta["amount"] == "5"
    assert events[5].user == "Raider" and events[5].meta["amount"] == "120"


def _event(kind: str) -> dict[str, Any]:
    return sample_event(kind)


async def test_reconnect_loses_nothing_and_drops_duplicates(peer: EventSubPeer) -> None:
    _keep(peer)
    async with reading(peer) as (chat, events, _reports):
        await _until(lambda: _listening(chat))
        reader = chat.event_readers[0]
        peer.notify("channel.cheer", {**_event("channel.cheer"), "message": "one"})
        peer.reconnect()
        # sent while the client moves: the old socket still delivers
        peer.notify("channel.cheer", {**_event("channel.cheer"), "message": "two"})
        await _until(lambda: reader.core.state is es.State.LISTENING and len(events) >= 2
                     and all(s.old is None for s in peer.sessions.values()))
        peer.notify("channel.cheer", {**_event("channel.cheer"), "message": "three"},
                    duplicate=True)
        await _until(lambda: len(events) >= 3)
        await asyncio.sleep(0.3)
        assert [e.text for e in events] == ["one", "two", "three"]
        assert reader.core.duplicates == 1
        assert reader.sessions == 1  # moved, not made again
        assert 4004 not in peer.closes and 4001 not in peer.closes
        assert len(peer.subscriptions) == len(es.SUBSCRIPTIONS)


async def test_revocation_is_one_line(peer: EventSubPeer) -> None:
    _keep(peer)
    async with reading(peer) as (chat, _events, reports):
        await _until(lambda: _listening(chat))
        peer.revoke("channel.cheer")
        await _until(lambda: any("ended the channel.cheer" in r for r in reports))
    line = next(r for r in reports if "ended the channel.cheer" in r)
    assert "authorization_revoked" in line and "approve it again" in line


async def test_malformed_and_huge_messages_and_silence_never_crash(
        peer: EventSubPeer, caplog: pytest.LogCaptureFixture) -> None:
    _keep(peer)
    caplog.set_level(logging.WARNING, logger="adapters._eventsub")
    async with reading(peer) as (chat, events, reports):
        await _until(lambda: _listening(chat))
        reader = chat.event_readers[0]
        for _ in range(50):
            peer.send_raw("{not json")
        await _until(lambda: reader.core.malformed == 50)
        dropped = [r for r in caplog.records if "dropped messages" in r.getMessage()]
        assert len(dropped) == 1  # logged once, counted
        # 10 MB: that socket is dropped, the session made again, nothing else lost
        peer.send_raw(json.dumps({"metadata": {"message_type": "notification"},
                                  "payload": "x" * (10 * 1024 * 1024)}), wait=False)
        await _until(lambda: reader.sessions == 2 and _listening(chat))
        assert any("over 1024 KiB" in r for r in reports)
        peer.notify("channel.follow")
        await _until(lambda: events)
        # keepalive silence: dead after keepalive + grace, reconnected after the backoff
        peer.silence()
        await _until(lambda: any("no message for" in r for r in reports), timeout=10)
        peer.silence(False)
        await _until(lambda: reader.sessions == 3 and _listening(chat))


async def test_500s_are_retried_and_401_refreshes_the_token(peer: EventSubPeer) -> None:
    access, _ = _keep(peer)
    peer.oauth_failures = 2  # validate fails twice
    peer.helix_failures = 2  # the user lookup fails twice
    async with reading(peer) as (chat, _events, reports):
        await _until(lambda: _listening(chat))
        assert len(peer.subscriptions) == len(es.SUBSCRIPTIONS)
    assert any("http 500" in r for r in reports)
    # A token the API no longer takes (401): refreshed, and the new one kept.
    peer.expire(access)
    await asyncio.sleep(0.1)
    async with reading(peer) as (chat, _events, reports):
        await _until(lambda: _listening(chat))
    assert read_secret(TOKEN_SECRET) != access
    assert ("POST", "/oauth2/token") in peer.requests
    assert not any("enter the code" in r for r in reports)  # no new approval needed


async def test_a_401_from_helix_refreshes_the_token_and_goes_on(peer: EventSubPeer) -> None:
    access, _ = _keep(peer)
    peer.helix_unauthorized = 1  # the user lookup: the token expired meanwhile
    async with reading(peer) as (chat, _events, reports):
        await _until(lambda: _listening(chat))
    assert chat.event_readers[0].auth.refreshes == 1
    assert read_secret(TOKEN_SECRET) not in (None, access)
    assert not any("enter the code" in r for r in reports)


async def test_a_token_without_the_scopes_subscribes_to_what_it_may(
        peer: EventSubPeer) -> None:
    _keep(peer, login="viewer")  # not the broadcaster
    async with reading(peer) as (chat, _events, reports):
        # lacks nothing (all scopes), but is not the channel's: only raids are allowed
        await _until(lambda: _listening(chat))
    assert any("listening for 1 of 10" in r for r in reports)
    refused = next(r for r in reports if "not subscribed" in r)
    assert "channel-point rewards (403" in refused and "broadcaster's" in refused


def test_a_recorded_session_replays_to_the_same_lines() -> None:
    """A session as the peer sent it (welcome, keepalives, every kind, a duplicate, a
    reconnect, a revocation): the core reads it to the same lines without any socket."""
    recorded = json.loads(SESSION.read_text(encoding="utf-8"))
    core = es.EventSubSession(es.Config("streamer"))
    core.opened(1, 0.0)
    out: list[es.Event] = []
    for i, message in enumerate(recorded["messages"]):
        out += core.receive(1, json.dumps(message), float(i))
        if isinstance(out[-1] if out else None, es.Welcomed):
            core.subscribed(float(i))
    lines = [(e.type, e.line.kind, e.line.user, e.line.text, e.line.reward_title)
             for e in out if isinstance(e, es.Line)]
    assert [list(x) for x in lines] == recorded["lines"]
    assert core.duplicates == recorded["duplicates"]
    assert [type(e).__name__ for e in out if not isinstance(e, es.Line)] == \
        recorded["others"]


@pytest.mark.usefixtures("pipeline")
async def test_kansei_serve_events_approves_once_and_a_named_reward_fires_its_trigger(
        peer: EventSubPeer, config_dir: Path) -> None:
    """``kansei serve --events twitch:streamer`` as a real process: the device code line,
    the approval, then a redemption of the reward named in the trigger table fires it (a
    WebSocket ``trigger`` message, the face moved); a second start reuses the kept token."""
    import sys

    from fixtures.serve_process import ROOT, messages_until
    from websockets.asyncio.client import connect

    config = config_dir / "serve.toml"
    config.write_text(f"""\
[inputs.chat]
events = ["twitch:streamer"]
twitch_client_id = "{CLIENT_ID}"
eventsub_url = "{peer.ws_url}"
twitch_api = "{peer.api}"
twitch_auth_url = "{peer.auth}"

[[triggers]]
name = "hug"
reward = "Hug me"
emotion = "happiness"
strength = 0.9
hold = 2
""", encoding="utf-8")
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "KANSEI_CONFIG_DIR": str(config_dir)}
    seen: list[str] = []

    for start in range(2):
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "streamer", "serve", "--ws", "127.0.0.1:0", "--config",
            str(config), cwd=ROOT, stderr=asyncio.subprocess.PIPE, env=env)
        said: list[str] = []  # this start's lines
        try:
            url = (await said_until(proc, "listening:", said)).split()[2]
            if start == 0:
                code = await said_until(proc, "enter the code", said)
                assert code.startswith("kansei: events twitch:streamer: to let Kansei read")
                peer.approve()
            # the events' subscription and the model's load finish in either order
            await said_all(proc, ("listening for 10 of 10 kinds of events",
                                  "meaning model ready"), said)
            async with connect(url) as ws:
                await ws.recv()
                peer.notify("channel.channel_points_custom_reward_redemption.add",
                            {**_event("channel.channel_points_custom_reward_redemption.add"),
                             "id": f"red-{start}"})
                msgs = await messages_until(
                    ws, lambda got: any(m.get("type") == "trigger" for m in got))
            triggers = [m for m in msgs if m.get("type") == "trigger"]
            assert [(t["name"], t["fired"], t["source"]) for t in triggers] == [
                ("hug", True, "twitch")]
            frames = [m for m in msgs if m.get("type") == "frame"]
            assert max(f["emotions"]["happiness"] for f in frames) > 0.5
        finally:
            proc.terminate()
            await proc.wait()
            seen.extend(said)
    everything = "".join(seen)
    assert everything.count("enter the code") == 1  # approved once; the second kept it
    token = read_secret(TOKEN_SECRET)
    assert token and token not in everything
