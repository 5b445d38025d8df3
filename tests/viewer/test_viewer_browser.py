"""The browser viewer in a real Chromium against a real `kansei serve`."""

from __future__ import annotations

import base64
import json
import os
import queue
import re
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from typing import Any

import cv2
import numpy as np
import pytest
from conftest import ROOT
from fixtures.browsers import DESKTOP_CHROMIUM, launch
from playwright import sync_api as playwright_api

from streamer.face.geometry import sample_curve
from streamer.face.model import default_model
from streamer.vocab import AU_NAMES

STARTUP_TIMEOUT = 120.0
#: A viewer tab's size where no assertion depends on it. An open viewer costs Chromium CPU
#: every second, and more the bigger its canvas (1000x700: ~0.29 of a core at 30 fps;
#: 720x450: ~0.24): the face is redrawn whenever it moves a quarter of a device pixel.
#: Still wider than 700 px, so the panel sits beside the face as on a desktop.
SMALL = {"width": 720, "height": 450}
#: The size of the tests that count changed pixels of the face.
FULL = {"width": 1000, "height": 700}


class Server:
    """`kansei serve` in a subprocess; its port is read from the log line it prints."""

    def __init__(self, port: int = 0, *extra: str, host: str = "127.0.0.1",
                 env: dict[str, str] | None = None) -> None:
        self.host = host
        env = dict(os.environ, PYTHONUNBUFFERED="1", **(env or {}))
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "streamer",
                "serve",
                "--ws",
                f"{host}:{port}",
                "--fps",
                "30",
                "--seed",
                "1",
                *extra,
            ],
            cwd=ROOT,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()
        self.port = self._wait_port()

    def _pump(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.put(line)

    def _wait_port(self) -> int:
        seen = []
        while True:
            try:
                line = self.lines.get(timeout=STARTUP_TIMEOUT)
            except queue.Empty:
                self.stop()
                raise AssertionError(f"kansei serve did not start: {''.join(seen)}") from None
            seen.append(line)
            m = re.search(rf"listening: ws://{re.escape(self.host)}:(\d+)/ws", line)
            if m:
                return int(m.group(1))

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    srv = Server()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with playwright_api.sync_playwright() as p:
        b = launch(p.chromium)
        yield b
        b.close()


class Page:
    """A viewer tab that records console errors."""

    def __init__(self, browser: Any, url: str, wait_frames: int = 5, **context: Any) -> None:
        self.context = browser.new_context(**context)
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(url)
        if wait_frames:
            self.wait_frames(wait_frames)

    def state(self, expr: str) -> Any:
        return self.page.evaluate(f"() => window.kanseiViewer.state.{expr}")

    def wait_frames(self, n: int, timeout: float = 15000) -> None:
        start = self.state("frames")
        self.page.wait_for_function(
            f"() => window.kanseiViewer.state.frames >= {start + n}", timeout=timeout
        )

    def canvas(self) -> np.ndarray:
        url = self.page.evaluate("() => document.getElementById('face').toDataURL('image/png')")
        data = base64.b64decode(url.split(",", 1)[1])
        return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)

    def say(self, text: str) -> None:
        self.page.fill("#text", text)
        self.page.press("#text", "Enter")

    def close(self) -> None:
        self.context.close()


@pytest.fixture
def viewer(browser: Any, server: Server) -> Iterator[Page]:
    page = Page(browser, server.url, viewport=SMALL)
    yield page
    page.close()


@pytest.fixture
def full_viewer(browser: Any, server: Server) -> Iterator[Page]:
    """The viewer at the size its pixel counts were set for."""
    page = Page(browser, server.url, viewport=FULL)
    yield page
    page.close()


def changed_pixels(a: np.ndarray, b: np.ndarray) -> int:
    return int((np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2) > 40).sum())


def test_typing_words_changes_the_face(full_viewer: Page) -> None:
    viewer = full_viewer
    assert viewer.page.locator("#status").get_attribute("class") == "status connected"
    viewer.page.wait_for_function(
        "() => /live · \\d+ fps/.test(document.getElementById('status').textContent)",
        timeout=15000,
    )
    assert viewer.state("rate") > 5  # the server runs at 30 fps
    before = viewer.canvas()
    viewer.say("joy merry")
    viewer.page.wait_for_function("() => window.kanseiViewer.state.au.AU12 > 0.3", timeout=15000)
    viewer.wait_frames(15)  # let the attack finish
    after = viewer.canvas()
    assert changed_pixels(before, after) > 0.01 * before.shape[0] * before.shape[1]
    assert viewer.state("emotions.happiness") > 0
    # the bars follow the frames
    width = viewer.page.locator("#au-bars .bar:has-text('AU12') .fill").evaluate(
        "e => parseFloat(e.style.width)"
    )
    assert width > 20
    assert viewer.errors == []


