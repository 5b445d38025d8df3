"""Triggers, chat commands and reasons through the real chat adapter: the Twitch-dialect test
server (redemptions, bits, subs, raids, badges) and ngircd, on loopback."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Iterable
from dataclasses import replace
from typing import Any

from chatpeers import Ngircd, ngircd  # noqa: F401 - the module-scoped fixture
from fixtures.doubles import KeywordAnalyser, ListOutput
from test_chat_servers import FAST, _say, reading, sic

from adapters.chat import ChatSettings
from streamer.animation import AnimationConfig
from streamer.bench.chat_server import (
    PAUSE,
    ReplayServer,
    chat,
    cheer,
    raid,
    redemption,
    usernotice,
)
from streamer.chat.policy import PolicyConfig, Rates
from streamer.contract.frame import Frame
from streamer.engine import Engine
from streamer.triggers import parse_triggers

TRIGGERS = parse_triggers([
    {"name": "glow", "reward": "7a1c-reward", "emotion": "happiness", "strength": 0.9,
     "hold": 2, "vts_hotkey": "Glow", "cooldown": 1},
    {"name": "cheer", "bits": 100, "emotion": "surprise", "cooldown": 1},
    {"name": "subs", "event": ["sub", "resub", "gift"], "emotion": "happiness", "cooldown": 1},
    {"name": "raid", "event": "raid", "emotion": "surprise", "strength": 1.0, "cooldown": 1},
    {"name": "vip-wave", "command": "!wave", "role": "vip", "vts_hotkey": "Wave",
     "cooldown": 60, "user_cooldown": 120},
])


class TimedOutput(ListOutput):
    """A ListOutput that notes the loop time each frame went out."""

    def __init__(self) -> None:
        super().__init__()
        self.sent_at: list[float] = []

    def send_frame(self, frame: Frame) -> None:
        super().send_frame(frame)
        self.sent_at.append(asyncio.get_running_loop().time())


@contextlib.asynccontextmanager
async def _live(script: Iterable[str], settings: ChatSettings = FAST, **engine: Any
                ) -> AsyncIterator[tuple[Engine, TimedOutput, ReplayServer]]:
    gate = asyncio.Event()
    lines = list(script)
    server = ReplayServer(lambda: lines, gate=gate)
    out = TimedOutput()
    eng = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(idle=False),
                 outputs=[out], **engine)
    async with server:
        run = asyncio.create_task(eng.run())
        try:
            async with reading(f"irc://127.0.0.1:{server.port}/#kanseitest",
                               settings=settings, control=eng) as (_, _, reports):
                await reports.wait_for("joined")
                await asyncio.sleep(0.1)  # a few frames before the script
                gate.set()
                yield eng, out, server
        finally:
            eng.stop()
            await run


async def _until(check: Any, timeout: float = 10.0) -> None:
    for _ in range(int(timeout / 0.02)):
        if check():
            return
        await asyncio.sleep(0.02)
    raise AssertionError("timed out")


async def test_a_redemption_fires_its_expression_within_100_ms_of_the_line() -> None:
    script = [redemption("alice", "7a1c-reward", "make me glow")]
    async with _live(script, triggers=TRIGGERS) as (_, out, server):
        await _until(lambda: out.triggers)
        await asyncio.sleep(0.1)
    [(written, _)] = [s for s in server.stamps if "custom-reward-id" in str(s[1])]
    shown = next(at for at, frame in zip(out.sent_at, out.frames, strict=True)
                 if frame.emotions["happiness"] > 0.0)
    print(f"redemption -> expression: {(shown - written) * 1000:.1f} ms")
    assert 0.0 <= shown - written <= 0.1, f"{(shown - written) * 1000:.1f} ms"
    assert [(t.name, t.fired, t.user) for t in out.triggers] == [("glow", True, "Alice")]
    assert [(a.kind, a.name) for a in out.actions] == [("vts_hotkey", "Glow")]
    [told] = out.dropped
    assert (told.reason, told.trigger, told.event.text) == ("trigger", "glow", "make me glow")
    assert out.events == [], "the trigger took the line: it was not read as well"


async def test_bits_subs_raids_and_roles_fire_their_triggers() -> None:
    script = [cheer("bob", 50, "Cheer50 small"), cheer("bob", 500, "Cheer500 big"),
              usernotice("sub", "carol"), f"{PAUSE} 1.1",
              usernotice("submysterygift", "dave"), f"{PAUSE} 1.1",
              raid("eve", 40), chat("vic", "!wave", badges="vip/1"),
              chat("pleb", "!wave"), chat("vic", "!wave", badges="vip/1")]
    async with _live(script, triggers=TRIGGERS) as (engine, out, _):
        await _until(lambda: len(out.triggers) >= 6)
        await asyncio.sleep(0.2)
        status = engine.control_status()
    assert [(t.name, t.fired, t.held) for t in out.triggers] == [
        ("cheer", True, None), ("subs", True, None), ("subs", True, None),
        ("raid", True, None), ("vip-wave", True, None), ("vip-wave", False, "cooldown")]
    assert [e.event.text for e in out.events] == ["Cheer small"], "50 bits: read as chat"
    # The plain viewer's !wave matched nothing (not a VIP) and the held one is a command
    # that names the trigger it matched.
    assert [(d.event.user, d.reason, d.trigger) for d in out.dropped
            if d.reason == "command"] == [("Pleb", "command", None),
                                          ("Vic", "command", "vip-wave")]
    assert {t["name"]: t["fired"] for t in status["triggers"]} == {
        "glow": 0, "cheer": 1, "subs": 2, "raid": 1, "vip-wave": 1}


async def test_dropped_lines_say_why_and_the_broadcaster_skips_the_user_rate() -> None:
    strict = replace(FAST, policy=PolicyConfig(rates=Rates(user=0.01, user_burst=1)))
    script = [chat("nightbot", "so happy"), chat("spam", "happy 1"), chat("spam", "happy 2"),
              chat("spam", "!uptime"),
              *(chat("streamer", f"happy {i}", badges="broadcaster/1") for i in range(3))]
    async with _live(script, settings=strict) as (engine, out, _):
        await _until(lambda: len(out.events) >= 4 and len(out.dropped) >= 3)
        status = engine.control_status()
    assert [(d.event.user, d.reason) for d in out.dropped] == [
        ("Nightbot", "bot"), ("Spam", "rate"), ("Spam", "command")]
    assert [e.event.text for e in out.events] == ["happy 1", "happy 0", "happy 1", "happy 2"]
    assert status["reasons"]["bot"] == 1 and status["reasons"]["rate"] == 1


async def test_moderators_steer_with_chat_commands_and_viewers_cannot() -> None:
    on = replace(FAST, control_commands=True)
    script = [chat("viewer", "!kansei pause"), chat("mod", "!kansei cap anger 0.4",
                                                    badges="moderator/1"),
              chat("streamer", "!kansei pause", badges="broadcaster/1"),
              chat("viewer", "so happy")]
    async with _live(script, settings=on) as (engine, out, _):
        await _until(lambda: out.events)
    assert [(c.controls["paused"], c.controls["caps"]["anger"], c.source, c.user)
            for c in out.controls] == [(False, 0.4, "chat", "mod"), (True, 0.4, "chat",
                                                                      "streamer")]
    assert engine.controls.paused and out.events[0].reason == "paused"
    assert [d.reason for d in out.dropped] == ["command", "command", "command"]


async def test_a_command_trigger_on_a_plain_irc_server(ngircd: Ngircd) -> None:  # noqa: F811
    hug = parse_triggers(["!hug=happiness:0.8:3s"])
    out = ListOutput()
    engine = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(idle=False),
                    outputs=[out], triggers=hug)
    run = asyncio.create_task(engine.run())
    try:
        async with reading(ngircd.url("#triggers"), control=engine) as (_, _, reports):
            await reports.wait_for("joined")
            async with sic(ngircd, "hugger", "#triggers") as hugger:
                await _say(hugger, "#triggers", "!hug everyone")
                await _until(lambda: out.triggers)
                await asyncio.sleep(0.3)
    finally:
        engine.stop()
        await run
    assert [(t.name, t.fired, t.source) for t in out.triggers] == [("hug", True, "irc")]
    assert max(f.emotions["happiness"] for f in out.frames) > 0.7
