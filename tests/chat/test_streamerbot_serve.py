"""The Streamer.bot chat input against the test peer over loopback WebSockets: chat of every
platform with its own source, redemptions firing the trigger table, DoAction from a trigger,
faults (a refused password, malformed JSON, a 10 MB message, a close mid-login, silence)
logged once, bounded and reconnected, the password never logged."""

from __future__ import annotations

import asyncio
import logging
import os
import random
import socket
import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from fixtures.doubles import KeywordAnalyser, ListOutput
from fixtures.serve_process import ROOT
from fixtures.streamerbot_peer import StreamerbotPeer

from adapters._streamerbot import StreamerbotReader
from adapters.chat import ChatInput, ChatSettings
from streamer.animation import AnimationConfig
from streamer.chat import streamerbot as sb
from streamer.chat.policy import PolicyConfig, Rates
from streamer.chat.targets import parse_target
from streamer.chat.twitch import ChatLine
from streamer.contract.frame import TextEvent
from streamer.engine import Engine
from streamer.engine.analysis import InlineWorker
from streamer.errors import ConfigError
from streamer.triggers import parse_triggers

OPEN = PolicyConfig(rates=Rates(user=100.0, user_burst=100, channel=1e5, channel_burst=10**5,
                                total=1e5, total_burst=10**5))
PASSWORD = "s3cret-streamerbot-pass"


def _target(peer: StreamerbotPeer) -> str:
    return f"streamerbot://127.0.0.1:{peer.port}{peer.endpoint}"


async def _until(check: Any, timeout: float = 15.0) -> None:
    async def poll() -> None:
        while not check():
            await asyncio.sleep(0.02)
    await asyncio.wait_for(poll(), timeout)


@asynccontextmanager
async def reading(peer: StreamerbotPeer, control: Any = None, password: str | None = PASSWORD,
                  **changes: Any) -> AsyncIterator[tuple[ChatInput, list[TextEvent],
                                                         list[str]]]:
    events: list[TextEvent] = []
    reports: list[str] = []
    settings = replace(ChatSettings(policy=OPEN, backoff_base=0.05, backoff_cap=0.2,
                                    streamerbot_password=password), **changes)
    chat = ChatInput((parse_target(_target(peer), "--chat"),), settings, control,
                     report=reports.append, rng=random.Random(3))
    await chat.start(control.submit if control is not None else events.append)
    try:
        yield chat, events, reports
    finally:
        await chat.close()


def twitch_chat(msg_id: str, user: str, text: str, role: int = 1) -> dict[str, Any]:
    return {"message": {"msgId": msg_id, "userId": f"id-{user}", "username": user,
                        "displayName": user.title(), "role": role, "subscriber": role == 1,
                        "message": text, "badges": [{"name": "subscriber"}], "emotes": [],
                        "bits": 0, "firstMessage": False, "isMe": False}}


def youtube_chat(event_id: str, name: str, text: str, **roles: bool) -> dict[str, Any]:
    return {"eventId": event_id, "message": text, "user": {"id": f"UC{name}", "name": name,
                                                           **roles},
            "broadcast": {"id": "video1"}}


def platform_chat(msg_id: str, login: str, text: str, role: int = 1) -> dict[str, Any]:
    return {"messageId": msg_id, "text": text,
            "user": {"id": f"k-{login}", "login": login, "name": login.title(), "role": role,
                     "subscribed": False}}


def redemption(title: str, user: str = "bo", text: str = "") -> dict[str, Any]:
    return {"id": f"red-{title}", "user_id": "7", "user_login": user, "user_name": user.title(),
            "user_input": text, "status": "unfulfilled",
            "reward": {"id": "rw-1", "title": title, "cost": 100, "prompt": ""}}


