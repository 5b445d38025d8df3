"""The Streamer.bot test peer speaks Streamer.bot's WebSocket protocol: npm
``@streamerbot/client`` (Streamer.bot's own client library, run by node from
tests/streamerbot_client, pinned by its package-lock.json) connects with a custom port,
endpoint and password, authenticates, subscribes, lists and runs actions and gets events
back in the documented shapes; a wrong password is refused as the library expects."""

from __future__ import annotations

import asyncio
import json
import shutil
from pathlib import Path
from typing import Any

import pytest
from fixtures.streamerbot_peer import StreamerbotPeer

CLIENT_DIR = Path(__file__).resolve().parent.parent / "streamerbot_client"
NODE = shutil.which("node") or "node"


async def _node(peer: StreamerbotPeer, password: str, scenario: str,
                events: tuple[tuple[str, str, Any], ...] = ()) -> dict[str, dict[str, Any]]:
    if not (CLIENT_DIR / "node_modules" / "@streamerbot" / "client").is_dir():
        pytest.fail("npm @streamerbot/client is not installed: run .ci/install "
                    "(npm ci --prefix tests/streamerbot_client)")
    proc = await asyncio.create_subprocess_exec(
        NODE, str(CLIENT_DIR / "client.mjs"), str(peer.port), peer.endpoint, password,
        scenario, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    steps: dict[str, dict[str, Any]] = {}
    seen: list[dict[str, Any]] = []

    async def read() -> None:
        assert proc.stdout is not None
        while line := await proc.stdout.readline():
            step = json.loads(line)
            name = step.pop("step")
            if name == "event":
                seen.append(step)
            steps[name] = step
            if name == "ready":
                for source, kind, data in events:
                    assert await peer.emit(source, kind, data) == 1

    await asyncio.wait_for(read(), 30)
    err = await proc.stderr.read()
    assert await proc.wait() == 0, err.decode()
    steps["events_seen"] = {"list": seen}
    return steps


async def test_npm_client_authenticates_subscribes_runs_actions_and_gets_events() -> None:
    async with StreamerbotPeer(password="correct horse", endpoint="/kansei") as peer:
        chat = {"message": {"msgId": "m1", "userId": "42", "username": "aki",
                            "displayName": "Aki", "role": 1, "subscriber": False,
                            "message": "hello from twitch", "badges": [], "emotes": []}}
        redemption = {"id": "r1", "user_id": "7", "user_login": "bo", "user_name": "Bo",
                      "user_input": "", "status": "unfulfilled",
                      "reward": {"id": "rw1", "title": "Hug me", "cost": 100, "prompt": ""}}
        steps = await _node(peer, "correct horse", "session",
                            (("Twitch", "ChatMessage", chat),
                             ("Twitch", "RewardRedemption", redemption)))
    assert steps["connected"] == {"name": "Streamer.bot", "version": "0.2.6",
                                  "authenticated": True}
    assert steps["actions"] == {"count": 2, "names": ["Hug me", "Confetti"]}
    assert steps["doActionByName"]["status"] == "ok"
    assert steps["doActionById"]["status"] == "ok"
    assert steps["doActionUnknown"]["ok"] is False  # the peer's error, as the library sees it
    assert "Twitch" in steps["events"]["sources"]
    got = steps["events_seen"]["list"]
    assert [(e["source"], e["type"]) for e in got] == [("Twitch", "ChatMessage"),
                                                      ("Twitch", "RewardRedemption")]
    assert got[0]["data"] == chat and got[1]["data"]["reward"]["title"] == "Hug me"
    # What the library sent is what the protocol names, the password never in clear.
    requests = [r["request"] for r in peer.requests]
    assert requests[0] == "Authenticate" and "Subscribe" in requests
    assert all("correct horse" not in json.dumps(r) for r in peer.requests)
    subscribed = next(r for r in peer.requests if r["request"] == "Subscribe")
    assert set(subscribed["events"]["Twitch"]) >= {"ChatMessage", "RewardRedemption"}
    assert peer.ran == [("Hug me", {"from": "npm"}), ("Confetti", {})]


async def test_npm_client_without_a_password_on_an_open_server() -> None:
    async with StreamerbotPeer() as peer:
        steps = await _node(peer, "-", "session",
                            (("Twitch", "ChatMessage", {"message": {"message": "a",
                                                                    "username": "x"}}),
                             ("Twitch", "RewardRedemption", {"reward": {"title": "T"}})))
    assert steps["connected"]["authenticated"] is False
    assert len(steps["events_seen"]["list"]) == 2
    assert "Authenticate" not in [r["request"] for r in peer.requests]


async def test_npm_client_is_refused_a_wrong_password() -> None:
    async with StreamerbotPeer(password="right") as peer:
        steps = await _node(peer, "wrong", "refused")
    assert "connected" not in steps
    assert steps["state"] == {"authenticated": False, "ready": False}
    assert [r["request"] for r in peer.requests] == ["Authenticate"]
    assert peer.ran == []
