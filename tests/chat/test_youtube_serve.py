"""The YouTube chat input against the test peer over loopback HTTP: pages read once each,
celebrations and withdrawals through the chat policy, faults logged once and bounded, a
session as the API answers it replayed, the key never logged, the frame clock untouched."""

from __future__ import annotations

import asyncio
import json
import logging
import random
from collections import deque
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from fixtures.doubles import KeywordAnalyser, ListOutput
from fixtures.youtube_peer import KEY, YouTubePeer, message, running_peer

from adapters._youtube import YouTubeReader
from adapters.chat import ChatInput, ChatSettings
from streamer.animation import AnimationConfig
from streamer.chat import youtube as yt
from streamer.chat.events import ClearChat, ClearMessage
from streamer.chat.policy import PolicyConfig, Rates
from streamer.chat.targets import parse_target
from streamer.chat.twitch import ChatLine
from streamer.contract.frame import TextEvent
from streamer.engine import Engine
from streamer.engine.analysis import InlineWorker
from streamer.errors import ConfigError

SESSION = Path(__file__).parent / "data" / "youtube_session.jsonl"
OPEN = PolicyConfig(rates=Rates(user=100.0, user_burst=100, channel=1e5, channel_burst=10**5,
                                total=1e5, total_burst=10**5))


def _settings(peer: YouTubePeer, **changes: Any) -> ChatSettings:
    base = ChatSettings(policy=OPEN, backoff_base=0.05, backoff_cap=0.2,
                        youtube_api=peer.url, youtube_interval=0.05, youtube_key=KEY)
    return replace(base, **changes)


async def _until(check: Any, timeout: float = 15.0) -> None:
    async def poll() -> None:
        while not check():
            await asyncio.sleep(0.02)
    await asyncio.wait_for(poll(), timeout)


@asynccontextmanager
async def reading(peer: YouTubePeer, target: str = "youtube:video1", control: Any = None,
                  **changes: Any) -> AsyncIterator[tuple[ChatInput, list[TextEvent],
                                                         list[str]]]:
    events: list[TextEvent] = []
    reports: list[str] = []
    chat = ChatInput((parse_target(target, "--chat"),), _settings(peer, **changes), control,
                     report=reports.append, rng=random.Random(3))
    await chat.start(control.submit if control is not None else events.append)
    try:
        yield chat, events, reports
    finally:
        await chat.close()


async def test_messages_arrive_once_each_across_pages() -> None:
    with running_peer() as peer:
        peer.interval_ms = 50
        peer.chat = [message("old1", "before"), message("old2", "before too")]
        async with reading(peer) as (chat, events, reports):
            await _until(lambda: peer.polls() >= 2)
            peer.chat += [message(f"n{i}", f"hello there {i}", author=f"UC{i}")
                          for i in range(6)]
            peer.fault("duplicate")  # the last page served again
            peer.fault("duplicate")
            await _until(lambda: len(events) >= 6)
            await _until(lambda: peer.polls() >= 8)
        assert [e.meta["id"] for e in events] == [f"n{i}" for i in range(6)]
        assert events[0].text == "hello there 0"
        first = events[0]
        assert first.source == "youtube" and first.meta["chat"] == "youtube:video1"
        assert first.meta["login"] == "UC0" and first.user == "Viewer"
        assert any("reading youtube:video1" in line and "quota" in line for line in reports)
        tokens = [q.get("pageToken") for p, q in peer.requests if p.endswith("messages")]
        assert tokens[0] is None and all(t is not None for t in tokens[1:])
        assert chat.readers[0].core.history == 2


async def test_a_handle_finds_its_live_video() -> None:
    with running_peer() as peer:
        peer.interval_ms = 50
        async with reading(peer, "youtube:@streamer") as (chat, _events, reports):
            await _until(lambda: any("reading youtube:@streamer" in r for r in reports))
        methods = [p for p, _ in peer.requests]
        assert methods[:3] == ["/youtube/v3/channels", "/youtube/v3/search",
                               "/youtube/v3/videos"]
        assert chat.readers[0].core.quota_used >= 1 + 100 + 1