def test_the_desktop_chromium_shows_the_viewer_too(browser: Any, server: Server) -> None:
    """The other tests drive Debian's headless shell (fixtures/browsers.py); the desktop
    browser, headless, draws the same viewer and a typed line moves its face."""
    desktop = launch(browser.browser_type, path=DESKTOP_CHROMIUM)
    try:
        viewer = Page(desktop, server.url, viewport=SMALL)
        before = viewer.canvas()
        viewer.say("joy merry")
        viewer.page.wait_for_function("() => window.kanseiViewer.state.au.AU12 > 0.3",
                                      timeout=15000)
        viewer.wait_frames(15)
        assert changed_pixels(before, viewer.canvas()) > 0.01 * before.shape[0] * before.shape[1]
        assert viewer.errors == []
        viewer.close()
    finally:
        desktop.close()


def test_understood_and_unknown_words_are_listed(viewer: Page) -> None:
    viewer.say("joy flibbertigibbetzz")
    viewer.page.wait_for_function(
        "() => document.getElementById('unknown').textContent.includes('flibbertigibbetzz')",
        timeout=15000,
    )
    assert "joy" in viewer.page.locator("#understood").inner_text()
    assert "joy" not in viewer.page.locator("#unknown").inner_text()
    assert viewer.errors == []


def test_params_controls_reach_the_engine(viewer: Page) -> None:
    viewer.page.locator("#k").evaluate(
        "e => { e.value = '4'; e.dispatchEvent(new Event('change')); }"
    )
    viewer.page.wait_for_timeout(300)
    viewer.say("joy")
    viewer.page.wait_for_function(
        "() => { const a = window.kanseiViewer.state.lastAnalysis; "
        "return a && a.params && a.params.k === 4; }",
        timeout=15000,
    )
    assert viewer.page.locator("#k-out").inner_text() == "4"
    assert not viewer.page.locator("#epsilon").is_visible()
    viewer.page.select_option("#removal", "fixed")
    assert viewer.page.locator("#epsilon").is_visible()
    viewer.page.fill("#epsilon", "30")
    viewer.page.locator("#epsilon").dispatch_event("change")
    viewer.page.wait_for_timeout(300)
    viewer.say("joy merry")
    viewer.page.wait_for_function(
        "() => { const a = window.kanseiViewer.state.lastAnalysis; return a && a.params"
        " && a.params.removal === 'fixed' && a.params.epsilon === 30; }",
        timeout=15000,
    )
    viewer.page.locator("#k").evaluate(
        "e => { e.value = '10'; e.dispatchEvent(new Event('change')); }"
    )
    viewer.page.select_option("#removal", "mean")
    assert viewer.errors == []
    assert viewer.page.locator("#message").inner_text() == ""  # no bad_params error


def test_intensity_slider_scales_the_expression(viewer: Page) -> None:
    def peak_au12(text: str) -> float:
        viewer.page.wait_for_function(
            "() => Object.entries(window.kanseiViewer.state.au)"
            ".every(([k, v]) => k === 'AU45' || v < 0.05)",
            timeout=30000,
        )
        viewer.say(text)
        viewer.page.wait_for_function(
            f"() => (window.kanseiViewer.state.lastAnalysis || {{}}).text === {text!r}"
        )
        return float(
            viewer.page.evaluate(
                """() => new Promise(resolve => {
                    let top = 0; const start = performance.now();
                    (function poll() {
                        top = Math.max(top, window.kanseiViewer.state.au.AU12);
                        if (performance.now() - start > 1500) resolve(top);
                        else requestAnimationFrame(poll);
                    })();
                })"""
            )
        )

    full = peak_au12("joy")
    viewer.page.locator("#intensity").evaluate(
        "e => { e.value = '0.3'; e.dispatchEvent(new Event('input')); }"
    )
    assert viewer.page.locator("#intensity-out").inner_text() == "0.3"
    soft = peak_au12("joy joy")
    assert 0 < soft < 0.6 * full


