"""Correcting a line from the control page in headless Chromium, against a real
``kansei serve`` whose config folder is the test's: keyboard alone, the next reading of the
line changes, the corrections list undoes it, and axe-core finds nothing."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import test_viewer_browser as shared
from test_control_page import WIDE, Control
from test_viewer_browser import Server
from test_viewer_faces import axe_violations

browser = shared.browser  # the module-scoped Chromium fixture, used here too

DOOR = "don't open that door don't open that door"


@pytest.fixture(scope="module")
def config(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("config")


@pytest.fixture(scope="module")
def server(config: Path) -> Iterator[Server]:
    srv = Server(0, env={"KANSEI_CONFIG_DIR": str(config)})
    yield srv
    srv.stop()


@pytest.fixture
def control(browser: Any, server: Server) -> Iterator[Control]:
    page = Control(browser, server, viewport=WIDE)
    yield page
    page.close()


def _newest_did(control: Control, words: str) -> None:
    control.page.wait_for_function(
        "w => { const d = document.querySelector('#recent .line .did');"
        " return d && d.textContent.includes(w); }", arg=words, timeout=15000)


def _kept(config: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for path in sorted((config / "corrections").glob("*.jsonl"))
            for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def test_a_line_is_corrected_by_keyboard_and_read_so_then_undone(control: Control,
                                                                 config: Path) -> None:
    page = control.page
    control.try_line(DOOR)
    _newest_did(control, "moved the face")
    first = page.locator("#recent .line").first
    assert "surprise" not in first.locator(".did").inner_text()
    assert page.locator("#no-corrections").is_visible()
    # Keyboard only: the line's "wrong? it was…" list, then its Correct button.
    first.locator(".fix-emotion").focus()
    page.keyboard.press("s")  # type-ahead: "surprise"
    assert first.locator(".fix-emotion").input_value() == "surprise"
    page.keyboard.press("Tab")
    assert page.evaluate("() => document.activeElement.className") == "fix-send"
    page.keyboard.press("Enter")
    page.wait_for_function("() => window.kanseiControl.state.corrections.length === 1",
                           timeout=10000)
    listed = page.locator("#corrections .correction")
    assert listed.count() == 1 and "was surprise" in listed.first.inner_text()
    assert DOOR in listed.first.inner_text()
    assert "Corrected" in page.locator("#message").inner_text()
    [kept] = _kept(config)
    assert (kept["label"], kept["channel"], kept["text"]) == ("surprise", "local", DOOR)
    # The next reading of the same line shows surprise.
    page.focus("#line")
    control.try_line(DOOR)
    _newest_did(control, "moved the face: surprise")
    assert axe_violations(control) == []
    # Undo from the list, by keyboard.
    listed.first.locator("button.undo").focus()
    page.keyboard.press("Enter")
    page.wait_for_function("() => window.kanseiControl.state.corrections.length === 0",
                           timeout=10000)
    assert page.locator("#no-corrections").is_visible() and _kept(config) == []
    page.focus("#line")
    control.try_line(DOOR)
    page.wait_for_function(
        "() => { const d = document.querySelector('#recent .line .did');"
        " return d && d.textContent.includes('moved the face')"
        " && !d.textContent.includes('surprise'); }",
        timeout=15000)
    assert control.errors == []


def test_correct_without_a_choice_says_what_to_do(control: Control) -> None:
    control.try_line("so happy and merry")
    _newest_did(control, "moved the face")
    control.page.locator("#recent .line .fix-send").first.click()
    assert "Pick what the line really showed first" in control.page.locator(
        "#message").inner_text()
    assert not [m for m in control.control("sent") if m.get("type") == "correct"]
