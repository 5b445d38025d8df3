"""The viewer's face styles, motion, plain-words controls, replay mode and accessibility,
in a real Chromium against a real `kansei serve` / `kansei replay`."""

from __future__ import annotations

import base64
import os
import queue
import re
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import test_viewer_browser as shared
from conftest import ROOT
from test_viewer_browser import SMALL, Page, Server

from streamer.contract.frame import Frame
from streamer.contract.ports import EngineInfo
from streamer.face.model import FACES, Motion, shipped_face
from streamer.face.render import render_face
from streamer.vocab import AU_NAMES, EMOTIONS, GAZE_AXES, HEAD_AXES, VISEMES
from streamer.wire.recording import encode_end, encode_frame, encode_header

browser = shared.browser  # the module-scoped Chromium fixture, used here too
AXE = ROOT / "tests" / "node_modules" / "axe-core" / "axe.min.js"
LISTENING = re.compile(r"listening: ws://127\.0\.0\.1:(\d+)/ws")


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    srv = Server()
    yield srv
    srv.stop()


@pytest.fixture(params=list(FACES))
def styled(request: Any, browser: Any, server: Server) -> Iterator[tuple[str, Page]]:
    url = f"{server.url}?face={request.param}"
    page = Page(browser, url, viewport=SMALL)
    page.page.wait_for_function("() => window.kanseiViewer.state.model !== null")
    yield request.param, page
    page.close()


def random_motion(rng: np.random.Generator) -> dict[str, dict[str, float]]:
    return {
        "head": {a: float(v) for a, v in zip(HEAD_AXES, rng.uniform(-50, 50, 3), strict=True)},
        "gaze": {a: float(v) for a, v in zip(GAZE_AXES, rng.uniform(-40, 40, 2), strict=True)},
        "visemes": {v: float(x) for v, x in zip(VISEMES, rng.uniform(-0.2, 1.2, 5), strict=True)},
    }


def test_both_renderers_pose_every_style_identically_in_motion(styled: tuple[str, Page]) -> None:
    face, viewer = styled
    assert viewer.state("face") == face
    model = shipped_face(face)
    rng = np.random.default_rng(11)
    for _ in range(4):
        levels = rng.uniform(-0.2, 1.2, len(AU_NAMES))
        au = {n: float(v) for n, v in zip(AU_NAMES, levels, strict=True)}
        motion = random_motion(rng)
        js = viewer.page.evaluate(
            "([au, m]) => window.KanseiFace.pose(window.kanseiViewer.state.model, au, m)",
            [au, motion],
        )
        py = model.pose(au, Motion(**motion))
        for name, (x, y) in py.points.items():
            assert js["pts"][name] == pytest.approx([x, y], abs=1e-9), name
        assert js["overlays"] == pytest.approx(dict(py.overlays), abs=1e-9)
    # and the motion matters: a turned head is not the still one
    still = model.pose({}).points["nose_tip"]
    turned = model.pose({}, Motion(head={"yaw": 20})).points["nose_tip"]
    assert abs(turned[0] - still[0]) > 0.1


@pytest.mark.parametrize(
    ("au", "motion"),
    [
        ({"AU06": 1.0, "AU12": 1.0}, {"head": {"yaw": 12, "roll": -8}, "visemes": {"A": 0.7}}),
        ({"AU01": 1.0, "AU04": 1.0, "AU15": 1.0}, {"head": {"pitch": -10}, "gaze": {"pitch": -20}}),
        ({"AU45": 1.0}, {"head": {"yaw": -15}, "visemes": {"O": 1.0}}),
    ],
)
def test_canvas_and_opencv_draw_the_same_moving_face(
    styled: tuple[str, Page], au: dict[str, float], motion: dict[str, Any]
) -> None:
    face, viewer = styled
    url = viewer.page.evaluate(
        "([au, m]) => { const c = document.createElement('canvas'); c.width = 256; c.height = 256;"
        " const s = window.kanseiViewer.state;"
        " window.KanseiFace.drawFace(c.getContext('2d'), s.model, au, s.model.background, m);"
        " return c.toDataURL('image/png'); }",
        [au, motion],
    )
    js = cv2.imdecode(np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8), 1)
    model = shipped_face(face)
    py = render_face(au, (256, 256), model=model, motion=Motion(**motion))
    d = np.abs(js.astype(np.int16) - py.astype(np.int16)).sum(axis=2)
    assert d.mean() < 4.0
    assert (d > 100).mean() < 0.015
    still = render_face(au, (256, 256), model=model)  # the check can fail
    assert np.abs(js.astype(np.int16) - still.astype(np.int16)).sum(axis=2).mean() > 2 * d.mean()