def test_bad_frames_never_freeze_the_viewer(viewer: Page) -> None:
    bad = [
        "not json at all",
        "[1, 2, 3]",
        "null",
        json.dumps({"type": "frame"}),
        json.dumps({"type": "frame", "au": "AU12"}),
        json.dumps(
            {
                "type": "frame",
                "au": {"AU12": 9.0, "AU06": -3, "AU99": 1, "AU01": "x"},
                "emotions": {"happiness": 7, "anger": None},
            }
        ),
        '{"type": "frame", "au": {"AU12": NaN}}',
        json.dumps({"type": "mystery"}),
        json.dumps({"type": "analysis", "words": "joy", "unknown": 5}),
        json.dumps({"type": "hello", "au_names": [1, None], "emotions": "x"}),
    ]
    for message in bad:
        viewer.page.evaluate("m => window.kanseiViewer.handleMessage(m)", message)
    au = viewer.state("au")
    assert set(au) == set(AU_NAMES)
    assert all(0.0 <= v <= 1.0 for v in au.values())
    assert viewer.state("badMessages") >= 5
    # still alive: frames from the server keep arriving and the canvas keeps being drawn
    viewer.wait_frames(10)
    # and the draw loop is still running: an injected frame is drawn (dirty flag consumed)
    viewer.page.evaluate(
        "() => { window.kanseiViewer.handleMessage(JSON.stringify("
        "{type: 'frame', au: {AU45: 1}, emotions: {}})); }"
    )
    viewer.page.wait_for_function("() => window.kanseiViewer.state.dirty === false")
    assert viewer.errors == []


def test_a_pose_that_draws_the_same_picture_is_not_drawn_again(viewer: Page) -> None:
    """A point moved less than a quarter of a device pixel, an overlay changed by less than
    one level of 8-bit alpha: the same picture; a quarter of a pixel or a level more: not."""
    same = viewer.page.evaluate(
        """() => {
          const F = window.KanseiFace, model = window.kanseiViewer.state.model;
          const scale = F.scaleOf(document.getElementById("face"), model);
          const base = F.pose(model, {AU12: 0.5});
          const moved = (dx, name) => {
            const p = F.pose(model, {AU12: 0.5});
            const key = name || Object.keys(p.pts)[0];
            p.pts[key][0] += dx / scale;
            return F.samePicture(p, base, scale);
          };
          const faded = (dv) => {
            const p = F.pose(model, {AU12: 0.5});
            const key = Object.keys(p.overlays)[0];
            p.overlays[key] += dv;
            return F.samePicture(p, base, scale);
          };
          const last = Object.keys(base.pts).at(-1);
          return [F.samePicture(base, base, scale), moved(0.2), moved(0.2, last),
                  moved(F.SAME_PIXELS * 1.01), moved(-0.3, last),
                  faded(0.5 / 255), faded(1.01 / 255),
                  F.samePicture(base, null, scale)];
        }"""
    )
    assert same == [True, True, True, False, False, True, False, False]


def test_a_face_at_rest_is_drawn_only_when_its_picture_changes(full_viewer: Page) -> None:
    """At rest the face still drifts (head, gaze) by hundredths of a pixel a frame: some
    frames are kept as they were; a frame that changes the picture is drawn at once."""
    viewer = full_viewer
    viewer.wait_frames(5)
    before = viewer.page.evaluate(
        "() => { const s = window.kanseiViewer.state; return [s.frames, s.draws, s.kept]; }")
    viewer.wait_frames(90)
    after = viewer.page.evaluate(
        "() => { const s = window.kanseiViewer.state; return [s.frames, s.draws, s.kept]; }")
    frames, draws, kept = (a - b for a, b in zip(after, before, strict=True))
    assert kept > 0, (frames, draws, kept)
    assert draws + kept <= frames + 1, (frames, draws, kept)
    # the drawn pose is never a quarter pixel from what the frames say
    assert viewer.page.evaluate(
        """() => { const F = window.KanseiFace, s = window.kanseiViewer.state;
          const scale = F.scaleOf(document.getElementById("face"), s.model);
          return s.dirty || F.samePicture(F.pose(s.model, s.au, s.motion), s.drawn, scale); }""")
    # a blink changes the picture: drawn at the next animation frame, and on the canvas
    shown = viewer.canvas()
    drawn = viewer.state("draws")
    viewer.page.evaluate(
        "() => { window.kanseiViewer.handleMessage(JSON.stringify("
        "{type: 'frame', au: {AU45: 1}, emotions: {}})); }")
    viewer.page.wait_for_function(f"() => window.kanseiViewer.state.draws > {drawn}")
    assert changed_pixels(shown, viewer.canvas()) > 100
    assert viewer.errors == []