async def test_super_chats_celebrate_and_deletions_withdraw_within_the_delay() -> None:
    with running_peer() as peer:
        peer.interval_ms = 50
        async with reading(peer, delay=1.0) as (chat, events, _):
            await _until(lambda: peer.polls() >= 1)
            peer.chat += [
                message("bad", "something awful", author="UCtroll"),
                message("bad2", "more awful", author="UCtroll2"),
                message("sc", "", kind="superChatEvent", name="Rich", details={
                    "amountMicros": "5000000", "currency": "USD", "tier": 2,
                    "amountDisplayString": "$5.00", "userComment": ""}),
                message("ok", "what a lovely stream", author="UCnice")]
            await _until(lambda: chat.connections[0].lines >= 4)
            peer.chat += [
                message("del", "", kind="messageDeletedEvent", moderator=True,
                        details={"deletedMessageId": "bad"}),
                message("ban", "", kind="userBannedEvent", moderator=True, details={
                    "bannedUserDetails": {"channelId": "UCtroll2"}, "banType": "permanent"})]
            await _until(lambda: chat.connections[0].withdrawn >= 2)
            await _until(lambda: len(events) >= 2)
        ids = [e.meta["id"] for e in events]
        assert ids == ["sc", "ok"], "withdrawn lines never moved the face"
        sc = events[0]
        assert sc.text == "yay, thank you!" and sc.meta["kind"] == "superchat"
        assert sc.meta["amount"] == "$5.00" and sc.meta["tier"] == 2
        assert sc.meta["weight"] > events[1].meta["weight"]


class _Taken:
    def __init__(self) -> None:
        self.lines: list[ChatLine] = []
        self.clears: list[ClearChat | ClearMessage] = []


def _reader(peer: YouTubePeer, taken: _Taken, reports: list[str],
            **config: Any) -> YouTubeReader:
    cfg = yt.Config("video1", **{"min_interval": 0.02, "backoff_base": 0.02,
                                 "backoff_cap": 0.1, **config})
    return YouTubeReader("youtube:video1", cfg, peer.url, KEY, taken.lines.append,
                         taken.clears.append, reports.append, rng=random.Random(5),
                         timeout=0.3, max_answer=1024 * 1024)


async def test_faults_are_reported_once_bounded_and_nothing_read_is_lost(
        caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG)
    with running_peer() as peer:
        peer.interval_ms = 20
        taken, reports = _Taken(), []
        reader = _reader(peer, taken, reports)
        task = asyncio.create_task(reader.run())
        try:
            await _until(lambda: peer.polls() >= 1)
            peer.chat.append(message("a", "first"))
            await _until(lambda: len(taken.lines) == 1)
            for fault in (*[("status", 500)] * 6, ("timeout", 1.0), ("malformed",),
                          ("huge", 10 * 1024 * 1024), ("interval", 0)):
                peer.fault(*fault)
            peer.chat.append(message("b", "second"))
            await _until(lambda: len(taken.lines) == 2)
            peer.fault("error", 403, "quotaExceeded")
            peer.chat.append(message("c", "never read"))
            await asyncio.wait_for(task, 10.0)  # a stopped reader ends
        finally:
            task.cancel()
        polls = peer.polls()
        await asyncio.sleep(0.3)
        assert peer.polls() == polls, "no retry after a permanent error"
    assert [line.msg_id for line in taken.lines] == ["a", "b"]
    assert sum("http 500" in r for r in reports) == 1, reports  # once, not six times
    assert sum("timeout" in r for r in reports) == 1
    assert sum("too large" in r for r in reports) == 1
    assert sum("malformed" in r for r in reports) == 1
    (stop,) = [r for r in reports if "not reading it any more" in r]
    assert "quota is used up" in stop and "midnight Pacific" in stop
    assert reader.core.stopped
    everything = " ".join([*reports, *(r.getMessage() for r in caplog.records)])
    assert KEY not in everything, "the API key is never logged"