def test_frames_move_the_drawn_head(browser: Any, server: Server) -> None:
    # no engine frames (the socket points nowhere): only the crafted one is drawn
    url = f"{server.url}?face=anime&ws=ws://127.0.0.1:9/ws"
    page = Page(browser, url, wait_frames=0, viewport={"width": 600, "height": 600})
    try:
        page.page.wait_for_function("() => window.kanseiViewer.state.model !== null")
        frame = {"type": "frame", "au": {}, "emotions": {}, "head": {"yaw": 25, "roll": 10},
                 "gaze": {"yaw": -20}, "visemes": {"A": 1}}
        page.page.evaluate("f => window.kanseiViewer.handleMessage(JSON.stringify(f))", frame)
        assert page.state("motion.head.yaw") == 25 and page.state("motion.visemes.A") == 1
        a_bar = page.page.locator("#viseme-bars .bar[data-name='A'] .track")
        page.page.wait_for_function(
            "() => document.querySelector(\"#viseme-bars .bar[data-name='A'] .track\")"
            ".getAttribute('aria-valuenow') === '100'"
        )
        assert a_bar.get_attribute("aria-valuenow") == "100"
        assert "yaw 25°" in page.page.locator("#pose").inner_text()
    finally:
        page.close()


def test_an_unknown_face_falls_back_with_a_message(browser: Any, server: Server) -> None:
    page = Page(browser, f"{server.url}?face=nosuch", viewport=SMALL)
    try:
        page.page.wait_for_function("() => window.kanseiViewer.state.model !== null")
        assert page.state("face") == "default"
        assert "no face style 'nosuch'" in page.page.locator("#message").inner_text()
    finally:
        page.close()


def test_the_viewer_shows_the_face_the_server_was_started_with(browser: Any) -> None:
    anime = Server(0, "--face", "anime")
    try:
        page = Page(browser, anime.url, viewport=SMALL)
        try:
            page.page.wait_for_function(
                "() => window.kanseiViewer.state.face === 'anime'"
                " && window.kanseiViewer.state.model !== null")
            description = page.state("model.description")
            assert "anime" in description.lower(), description
        finally:
            page.close()
        # A URL that names a style wins over the server's.
        page = Page(browser, f"{anime.url}?face=default", viewport=SMALL)
        try:
            assert page.state("face") == "default"
        finally:
            page.close()
    finally:
        anime.stop()


def test_controls_and_bars_speak_plain_words(browser: Any, server: Server) -> None:
    page = Page(browser, server.url, viewport={"width": 1000, "height": 800})
    try:
        page.page.wait_for_selector("#k")
        labels = page.page.locator("#params label").all_inner_texts()
        text = " ".join(labels)
        for words in ("expressiveness (k)", "sensitivity (α)", "drop weak emotions"):
            assert words in text
        assert "sensation volume" not in text  # the paper's term is in the help, not the label
        assert "sensation volume" in page.page.locator("#k-help").inner_text()
        assert page.page.locator("#k").get_attribute("aria-describedby") == "k-help"
        row = page.page.locator("#au-bars .bar[data-name='AU12']")
        assert row.locator(".name").inner_text() == "AU12 lip corner puller"
        assert "Zygomaticus major" in (row.get_attribute("title") or "")
        names = page.page.locator("#au-bars .name").all_inner_texts()
        assert len(names) == len(AU_NAMES) and all(len(n.split()) >= 2 for n in names)
        assert page.errors == []
    finally:
        page.close()


@pytest.mark.parametrize("height", [800, 480])
def test_the_panel_scrolls_to_the_last_bar_at_any_height(
    browser: Any, server: Server, height: int
) -> None:
    page = Page(browser, server.url, viewport={"width": 1000, "height": height})
    try:
        page.page.wait_for_selector("#viseme-bars .bar")
        assert page.page.evaluate("() => document.scrollingElement.scrollHeight") <= height
        last = page.page.locator("#pose")
        last.scroll_into_view_if_needed()
        box = last.bounding_box()
        assert box is not None and box["y"] + box["height"] <= height + 1
        au45 = page.page.locator("#au-bars .bar[data-name='AU45']")
        au45.scroll_into_view_if_needed()
        assert au45.is_visible()
        box = au45.bounding_box()
        assert box is not None and box["y"] >= 0 and box["y"] + box["height"] <= height + 1
    finally:
        page.close()