async def test_chat_of_every_platform_arrives_with_its_source_user_and_role() -> None:
    async with StreamerbotPeer(password=PASSWORD, endpoint="/sb") as peer, \
            reading(peer) as (chat, events, reports):
        await peer.subscribed("Trovo", "ChatMessage")
        await peer.emit("Twitch", "ChatMessage", twitch_chat("t1", "aki", "so happy today",
                                                             role=3))
        await peer.emit("YouTube", "Message", youtube_chat("y1", "Mika", "what a great stream",
                                                           isSponsor=True))
        await peer.emit("Kick", "ChatMessage", platform_chat("k1", "kay", "this is fun"))
        await peer.emit("Trovo", "ChatMessage", platform_chat("tr1", "tro", "hello trovo",
                                                              role=4))
        await _until(lambda: len(events) >= 4)
    by_source = {e.source: e for e in events}
    assert set(by_source) == {"twitch", "youtube", "kick", "trovo"}
    twitch = by_source["twitch"]
    assert (twitch.text, twitch.user, twitch.meta["login"]) == ("so happy today", "Aki", "aki")
    assert "moderator" in twitch.meta["roles"] and twitch.meta["id"] == "t1"
    assert by_source["youtube"].user == "Mika"
    assert "subscriber" in by_source["youtube"].meta["roles"]
    assert by_source["kick"].meta["login"] == "kay"
    assert "broadcaster" in by_source["trovo"].meta["roles"]
    assert all(e.meta["chat"] == f"streamerbot:127.0.0.1:{peer.port}" for e in events)
    assert any("reading streamerbot://" in r and "with its password" in r for r in reports)
    assert chat.status(0.0)[0].state.value == "connected"


async def test_a_redemption_fires_the_trigger_and_a_trigger_runs_a_streamerbot_action() -> None:
    engine = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(idle=False),
                    worker=InlineWorker(), outputs=[out := ListOutput()])
    engine.set_triggers(parse_triggers([
        {"name": "hug", "reward": "Hug me", "emotion": "happiness", "streamerbot": "Confetti"},
        {"name": "wave", "command": "!wave", "streamerbot": "Confeti"},  # a typo
        {"name": "named", "command": "!never", "emotion": "surprise"},
    ]))
    run = asyncio.create_task(engine.run())
    try:
        async with StreamerbotPeer(password=PASSWORD) as peer, \
                reading(peer, control=engine) as (chat, _, reports):
            engine.actors.append(chat)
            await peer.subscribed("Twitch", "RewardRedemption")
            await peer.emit("Twitch", "RewardRedemption", redemption("Hug me"))
            await _until(lambda: peer.ran)
            await peer.emit("Twitch", "ChatMessage", twitch_chat("t2", "aki", "!wave"))
            await _until(lambda: any("Confeti" in r for r in reports))
            # A custom event (a Streamer.bot action's WebSocket broadcast) names a trigger.
            await peer.emit("General", "Custom", {"data": {"trigger": "named",
                                                           "user": "SAMMI"}})
            await _until(lambda: any(t.name == "named" and t.fired for t in out.triggers))
    finally:
        engine.stop()
        await run
    assert peer.ran == [("Confetti", {"kanseiTrigger": "hug"})]
    fired = [(t.name, t.source) for t in out.triggers if t.fired]
    assert ("hug", "twitch") in fired and ("named", "streamerbot") in fired
    assert any("has no action 'Confeti' (did you mean 'Confetti'?)" in r for r in reports)


async def test_a_refused_password_is_one_line_and_no_retry(caplog: Any) -> None:
    caplog.set_level(logging.DEBUG)
    async with StreamerbotPeer(password="the real one") as peer, \
            reading(peer, password=PASSWORD) as (chat, _, reports):
        await _until(lambda: chat.bots[0].state == "stopped")
        await asyncio.sleep(0.5)
    assert peer.connections == 1
    refused = [r for r in reports if "refused the password" in r]
    assert len(refused) == 1 and "KANSEI_STREAMERBOT_PASSWORD" in refused[0]
    assert PASSWORD not in caplog.text and all(PASSWORD not in r for r in reports)
    assert PASSWORD not in repr(chat.settings) and PASSWORD not in repr(chat.bots[0])


async def test_a_password_asked_for_but_not_given_says_where_to_put_it() -> None:
    async with StreamerbotPeer(password="x") as peer, \
            reading(peer, password=None) as (chat, _, reports):
        await _until(lambda: chat.bots[0].state == "stopped")
    assert peer.requests == []
    assert any("asks for a password" in r and "streamerbot-password" in r for r in reports)


