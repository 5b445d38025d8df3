"""End to end: ``kansei serve --chat irc://...`` as a real process moves the face (WebSocket
frames) from a line a real IRC client (sic) posts to ngircd; the analysis message and the
recording say who said it. Plus the chat settings as flags and config file, and the Twitch
token: sent, never logged."""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import os
import signal
import ssl
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from chatpeers import Ngircd, make_certificate, ngircd, twitch_chat
from conftest import ROOT
from fixtures.serve_process import messages_until
from test_chat_servers import Reports, _say, sic
from websockets.asyncio.client import connect

from adapters.chat import SPEC, TOKEN_ENV, ChatInput
from adapters.registry import for_command
from streamer.bench.chat_server import ReplayServer
from streamer.contract.registry import BuildContext
from streamer.engine.settings import load_settings
from streamer.errors import ConfigError
from streamer.pipeline import Pipeline
from streamer.wire.recording import read_recording

__all__ = ["ngircd"]

KANSEI = [sys.executable, "-m", "streamer"]


@pytest.fixture(scope="module")
def _space_cached(pipeline: Pipeline) -> None:
    """The default model's space is in KANSEI_CACHE_DIR before a subprocess needs it."""


async def _stderr_until(proc: asyncio.subprocess.Process, text: str,
                        seen: list[str]) -> str:
    assert proc.stderr is not None
    for line in seen:
        if text in line:
            return line
    while True:
        line = (await asyncio.wait_for(proc.stderr.readline(), 90)).decode()
        assert line, f"serve exited; it said: {''.join(seen)}"
        seen.append(line)
        if text in line:
            return line


@pytest.mark.usefixtures("_space_cached")
async def test_kansei_serve_chat_moves_the_face(ngircd: Ngircd, tmp_path: Path) -> None:
    record = tmp_path / "chat.jsonl"
    proc = await asyncio.create_subprocess_exec(
        *KANSEI, "serve", "--ws", "127.0.0.1:0", "--record", str(record),
        "--chat", ngircd.url("#live"), cwd=ROOT, stderr=asyncio.subprocess.PIPE,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})
    seen: list[str] = []
    try:
        listening = await _stderr_until(proc, "listening:", seen)
        url = listening.split()[2]
        await _stderr_until(proc, "chat: joined irc #live as kansei", seen)
        await _stderr_until(proc, "meaning model ready", seen)  # loaded after listening
        assert any(f"chat: irc://127.0.0.1:{ngircd.port}/#live (127.0.0.1:{ngircd.port}, "
                   "plain TCP, as kansei" in line for line in seen), seen
        async with connect(url) as ws, sic(ngircd, "erin", "#live") as erin:
            assert json.loads(await ws.recv())["type"] == "hello"
            await _say(erin, "#live", "I am so happy and joyful today")
            messages = await messages_until(ws, _analyses(1))
        proc.send_signal(signal.SIGTERM)
        assert await asyncio.wait_for(proc.wait(), 15) == 0
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    (analysis,) = [m for m in messages if m["type"] == "analysis"]
    assert (analysis["source"], analysis["user"]) == ("irc", "erin")
    assert analysis["text"] == "I am so happy and joyful today"
    frames = [m for m in messages if m["type"] == "frame" and m["event"] == analysis["id"]]
    assert frames and max(f["au"]["AU12"] for f in frames) > 0.3, "the face smiles"
    rec = read_recording(record)
    (event,) = rec.events
    assert event.event.user == "erin" and event.event.source == "irc"
    assert event.event.meta["channel"] == "#live" and event.event.meta["login"] == "erin"