async def test_a_recorded_session_replays_with_its_super_chats() -> None:
    with running_peer() as peer:
        peer.script = deque(json.loads(line) for line in SESSION.read_text().splitlines())
        async with reading(peer) as (chat, events, reports):
            await _until(lambda: any("not reading it any more" in r for r in reports))
        await asyncio.sleep(0)
    by_id = {e.meta["id"]: e for e in events}
    assert list(by_id) == ["s1", "s2", "s3", "s4", "s5", "s7", "s8", "s9"]
    assert len(events) == len(by_id), "s2 came twice and moved the face once"
    assert by_id["s3"].text == "you are amazing, thank you"
    assert (by_id["s3"].meta["amount"], by_id["s3"].meta["tier"]) == ("$10.00", 3)
    assert by_id["s5"].meta["kind"] == "supersticker" and by_id["s5"].text == "yay, thank you!"
    assert by_id["s7"].meta["kind"] == "membership"
    assert by_id["s8"].text == "six months already!"
    assert "owner" in by_id["s9"].meta["badges"]
    assert chat.connections[0].withdrawn == 0  # s4 had already moved the face (no delay)
    assert sum("backendError" in r or "http 503" in r for r in reports) == 1
    assert any("live chat has ended" in r for r in reports)


async def test_a_flood_of_pages_leaves_the_frame_clock_ticking() -> None:
    with running_peer() as peer:
        peer.interval_ms = 20
        engine = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(idle=False),
                        worker=InlineWorker(), outputs=[out := ListOutput()])
        run = asyncio.create_task(engine.run())
        try:
            async with reading(peer, control=engine) as (chat, _, _):
                await _until(lambda: peer.polls() >= 1)
                for page in range(4):
                    peer.chat += [message(f"f{page}-{i}", f"so happy to be here {i}",
                                          author=f"UC{i}") for i in range(500)]
                peer.fault("huge", 10 * 1024 * 1024)
                await _until(lambda: chat.connections[0].lines >= 2000, 30.0)
                await asyncio.sleep(0.5)
        finally:
            engine.stop()
            await run
    gaps = [b.t - a.t for a, b in zip(out.frames, out.frames[1:], strict=False)]
    assert len(out.frames) > 30 and max(gaps) < 0.25, "the frame clock kept ticking"
    assert any(e.event.text.startswith("so happy") for e in out.events)


async def test_a_youtube_target_needs_a_key() -> None:
    with running_peer() as peer:
        chat = ChatInput((parse_target("youtube:video1", "--chat"),),
                         _settings(peer, youtube_key=None))
        with pytest.raises(ConfigError, match="KANSEI_YOUTUBE_KEY"):
            await chat.start(lambda e: None)
        await chat.close()


@pytest.mark.parametrize("bad", ["youtube:", "youtube:a b", "youtube:@", "youtube:x/../y"])
def test_bad_youtube_targets_are_refused(bad: str) -> None:
    with pytest.raises(ConfigError, match="youtube:VIDEO_ID"):
        parse_target(bad, "--chat")


async def test_the_key_comes_from_the_secret_file_or_the_environment(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from adapters._services import YOUTUBE_KEY_ENV as KEY_ENV
    from adapters.chat import SPEC
    from streamer.contract.registry import BuildContext

    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(tmp_path))
    monkeypatch.delenv(KEY_ENV, raising=False)
    values = SPEC.settings({"channels": SPEC.section.option("channels").check(
        ["youtube:video1"], "--chat")})
    with pytest.raises(ConfigError, match=r"youtube-key\.secret"):
        SPEC.build(values, BuildContext(control=None))
    (tmp_path / "youtube-key.secret").write_text(KEY + "\n")
    with running_peer() as peer:
        values = {**values, "youtube_api": peer.url, "youtube_interval": 1.0}
        chat = SPEC.build(values, BuildContext(control=None))
        assert isinstance(chat, ChatInput) and KEY not in repr(chat.settings)
        assert chat.settings.youtube_interval == 1.0
        reports: list[str] = []
        chat._report = reports.append
        await chat.start(lambda e: None)
        try:
            await _until(lambda: any("reading youtube:video1" in r for r in reports))
        finally:
            await chat.close()
        assert peer.requests[0][1]["key"] == KEY
        assert KEY not in SPEC.describe(chat)
        monkeypatch.setenv(KEY_ENV, "from-the-environment")
        assert SPEC.build(values, BuildContext(control=None)).settings.youtube_key == \
            "from-the-environment"