async def test_malformed_json_is_dropped_with_a_rate_limited_line(caplog: Any) -> None:
    caplog.set_level(logging.WARNING)
    async with StreamerbotPeer(fault="malformed") as peer, \
            reading(peer, password=None) as (chat, events, _):
        await peer.subscribed("Twitch", "ChatMessage")
        for i in range(20):
            await peer.emit("Twitch", "ChatMessage", twitch_chat(f"m{i}", "aki", f"hi {i}"))
        await _until(lambda: len(events) == 20)
    assert chat.bots[0].connections == 1
    dropped = [r for r in caplog.records if "dropped messages from Streamer.bot" in r.message]
    assert 1 <= len(dropped) <= 3  # 3+ malformed messages, 3 lines at most


async def test_a_10_mb_message_is_refused_and_the_connection_made_again() -> None:
    async with StreamerbotPeer(fault="huge") as peer, \
            reading(peer, password=None) as (chat, events, reports):
        await _until(lambda: peer.connections >= 2)
        peer.fault = ""
        await _until(lambda: chat.bots[0].state == "connected")
        await peer.subscribed("Twitch", "ChatMessage")
        await peer.emit("Twitch", "ChatMessage", twitch_chat("a", "aki", "still here"))
        await _until(lambda: len(events) == 1)
    assert any("over 2,097,152 bytes" in r and "retrying" in r for r in reports)


async def _recovers_from(fault: str) -> None:
    async with StreamerbotPeer(password=PASSWORD, fault=fault) as peer:
        got: list[ChatLine] = []
        reports: list[str] = []
        reader = StreamerbotReader(
            "sb", peer.url, sb.Config(PASSWORD, timeout=0.3), "g",
            lambda line, source, named: got.append(line), lambda e: None, reports.append,
            rng=random.Random(1), backoff_base=0.05, backoff_cap=0.2)
        task = asyncio.create_task(reader.run())
        await _until(lambda: peer.connections >= 3)
        peer.fault = ""
        await _until(lambda: reader.state == "connected")
        await peer.subscribed("Twitch", "ChatMessage")
        await peer.emit("Twitch", "ChatMessage", twitch_chat("z", "aki", "back again"))
        await _until(lambda: got)
        reader.close()
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
    assert sum("retrying" in r for r in reports) == 1, reports  # then rate-limited
    assert reader.connections >= 3 and got[0].text == "back again"
    if fault == "silent":
        assert "no answer to Hello in 0.3 s" in reports[0]


@pytest.mark.parametrize("fault", ["close_mid_auth", "silent"])
async def test_a_close_mid_login_and_silence_back_off_and_reconnect(fault: str) -> None:
    await _recovers_from(fault)


async def test_the_frame_clock_keeps_ticking_under_a_flood_of_events() -> None:
    engine = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(idle=False),
                    worker=InlineWorker(), outputs=[out := ListOutput()])
    run = asyncio.create_task(engine.run())
    try:
        async with StreamerbotPeer() as peer, \
                reading(peer, control=engine, password=None) as (chat, _, _):
            await peer.subscribed("Twitch", "ChatMessage")
            for i in range(2000):
                await peer.emit("Twitch", "ChatMessage",
                                twitch_chat(f"f{i}", f"u{i % 50}", f"so happy {i}"))
                if i % 16 == 0:
                    # The peer shares the test's event loop: it must not hold the frame
                    # clock itself (a real Streamer.bot is another process).
                    await asyncio.sleep(0)
            bot = chat.bots[0]
            # Every message of the flood is read: handled, or dropped unparsed and counted by
            # the inbound budget (500 a second, and 0.1 s of handling a second, so how many
            # are handled depends on the machine's speed, not only on the count).
            await _until(lambda: bot.core.lines + bot.inbound.dropped >= 2000, 30.0)
            await asyncio.sleep(0.3)
            taken, dropped = chat.connections[0].lines, bot.inbound.dropped
    finally:
        engine.stop()
        await run
    assert taken == bot.core.lines and taken + dropped == 2000 and taken > 0, (
        taken, dropped)
    gaps = [b.t - a.t for a, b in zip(out.frames, out.frames[1:], strict=False)]
    assert len(out.frames) > 20 and max(gaps) < 0.25, "the frame clock kept ticking"