def test_transparent_mode_shows_only_the_face(browser: Any, server: Server) -> None:
    page = Page(browser, server.url + "?transparent=1", viewport={"width": 500, "height": 600})
    try:
        img = page.canvas()
        assert img.shape[2] == 4
        alpha = img[:, :, 3]
        assert alpha[0, 0] == 0 and alpha[-1, -1] == 0  # corners: transparent
        assert alpha[img.shape[0] // 2, img.shape[1] // 2] == 255  # the face: opaque
        assert (alpha == 0).mean() > 0.2
        assert not page.page.locator("#panel").is_visible()
        assert not page.page.locator("#status").is_visible()
        bg = page.page.evaluate("() => getComputedStyle(document.body).backgroundColor")
        assert bg in ("rgba(0, 0, 0, 0)", "transparent")
        assert page.errors == []
    finally:
        page.close()


def test_canvas_follows_window_size_and_pixel_ratio(browser: Any, server: Server) -> None:
    page = Page(browser, server.url, viewport={"width": 420, "height": 900}, device_scale_factor=2)
    try:
        size = page.page.evaluate(
            "() => { const c = document.getElementById('face');"
            " const r = c.getBoundingClientRect(); return [c.width, c.height, r.width, r.height]; }"
        )
        assert size[0] == round(size[2] * 2) and size[1] == round(size[3] * 2)
        page.page.set_viewport_size({"width": 1200, "height": 500})
        page.page.wait_for_function(
            "() => { const c = document.getElementById('face');"
            " return c.width === Math.round(c.getBoundingClientRect().width * 2); }"
        )
        assert page.errors == []
    finally:
        page.close()


def test_javascript_face_matches_the_python_face(viewer: Page) -> None:
    """Both renderers pose the one model identically (so they cannot drift apart)."""
    model = default_model()
    rng = np.random.default_rng(7)
    for _ in range(3):
        levels = rng.uniform(-0.2, 1.2, len(AU_NAMES))
        au = {name: float(v) for name, v in zip(AU_NAMES, levels, strict=True)}
        js = viewer.page.evaluate(
            "au => window.KanseiFace.pose(window.kanseiViewer.state.model, au)", au
        )
        py = model.pose(au)
        for name, (x, y) in py.points.items():
            assert js["pts"][name] == pytest.approx([x, y], abs=1e-9)
        assert js["overlays"] == pytest.approx(dict(py.overlays), abs=1e-9)
    pts = rng.uniform(-1, 1, (5, 2))
    for closed in (False, True):
        js_curve = viewer.page.evaluate(
            "([p, c]) => window.KanseiFace.sampleCurve(p, c, true, 8)", [pts.tolist(), closed]
        )
        np.testing.assert_allclose(
            js_curve, sample_curve(pts, closed=closed, smooth=True, samples=8), atol=1e-12
        )


def test_viewer_reconnects_after_a_server_restart(browser: Any) -> None:
    first = Server()
    port = first.port
    page = Page(browser, first.url, viewport=SMALL)
    try:
        first.stop()
        # The class and the text read at one moment: the next attempt soon says "connecting".
        status = page.page.wait_for_function(
            "() => { const s = document.getElementById('status');"
            " return s.classList.contains('disconnected') && s.innerText; }",
            timeout=15000,
        ).json_value()
        assert "retrying" in status
        second = Server(port)
        try:
            page.page.wait_for_function(
                "() => window.kanseiViewer.state.connects >= 2", timeout=30000
            )
            page.wait_frames(10)
            assert page.page.locator("#status").get_attribute("class") == "status connected"
            page.say("joy merry")
            page.page.wait_for_function(
                "() => document.getElementById('understood').textContent.includes('joy')",
                timeout=15000,
            )
        finally:
            second.stop()
    finally:
        page.close()
        first.stop()


@pytest.mark.parametrize(
    "au",
    [
        {},
        {"AU06": 1.0, "AU12": 1.0},
        {"AU01": 1.0, "AU04": 1.0, "AU15": 1.0},
        {"AU09": 1.0, "AU25": 0.6, "AU45": 1.0},
    ],
)
def test_canvas_and_opencv_draw_the_same_face(viewer: Page, au: dict[str, float]) -> None:
    from streamer.face.render import render_face

    url = viewer.page.evaluate(
        "au => { const c = document.createElement('canvas'); c.width = 256; c.height = 256;"
        " const s = window.kanseiViewer.state;"
        " window.KanseiFace.drawFace(c.getContext('2d'), s.model, au, s.model.background);"
        " return c.toDataURL('image/png'); }",
        au,
    )
    js = cv2.imdecode(
        np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8), cv2.IMREAD_COLOR
    )
    py = render_face(au, (256, 256))
    d = np.abs(js.astype(np.int16) - py.astype(np.int16)).sum(axis=2)
    assert d.mean() < 4.0  # anti-aliasing differs by a fraction of a pixel, nothing more
    assert (d > 100).mean() < 0.01
    other = render_face({"AU12": 1.0, "AU26": 1.0}, (256, 256))  # the check can fail
    assert np.abs(js.astype(np.int16) - other.astype(np.int16)).sum(axis=2).mean() > d.mean()
