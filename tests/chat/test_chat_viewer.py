"""The viewer's chat log in a real Chromium: `kansei serve --chat` reads the recorded Twitch
session from the replay server, and the page lists the lines that moved the face (newest
first, who said it, never as HTML)."""

from __future__ import annotations

import asyncio
import json
import os
import sys

import pytest
from chatpeers import twitch_chat
from conftest import ROOT
from fixtures.browsers import launch
from playwright.async_api import async_playwright

from streamer.bench.chat_server import HOLD, ReplayServer
from streamer.contract.frame import AcceptedEvent, TextEvent
from streamer.pipeline import Pipeline
from streamer.wire import messages

#: axe-core, a test dependency (.ci/install: npm ci --prefix tests).
AXE = ROOT / "tests" / "node_modules" / "axe-core" / "axe.min.js"
HOSTILE = ("@display-name=<b>Mallory</b>;id=x-1 :mallory!m@h PRIVMSG #kanseitest "
           ":<img src=x onerror=alert(1)> so happy")
#: A calm line (gain below the calm bound): it moves nothing, so it is not listed.
CALM = "@display-name=Quiet;id=x-2 :quiet!q@h PRIVMSG #kanseitest :is the horror update out yet"


@pytest.fixture(scope="module")
def _space_cached(pipeline: Pipeline) -> None:
    """The default model's space is in KANSEI_CACHE_DIR before a subprocess needs it."""


