"""Issue 24's done-when, as a user runs it: one ``kansei serve --chat youtube:ID --events
twitch:CH --chat streamerbot://127.0.0.1:PORT`` reads the three test peers at once (YouTube
Data API, Twitch EventSub, Streamer.bot); a YouTube line and a Streamer.bot line move the
face with their platforms as sources, and a channel-point redemption named in the trigger
table fires it."""

from __future__ import annotations

import asyncio
import os
import sys
from collections.abc import Awaitable
from pathlib import Path
from typing import Any

import pytest
from chatpeers import said_all, said_until
from fixtures.eventsub_peer import CLIENT_ID, running_peer, sample_event
from fixtures.serve_process import ROOT, messages_until
from fixtures.streamerbot_peer import StreamerbotPeer
from fixtures.youtube_peer import KEY, message
from fixtures.youtube_peer import running_peer as running_youtube
from websockets.asyncio.client import connect

PASSWORD = "s3cret-streamerbot-pass"


def _streamerbot_chat(msg_id: str, user: str, text: str) -> dict[str, Any]:
    """A Twitch chat message as Streamer.bot forwards it (its ``Twitch.ChatMessage``)."""
    return {"message": {"msgId": msg_id, "userId": f"id-{user}", "username": user,
                        "displayName": user.title(), "role": 1, "subscriber": False,
                        "message": text, "badges": [], "emotes": [], "bits": 0,
                        "firstMessage": False, "isMe": False}}


@pytest.mark.usefixtures("pipeline")
async def test_one_serve_reads_youtube_eventsub_and_streamerbot_at_once(
        tmp_path: Path) -> None:
    config = tmp_path / "serve.toml"
    with running_peer(keepalive=10) as events, running_youtube() as youtube:
        async with StreamerbotPeer(password=PASSWORD) as bot:
            config.write_text(f"""\
[inputs.chat]
events = ["twitch:streamer"]
twitch_client_id = "{CLIENT_ID}"
eventsub_url = "{events.ws_url}"
twitch_api = "{events.api}"
twitch_auth_url = "{events.auth}"
youtube_api = "{youtube.url}"
youtube_interval = 1

[[triggers]]
name = "hug"
reward = "Hug me"
emotion = "happiness"
strength = 0.9
hold = 2
""", encoding="utf-8")
            env = {**os.environ, "PYTHONUNBUFFERED": "1",
                   "KANSEI_CONFIG_DIR": str(tmp_path / "config"),
                   "KANSEI_YOUTUBE_KEY": KEY, "KANSEI_STREAMERBOT_PASSWORD": PASSWORD}
            proc = await asyncio.create_subprocess_exec(
                sys.executable, "-m", "streamer", "serve", "--ws", "127.0.0.1:0",
                "--config", str(config), "--chat", "youtube:video1",
                "--chat", f"streamerbot://127.0.0.1:{bot.port}{bot.endpoint}",
                cwd=ROOT, stdin=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.PIPE,
                env=env)
            said: list[str] = []

            def until(text: str) -> Awaitable[str]:
                return said_until(proc, text, said)

            try:
                url = (await until("listening:")).split()[2]
                await until("enter the code")
                events.approve()
                # the events' subscription and the model's load finish in either order
                await said_all(proc, ("listening for 10 of 10 kinds of events",
                                      "meaning model ready"), said)
                await bot.subscribed("Twitch", "ChatMessage")
                async with connect(url) as ws:
                    await ws.recv()
                    youtube.chat += [message("y1", "so happy to see everyone here",
                                             author="UCmika", name="Mika")]
                    await bot.emit("Twitch", "ChatMessage",
                                   _streamerbot_chat("t1", "aki", "this is so much fun"))
                    events.notify("channel.channel_points_custom_reward_redemption.add",
                                  {**sample_event(
                                      "channel.channel_points_custom_reward_redemption.add"),
                                   "id": "red-all"})
                    msgs = await messages_until(ws, lambda got: {"youtube", "twitch"} <= {
                        m.get("source") for m in got if m.get("type") == "analysis"}, then=0.5)
            finally:
                proc.terminate()
                await proc.wait()
    text = "".join(said)
    assert "reading youtube:video1" in text and "chat: reading streamerbot://" in text
    analysed = {(m.get("source"), m.get("text")) for m in msgs
                if m.get("type") == "analysis" and m.get("id")}
    assert ("youtube", "so happy to see everyone here") in analysed, analysed
    assert ("twitch", "this is so much fun") in analysed, analysed  # through Streamer.bot
    triggers = [(m["name"], m["fired"], m["source"]) for m in msgs if m.get("type") == "trigger"]
    assert ("hug", True, "twitch") in triggers, triggers
    frames = [m for m in msgs if m.get("type") == "frame"]
    assert max(f["emotions"]["happiness"] for f in frames) > 0.5
    assert PASSWORD not in text and KEY not in text