def test_chat_settings_from_a_config_file_and_flags(tmp_path: Path) -> None:
    config = tmp_path / "serve.toml"
    config.write_text("""\
[inputs.chat]
channels = ["twitch:SomeChannel", "ircs://irc.example.org/#kansei"]
nick = "facebot"
delay = 1.5
ignore_commands = false
bots = ["MyBot"]
deny = ["troll"]
rates = { user = 1.0, channel = 5 }
weights = { subscriber = 3.0 }
mood = { quiet_gap = 1.0, half_life = 8 }
ca_file = "my-ca.pem"
""", encoding="utf-8")
    from streamer.cli import build_parser

    args = build_parser(["serve"]).parse_args(
        ["serve", "--config", str(config), "--chat", "irc://127.0.0.1:6667/#more"])
    settings = load_settings(config, args, for_command("serve"))
    values = settings.adapters["chat"]
    assert [str(t) for t in values["channels"]] == [
        "twitch:somechannel", "ircs://irc.example.org:6697/#kansei",
        "irc://127.0.0.1:6667/#more"], "flags add to the file's channels"
    assert values["ca_file"] == tmp_path / "my-ca.pem", "relative to the file"
    chat = SPEC.build(values, BuildContext(control=None))
    assert isinstance(chat, ChatInput)
    s = chat.settings
    assert (s.nick, s.delay, s.policy.ignore_commands, s.policy.bots) == (
        "facebot", 1.5, False, ("MyBot",))
    assert (s.policy.rates.user, s.policy.rates.channel, s.policy.rates.user_burst) == (
        1.0, 5, 2), "unset keys keep their defaults"
    assert s.policy.weights.subscriber == 3.0 and s.mood.half_life == 8