@pytest.mark.usefixtures("_space_cached")
async def test_the_viewer_lists_the_chat_lines_that_moved_the_face() -> None:
    # The clears come once the earlier lines have shown (a clear of the whole chat takes back
    # whatever has not: on a loaded machine a second was not always enough). No RECONNECT:
    # one session.
    chat = twitch_chat()[:-1]
    at = next(i for i, line in enumerate(chat) if "display-name=Spammer" in line)
    script = [*chat[:at], HOLD, *chat[at:], CALM, HOSTILE]
    gate, hold = asyncio.Event(), asyncio.Event()
    async with ReplayServer(lambda: script, gate=gate, hold=hold) as server:
        proc = await asyncio.create_subprocess_exec(
            # 30 fps, not the default 60: nothing here counts frames, and every frame costs
            # the page's Chromium and the server CPU for as long as the page is open.
            sys.executable, "-m", "streamer", "serve", "--ws", "127.0.0.1:0", "--fps", "30",
            "--chat",
            f"irc://127.0.0.1:{server.port}/#kanseitest", cwd=ROOT,
            stderr=asyncio.subprocess.PIPE, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        assert proc.stderr is not None
        try:
            while True:
                line = (await asyncio.wait_for(proc.stderr.readline(), 90)).decode()
                assert line, "serve exited"
                if line.startswith("kansei: listening:"):
                    http = line.split()[3]
                if line.startswith("kansei: meaning model ready"):  # loaded after listening
                    break
            async with async_playwright() as p:
                browser = await launch(p.chromium)
                page = await browser.new_page()
                await page.goto(http)
                await page.wait_for_selector("#status.connected", timeout=30_000)
                assert await page.locator("#chat").is_hidden(), "no chat yet: no chat box"
                gate.set()
                # the seven lines before the clears that move the face shown (no bot, no
                # command; the deleted message gone), the last of them a sub's
                await page.wait_for_function(
                    "() => { const users = [...document.querySelectorAll('#chatlog .chat-user')]"
                    ".map(e => e.textContent); return users.length >= 7 &&"
                    " users.includes('TestChannel') && !users.includes('Troll'); }",
                    timeout=60_000)
                hold.set()
                await page.wait_for_function(
                    "document.querySelectorAll('#chatlog li').length >= 8 &&"
                    " document.querySelector('#chatlog li').textContent.includes('Mallory')",
                    timeout=60_000)
                await asyncio.sleep(0.5)
                items = await page.locator("#chatlog li").all_inner_texts()
                users = await page.locator("#chatlog .chat-user").all_inner_texts()
                images = await page.locator("#chatlog img").count()
                emotions = await page.locator("#chatlog .chat-emotion").all_inner_texts()
                await page.add_script_tag(path=str(AXE))
                axe = await page.evaluate(
                    "() => axe.run(document.getElementById('chat'), {runOnly: {type: 'tag',"
                    " values: ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa', 'best-practice']}})")
                await browser.close()
        finally:
            proc.terminate()
            await asyncio.wait_for(proc.wait(), 15)
    assert len(items) == 8, "the last 8 lines"
    assert users[0] == "<b>Mallory</b>", "newest first, shown as text"
    assert "<img src=x onerror=alert(1)> so happy" in items[0] and images == 0
    assert users[1:] == ["TestChannel", "FreshSub", "SadPanda", "NewFriend", "ronni",
                         "HappyViewer", "ronni"], "no bot, no calm line; cleared lines never showed"
    assert all("irc" in item for item in items)
    assert "happiness" in emotions
    assert axe["passes"], "axe checked the chat box"
    assert [(v["id"], v["help"]) for v in axe["violations"]] == [], "accessible (axe-core)"


def test_the_chat_list_calm_bound_is_the_evaluators() -> None:
    import re

    from streamer.meaning.sentences import CALM_GAIN

    source = (ROOT / "web_viewer" / "chatlog.js").read_text(encoding="utf-8")
    found = re.search(r"const CALM_GAIN = ([0-9.]+);", source)
    assert found and float(found.group(1)) == CALM_GAIN


async def test_the_chat_list_shows_every_platforms_and_bots_lines_with_their_source() -> None:
    page_html = ('<section id="chat" hidden><ol id="chatlog"></ol></section>')
    lines = [("twitch", "Aki"), ("youtube", "Mika"), ("kick", "Kay"), ("trovo", "Tro"),
             ("sammi", "SAMMI"), ("ws", "typed on the control page"), ("osc", "x")]
    async with async_playwright() as p:
        browser = await launch(p.chromium)
        page = await browser.new_page()
        await page.set_content(page_html)
        await page.add_script_tag(path=str(ROOT / "web_viewer" / "chatlog.js"))
        for source, user in lines:
            await page.evaluate("""(m) => window.dispatchEvent(new CustomEvent(
                "kansei:message", {detail: m}))""", {
                "type": "analysis", "id": 1, "source": source, "user": user, "text": "yay",
                "gain": 0.9, "mix": {"happiness": 1.0}})
        shown = await page.eval_on_selector_all(
            "#chatlog li", "items => items.map(i => [i.children[0].textContent, "
            "i.children[1].textContent])")
        await browser.close()
    assert shown == [["sammi", "SAMMI"], ["trovo", "Tro"], ["kick", "Kay"],
                     ["youtube", "Mika"], ["twitch", "Aki"]]


async def test_the_chat_list_shows_a_long_line_its_analysis_message_cut() -> None:
    # An analysis message carries a long line's first 500 characters (issue 19, row 12b):
    # the list still shows the line, as far as it shows any line.
    line = "what a wonderful happy stream tonight, thanks everyone! " * 180
    msg = json.loads(messages.encode_analysis(AcceptedEvent(
        4, 2.0, TextEvent(line, None, "twitch", user="Aki"),
        {"text": line, "words": ["wonderful", "happy"] * 400, "gain": 0.9,
         "mix": {"happiness": 90.0, "sadness": 10.0}})))
    assert msg["truncated"] and len(json.dumps(msg)) < 2_000
    async with async_playwright() as p:
        browser = await launch(p.chromium)
        page = await browser.new_page()
        await page.set_content('<section id="chat" hidden><ol id="chatlog"></ol></section>')
        await page.add_script_tag(path=str(ROOT / "web_viewer" / "chatlog.js"))
        await page.evaluate("""(m) => window.dispatchEvent(new CustomEvent(
            "kansei:message", {detail: m}))""", msg)
        shown = await page.eval_on_selector_all(
            "#chatlog li", "items => items.map(i => [i.children[1].textContent, "
            "i.children[2].textContent, i.children[3].textContent])")
        await browser.close()
    [(user, text, emotion)] = shown
    assert (user, emotion) == ("Aki", "happiness")
    assert text == line[:200] + "…"
