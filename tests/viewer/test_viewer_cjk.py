"""CJK text in the viewer and the control page (issue 23 item 5), in a real Chromium against a
real `kansei serve`: a Japanese line typed into the viewer is read, and its words, the chat
list and the control page draw it with a CJK font (Chromium's own answer, over CDP), not
with boxes. Needs a CJK font on the machine: .ci/install puts fonts-noto-cjk there."""

from __future__ import annotations

import re
import subprocess
from collections.abc import Iterator
from typing import Any

import pytest
from conftest import ROOT
from test_viewer_browser import Page, Server

LINE = "このホラーゲーム怖すぎる"
#: Families that hold kana and kanji: the CJK faces of fonts.css's stack.
CJK_FAMILY = re.compile(r"CJK|Hiragino|Yu Gothic|Meiryo|MS Gothic|YaHei|PingFang|Source Han|"
                        r"WenQuanYi|Malgun|SD Gothic")


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    srv = Server()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    from fixtures.browsers import launch
    from playwright import sync_api as playwright_api

    with playwright_api.sync_playwright() as p:
        b = launch(p.chromium)
        yield b
        b.close()


def _fonts(page: Any, selector: str) -> dict[str, int]:
    """The fonts Chromium drew ``selector``'s text with: family -> glyphs (CDP)."""
    cdp = page.context.new_cdp_session(page)
    cdp.send("DOM.enable")
    cdp.send("CSS.enable")
    root = cdp.send("DOM.getDocument", {"depth": -1})["root"]["nodeId"]
    node = cdp.send("DOM.querySelector", {"nodeId": root, "selector": selector})["nodeId"]
    assert node, selector
    fonts = cdp.send("CSS.getPlatformFontsForNode", {"nodeId": node})["fonts"]
    return {f["familyName"]: int(f["glyphCount"]) for f in fonts}


def _cjk_glyphs(fonts: dict[str, int]) -> int:
    return sum(n for family, n in fonts.items() if CJK_FAMILY.search(family))


def test_the_machine_has_a_cjk_font() -> None:
    # without one every test below would see boxes; .ci/install installs fonts-noto-cjk
    listed = subprocess.run(["fc-list", ":lang=ja", "family"], capture_output=True, text=True,
                            check=True).stdout
    assert "CJK" in listed, "kansei: no CJK font: apt-get install fonts-noto-cjk"


def test_a_japanese_line_shows_its_glyphs_in_the_viewer_and_chat_list(
    browser: Any, server: Server
) -> None:
    viewer = Page(browser, server.url)
    try:
        viewer.say(LINE)
        viewer.page.wait_for_function(
            "() => document.getElementById('understood').textContent.includes('怖すぎる')",
            timeout=15000)
        understood = _fonts(viewer.page, "#understood")
        # the chat list, fed the analysis message a chat line makes (chatlog.js's input)
        viewer.page.evaluate(
            """line => window.dispatchEvent(new CustomEvent('kansei:message', {detail: {
                type: 'analysis', source: 'twitch', user: 'ゆき', text: line, id: 7,
                gain: 0.9, mix: {fear: 0.8, surprise: 0.1}}}))""", LINE)
        viewer.page.wait_for_selector("#chatlog .chat-text")
        assert viewer.page.locator("#chatlog .chat-text").inner_text() == LINE
        chat = _fonts(viewer.page, "#chatlog .chat-text")
        user = _fonts(viewer.page, "#chatlog .chat-user")
        assert viewer.errors == []
    finally:
        viewer.close()
    for fonts in (understood, chat, user):
        assert _cjk_glyphs(fonts) > 0, fonts
    # every character of the line from a CJK face (12 glyphs), none left to a Latin one
    assert _cjk_glyphs(chat) == len(LINE), chat


def test_the_control_page_draws_cjk_with_the_same_stack(browser: Any, server: Server) -> None:
    context = browser.new_context()
    try:
        page = context.new_page()
        page.goto(server.url + "control")
        page.evaluate("line => { const p = document.createElement('p'); p.id = 'cjk';"
                      " p.textContent = line; document.body.append(p); }", LINE)
        assert _cjk_glyphs(_fonts(page, "#cjk")) == len(LINE)
        family = page.evaluate("() => getComputedStyle(document.body).fontFamily")
    finally:
        context.close()
    assert "Noto Sans CJK JP" in family and "Yu Gothic" in family and "Hiragino Sans" in family


def test_both_pages_take_their_font_stack_from_fonts_css() -> None:
    viewer = ROOT / "web_viewer"
    for page in ("index.html", "control.html"):
        assert 'href="fonts.css"' in (viewer / page).read_text(encoding="utf-8"), page
    for sheet in ("viewer.css", "control.css", "chatlog.css"):
        css = re.sub(r"/\*.*?\*/", "", (viewer / sheet).read_text(encoding="utf-8"), flags=re.S)
        families = re.findall(r"\bfont(?:-family)?:\s*([^;}]+)", css)
        assert all(value.strip() == "inherit" for value in families), (sheet, families)