def test_the_password_comes_from_the_environment_or_the_secret_file(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from adapters.chat import _streamerbot_password

    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(tmp_path))
    monkeypatch.delenv("KANSEI_STREAMERBOT_PASSWORD", raising=False)
    assert _streamerbot_password() is None
    from streamer.userconfig import secret_path

    path = secret_path("streamerbot-password")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("from-file\n", encoding="utf-8")
    assert _streamerbot_password() == "from-file"
    monkeypatch.setenv("KANSEI_STREAMERBOT_PASSWORD", "from-env")
    assert _streamerbot_password() == "from-env"


@pytest.mark.parametrize("bad", ["streamerbot://", "streamerbot://host:99999",
                                 "streamerbot://h/a b", "streamerbot://u@h:1",
                                 "streamerbot://h:1/?x=1"])
def test_bad_streamerbot_targets_are_refused(bad: str) -> None:
    with pytest.raises(ConfigError, match="streamerbot://"):
        parse_target(bad, "--chat")


@pytest.mark.usefixtures("pipeline")  # the default model's space is cached
async def test_kansei_serve_reads_streamerbot_and_a_redemption_runs_its_action() -> None:
    """The done-when: a real ``kansei serve --chat streamerbot://...`` with a trigger table
    entry for a channel-point reward; the redemption fires it and its Streamer.bot action
    runs; the password is in no output."""
    async with StreamerbotPeer(password=PASSWORD) as peer:
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "streamer", "serve", "--ws", "127.0.0.1:0", "--chat",
            _target(peer), "--trigger", "reward:Hug me=happiness+streamerbot:Confetti",
            cwd=ROOT, stdin=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.PIPE,
            env={**os.environ, "PYTHONUNBUFFERED": "1",
                 "KANSEI_STREAMERBOT_PASSWORD": PASSWORD})
        assert proc.stderr is not None
        said: list[str] = []
        try:
            while not any("chat: reading streamerbot://" in line for line in said):
                line = (await asyncio.wait_for(proc.stderr.readline(), 120)).decode()
                assert line, f"serve exited: {said}"
                said.append(line)
            await peer.subscribed("Twitch", "RewardRedemption")
            await peer.emit("Twitch", "RewardRedemption", redemption("Hug me"))
            await _until(lambda: peer.ran, 30.0)
        finally:
            proc.terminate()
            rest = (await asyncio.wait_for(proc.stderr.read(), 30)).decode()
            await proc.wait()
    # The flag's trigger is named after its match; "reward:Hug me" has a space: trigger1.
    assert peer.ran == [("Confetti", {"kanseiTrigger": "trigger1"})]
    assert PASSWORD not in "".join(said) + rest


def test_a_streamerbot_on_another_computer_without_a_password_is_warned_of(
        caplog: Any, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from adapters.chat import SPEC
    from streamer.contract.registry import BuildContext

    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(tmp_path))
    monkeypatch.delenv("KANSEI_STREAMERBOT_PASSWORD", raising=False)
    values = {o.key: o.default for o in SPEC.section.options}
    for host, warned in (("192.168.1.20", True), ("127.0.0.1", False)):
        caplog.clear()
        values["channels"] = (parse_target(f"streamerbot://{host}:8080", "--chat"),)
        SPEC.build(values, BuildContext(control=None))
        assert ("is on another computer" in caplog.text) is warned, host


async def test_no_streamerbot_listening_is_one_line_with_the_fix_then_quiet(
        caplog: Any) -> None:
    caplog.set_level(logging.WARNING)
    with socket.socket() as sock:  # a port nobody listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    reports: list[str] = []
    reader = StreamerbotReader(
        "sb", f"ws://127.0.0.1:{port}/", sb.Config(None, timeout=1.0), "g",
        lambda line, source, named: None, lambda e: None, reports.append,
        rng=random.Random(2), backoff_base=0.01, backoff_cap=0.02)
    task = asyncio.create_task(reader.run())
    await _until(lambda: reader._backoff.failures >= 20)
    reader.close()
    task.cancel()
    await asyncio.gather(task, return_exceptions=True)
    assert len(reports) == 1
    assert "cannot reach Streamer.bot" in reports[0]
    assert "start its WebSocket server (Servers/Clients > WebSocket Server)" in reports[0]
    assert "failed again" not in caplog.text  # the next one logged is the 100th