@pytest.mark.parametrize(("body", "message"), [
    ('[inputs.chat]\nchannels = ["twitch:ok"]\nrate = 3\n', "unknown key inputs.chat.rate"),
    ('[inputs.chat]\nchannels = ["myspace:x"]\n', "is not twitch:CHANNEL"),
    ('[inputs.chat]\nchannels = ["twitch:ok"]\nrates = { users = 1 }\n', "unknown key"),
    ('[inputs.chat]\nchannels = ["twitch:ok"]\nmood = 3\n', "must be a table"),
    ('[inputs]\nchat = "twitch:ok"\n[inputs.chat]\ndelay = 1\n', ""),
])
def test_bad_chat_settings_are_one_line(tmp_path: Path, body: str, message: str) -> None:
    config = tmp_path / "c.toml"
    config.write_text(body, encoding="utf-8")
    if not message:  # shorthand and table both present: TOML itself refuses it
        result = subprocess.run([*KANSEI, "serve", "--config", str(config)], cwd=ROOT,
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 1 and "Traceback" not in result.stderr
        return
    with pytest.raises(ConfigError, match=message):
        load_settings(config, None, for_command("serve"))


def test_a_bad_chat_flag_is_one_line() -> None:
    result = subprocess.run([*KANSEI, "serve", "--chat", "irc://nohost"], cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert result.stderr.startswith("kansei: error: --chat: no valid channel")
    assert len(result.stderr.strip().splitlines()) == 1


async def test_a_twitch_token_is_sent_but_never_shown(
        monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    secret = "abcdef0123456789secret"
    monkeypatch.setenv(TOKEN_ENV, secret)
    caplog.set_level(logging.DEBUG)
    values = SPEC.settings({"channels": SPEC.section.option("channels").check(
        ["twitch:kanseitest"], "--chat")})
    with pytest.raises(ConfigError, match="nick"):
        SPEC.build(values, BuildContext(control=None))
    server = ReplayServer(lambda: twitch_chat()[:3])
    async with server:
        values = {**values, "nick": "mylogin",
                  "twitch_server": SPEC.section.option("twitch_server").check(
                      f"127.0.0.1:{server.port}", "x")}
        chat = SPEC.build(values, BuildContext(control=None))
        assert isinstance(chat, ChatInput)
        chat.targets = tuple(t.__class__(t.source, t.host, t.port, t.channel, False)
                             for t in chat.targets)  # the replay server here is plain TCP
        reports = Reports()
        chat._report = reports
        await chat.start(lambda e: None)
        try:
            await reports.wait_for("joined twitch #kanseitest as mylogin")
            described = SPEC.describe(chat)
        finally:
            await chat.close()
    assert f"PASS oauth:{secret}" in server.received
    assert "NICK mylogin" in server.received
    shown = [described, *reports.lines, *(r.getMessage() for r in caplog.records),
             repr(chat.settings)]
    assert all(secret not in line for line in shown)
    assert "token from KANSEI_TWITCH_TOKEN" in described


#: A Twitch PRIVMSG with UTF-8 in its tags (a Japanese display name) and its text.
_JA_PRIVMSG = (
    "@badge-info=;badges=;color=#FF69B4;display-name=ゆき;emotes=;first-msg=0;"
    "id=7c1e9a2b-0d3f-4e5a-9b6c-1a2b3c4d5e6f;mod=0;room-id=12345678;subscriber=0;"
    "tmi-sent-ts=1642696567751;turbo=0;user-id=50505050;user-type= "
    ":yuki!yuki@yuki.tmi.twitch.tv PRIVMSG #kanseitest :このホラーゲーム怖すぎる"
)


def _analyses(count: int) -> Callable[[list[dict[str, Any]]], bool]:
    """Whether ``count`` analyses have come (the awaited lines were read)."""
    return lambda messages: sum(m.get("type") == "analysis" for m in messages) >= count


async def _serve_chat(args: list[str], seen: list[str]) -> tuple[asyncio.subprocess.Process,
                                                                 str]:
    proc = await asyncio.create_subprocess_exec(
        *KANSEI, "serve", "--ws", "127.0.0.1:0", *args, cwd=ROOT,
        stdin=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.PIPE,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})
    listening = await _stderr_until(proc, "listening:", seen)
    return proc, listening.split()[2]


async def _stop(proc: asyncio.subprocess.Process) -> None:
    if proc.returncode is None:
        proc.send_signal(signal.SIGTERM)
        try:
            assert await asyncio.wait_for(proc.wait(), 15) == 0
        finally:
            if proc.returncode is None:
                proc.kill()
                await proc.wait()


@pytest.mark.usefixtures("_space_cached")
async def test_a_japanese_twitch_line_with_utf8_tags_moves_the_face(tmp_path: Path) -> None:
    cert, key = make_certificate(tmp_path)
    context = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
    context.load_cert_chain(cert, key)
    gate = asyncio.Event()
    async with ReplayServer(lambda: [_JA_PRIVMSG], ssl_context=context, gate=gate) as server:
        config = tmp_path / "serve.toml"
        config.write_text(f'[inputs.chat]\ntwitch_server = "127.0.0.1:{server.port}"\n'
                          f'ca_file = "{cert.as_posix()}"\n', encoding="utf-8")
        seen: list[str] = []
        proc, url = await _serve_chat(["--config", str(config), "--no-spelling",
                                       "--chat", "twitch:KanseiTest"], seen)
        try:
            await _stderr_until(proc, "joined twitch #kanseitest", seen)
            async with connect(url) as ws:
                assert json.loads(await ws.recv())["type"] == "hello"
                gate.set()
                messages = await messages_until(ws, _analyses(1))
        finally:
            await _stop(proc)
    (analysis,) = [m for m in messages if m["type"] == "analysis"]
    assert analysis["text"] == "このホラーゲーム怖すぎる"
    assert analysis["words"] == ["怖すぎる (afraid)"], analysis
    assert max(analysis["em"], key=analysis["em"].get) == "fear"
    frames = [m for m in messages if m["type"] == "frame" and m["event"] == analysis["id"]]
    assert frames and max(f["au"]["AU01"] for f in frames) > 0.2, "the brows rise in fear"


@pytest.mark.usefixtures("_space_cached")
async def test_japanese_and_mixed_lines_through_ngircd(ngircd: Ngircd) -> None:
    seen: list[str] = []
    proc, url = await _serve_chat(["--no-spelling", "--chat", ngircd.url("#live")], seen)
    try:
        await _stderr_until(proc, "chat: joined irc #live as kansei", seen)
        async with connect(url) as ws, sic(ngircd, "yuki", "#live") as yuki:
            assert json.loads(await ws.recv())["type"] == "hello"
            await _say(yuki, "#live", "草ｗｗｗ KEKW", "ムカつく！")
            messages = await messages_until(ws, _analyses(2), then=0.5)
    finally:
        await _stop(proc)
    analyses = {m["text"]: m for m in messages if m["type"] == "analysis"}
    assert set(analyses) == {"草ｗｗｗ KEKW", "ムカつく！"}, analyses
    mixed = analyses["草ｗｗｗ KEKW"]
    assert "草 (laugh)" in mixed["words"] and "laugh" in mixed["words"], mixed["words"]
    assert max(mixed["em"], key=mixed["em"].get) == "happiness"
    angry = analyses["ムカつく！"]
    assert max(angry["em"], key=angry["em"].get) == "anger", angry


async def _collect(ws: Any, out: list[dict[str, Any]]) -> None:
    async for raw in ws:
        out.append(json.loads(raw))


@pytest.mark.usefixtures("_space_cached")
async def test_other_languages_of_the_chat_through_ngircd(ngircd: Ngircd) -> None:
    # issue 23 item 4: Spanish read, Korean laughter marks read, French calm and said why
    seen: list[str] = []
    proc, url = await _serve_chat(["--no-spelling", "--chat", ngircd.url("#live")], seen)
    lines = ("jajaja que miedo LUL", "ㅋㅋㅋ 진짜", "j'ai trop peur", "não to triste")
    try:
        await _stderr_until(proc, "chat: joined irc #live as kansei", seen)
        async with connect(url) as ws:
            assert json.loads(await ws.recv())["type"] == "hello"
            # read all along: frames flow while each chatter connects (one line each, within
            # one chatter's rate limit)
            # subscribed as the control page is, so a line dropped before analysis shows too
            await ws.send(json.dumps({"type": "subscribe", "topic": "status"}))
            messages: list[dict[str, Any]] = []
            reader = asyncio.create_task(_collect(ws, messages))
            # Each chatter stays connected until every line is read: a client killed with
            # data of its own unread resets the connection, and ngircd may drop the line it
            # had not read yet (two clean-clone suite runs lost one line each so).
            async with contextlib.AsyncExitStack() as chatters:
                for nick, line in zip(("lupita", "minji", "chloe", "bia"), lines, strict=True):
                    chatter = await chatters.enter_async_context(sic(ngircd, nick, "#live"))
                    await _say(chatter, "#live", line)
                # every line read (a loaded machine reads the last one late), or a timeout
                for _ in range(300):
                    if len({m["text"] for m in messages if m["type"] == "analysis"}) >= len(
                            lines):
                        break
                    await asyncio.sleep(0.1)
            reader.cancel()
    finally:
        await _stop(proc)
    dropped = [m["text"] for m in messages if m["type"] == "analysis" and not m["id"]]
    analyses = {m["text"]: m for m in messages if m["type"] == "analysis" and m["id"]}
    assert set(analyses) == set(lines), (dropped, analyses)
    spanish = analyses["jajaja que miedo LUL"]
    assert "que miedo (afraid)" in spanish["words"] and "jajaja (laugh)" in spanish["words"]
    korean = analyses["ㅋㅋㅋ 진짜"]
    assert max(korean["em"], key=korean["em"].get) == "happiness", korean
    french = analyses["j'ai trop peur"]
    assert (french["words"], french["language"], french["gain"]) == ([], "fr", 0.0), french
    negated = analyses["não to triste"]
    assert negated["words"] and all("(not " in w for w in negated["words"]), negated