def test_keyboard_alone_reaches_every_control_and_sends_words(
    browser: Any, server: Server
) -> None:
    page = Page(browser, server.url, viewport=SMALL)
    try:
        page.page.wait_for_selector("#removal")
        seen = []
        for _ in range(12):
            page.page.keyboard.press("Tab")
            seen.append(page.page.evaluate("() => document.activeElement.id"))
        for control in ("text", "send", "intensity", "k", "alpha", "removal"):
            assert control in seen
        assert seen.index("text") < seen.index("send") < seen.index("k")
        page.page.focus("#text")
        page.page.keyboard.type("joy merry")
        page.page.keyboard.press("Enter")
        page.page.wait_for_function(
            "() => (window.kanseiViewer.state.lastAnalysis || {}).text === 'joy merry'",
            timeout=15000,
        )
        # Sent, the box is empty for the next line (it used to become "joy merrysorrow dark")
        assert page.page.input_value("#text") == ""
        page.page.keyboard.type("sorrow dark")
        page.page.keyboard.press("Enter")
        page.page.wait_for_function(
            "() => (window.kanseiViewer.state.lastAnalysis || {}).text === 'sorrow dark'",
            timeout=15000,
        )
    finally:
        page.close()


def axe_violations(page: Page) -> list[dict[str, Any]]:
    # axe-core is a test dependency (.ci/install: npm ci --prefix tests): missing, this fails.
    assert AXE.exists(), f"{AXE} missing: run `npm ci --prefix tests` (.ci/install does)"
    page.page.add_script_tag(path=str(AXE))
    result = page.page.evaluate(
        "() => axe.run(document, {runOnly: {type: 'tag',"
        " values: ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa', 'best-practice']}})"
    )
    return [
        {"id": v["id"], "help": v["help"], "nodes": [n["target"] for n in v["nodes"]][:5]}
        for v in result["violations"]
    ]


@pytest.mark.parametrize("face", list(FACES))
def test_axe_finds_no_accessibility_violations(browser: Any, server: Server, face: str) -> None:
    page = Page(browser, f"{server.url}?face={face}", viewport={"width": 1000, "height": 800})
    try:
        page.page.wait_for_selector("#removal")
        page.say("joy flibbertigibbetzz")  # chips and messages on screen too
        page.page.wait_for_function(
            "() => document.getElementById('unknown').textContent.length > 0", timeout=15000
        )
        assert axe_violations(page) == []
    finally:
        page.close()


# -- replay ---------------------------------------------------------------------------------
def write_recording(path: Path, seconds: float = 30.0, fps: float = 30.0) -> None:
    info = EngineInfo(fps=fps, live=False)
    lines = [encode_header(info)]
    n = int(seconds * fps)
    for i in range(n):
        au = dict.fromkeys(AU_NAMES, 0.0)
        au["AU12"] = 0.5
        frame = Frame(i, i / fps, au, dict.fromkeys(EMOTIONS, 0.0),
                      head={"yaw": 10.0, "pitch": 0.0, "roll": 5.0})
        lines.append(encode_frame(frame, info))
    lines.append(encode_end(n, 0))
    path.write_text("\n".join(lines) + "\n", "utf-8")


class Replay:
    def __init__(self, recording: Path) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "streamer", "replay", str(recording), "--ws", "127.0.0.1:0"],
            cwd=ROOT,
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        lines: queue.Queue[str] = queue.Queue()
        stderr = self.proc.stderr
        assert stderr is not None
        threading.Thread(target=lambda: [lines.put(x) for x in stderr], daemon=True).start()
        while True:
            line = lines.get(timeout=60)
            m = LISTENING.search(line)
            if m:
                self.url = f"http://127.0.0.1:{m.group(1)}/"
                return

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=20)


def test_replay_says_replay_and_explains_the_disabled_text_box(
    browser: Any, tmp_path: Path
) -> None:
    recording = tmp_path / "rec.jsonl"
    write_recording(recording)
    replay = Replay(recording)
    try:
        page = Page(browser, replay.url, viewport={"width": 1000, "height": 800})
        try:
            page.page.wait_for_function(
                "() => /replay/.test(document.getElementById('status').textContent)",
                timeout=15000,
            )
            assert "live" not in page.page.locator("#status").inner_text()
            assert page.page.locator("#text").is_disabled()
            assert page.page.locator("#send").is_disabled()
            reason = page.page.locator("#say-reason")
            assert reason.is_visible() and "replaying a recording" in reason.inner_text()
            assert page.state("live") is False
            assert page.state("motion.head.yaw") == pytest.approx(10.0)
            assert axe_violations(page) == []
        finally:
            page.close()
    finally:
        replay.stop()


def test_say_it_aloud_moves_the_mouth_through_the_words(browser: Any, server: Server) -> None:
    page = Page(browser, server.url, viewport=SMALL)
    try:
        page.page.wait_for_selector("#speak")
        page.page.check("#speak")
        page.page.fill("#text", "hello there, how are you all doing today")
        page.page.press("#text", "Enter")
        page.page.wait_for_function(
            "() => (window.kanseiViewer.state.lastAnalysis || {}).speak === true", timeout=15000)
        page.page.wait_for_function(
            "() => Math.max(...Object.values(window.kanseiViewer.state.motion.visemes)) > 0.3",
            timeout=15000)
    finally:
        page.close()
