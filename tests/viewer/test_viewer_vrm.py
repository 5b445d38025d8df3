"""The VRM face style (web_viewer/avatar.js) in a real Chromium (software GL) against a real
`kansei serve --avatar`, with a VRM the suite builds itself (tests/fixtures/vrm_builder.py)."""

from __future__ import annotations

import base64
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from fixtures.browsers import GL_ARGS, launch
from fixtures.vrm_builder import build_vrm, glb
from playwright import sync_api as playwright_api
from test_viewer_browser import Page, Server
from test_viewer_faces import axe_violations

# The mouth of the test face (vrm_builder._geometry): 0.03 m below the head bone.
MOUTH = (0.0, 0.9 + 0.1 + 0.15 + 0.2 + 0.1 + 0.05 - 0.08, 0.1)
NOT_A_VRM = "is not a VRM model"
TOO_LARGE = "a VRM model may be at most 64 MB"
LOADED = "() => window.kanseiAvatar && window.kanseiAvatar.state.loaded"
ERROR = "() => window.kanseiAvatar && window.kanseiAvatar.state.error"


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("vrm") / "test-face.vrm"
    path.write_bytes(build_vrm("1.0"))
    return path


@pytest.fixture(scope="module")
def server(model: Path) -> Iterator[Server]:
    srv = Server(0, "--avatar", str(model))
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def config_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The plain server's config directory: where dropped models are kept."""
    return tmp_path_factory.mktemp("config")


@pytest.fixture(scope="module")
def plain_server(config_dir: Path) -> Iterator[Server]:
    srv = Server(env={"KANSEI_CONFIG_DIR": str(config_dir)})
    yield srv
    srv.stop()


def kept_files(config_dir: Path) -> list[str]:
    folder = config_dir / "avatars"
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with playwright_api.sync_playwright() as p:
        b = launch(p.chromium, GL_ARGS)
        yield b
        b.close()


#: The render rate of the avatar pages whose tests time nothing: SwiftShader at the full
#: 60 renders a second costs Chromium ~1.35 of a core while the page is open, at 15 ~0.46.
#: wait_expression's 300 ms still spans four renders.
CAPPED = 15
#: The avatar pages' size. Small: SwiftShader draws every pixel on the (shared) CPU.
AVATAR_VIEWPORT = {"width": 760, "height": 480}


def capped(url: str, fps: int | None = CAPPED) -> str:
    """``url`` with the avatar's render rate capped at ``fps`` (None: the full rate)."""
    if fps is None:
        return url
    return f"{url}{'&' if '?' in url else '?'}fps={fps}"


def open_avatar(browser: Any, url: str, fps: int | None = CAPPED) -> Page:
    page = Page(browser, capped(url, fps), viewport=AVATAR_VIEWPORT)
    try:
        page.page.wait_for_function(LOADED, timeout=60000)
    except playwright_api.TimeoutError:
        # Say how far the page got (its own status line, console errors, frames drawn):
        # a load that stalls under a busy machine and one that broke read differently.
        state = page.page.evaluate(
            "() => [window.kanseiAvatar && window.kanseiAvatar.state,"
            " window.kanseiViewer && window.kanseiViewer.state.frames]")
        page.close()
        raise AssertionError(f"the avatar did not load in 60 s: {state}; "
                             f"console errors: {page.errors}") from None
    return page


def mouth_shot(page: Page) -> np.ndarray:
    x, y = page.page.evaluate(f"() => window.kanseiAvatar.project{MOUTH}")
    clip = {"x": x - 60, "y": y - 40, "width": 120, "height": 80}
    png = page.page.screenshot(clip=clip)
    return cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)


def differs(a: np.ndarray, b: np.ndarray) -> int:
    return int((np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2) > 40).sum())


def wait_expression(page: Page, condition: str) -> None:
    page.page.wait_for_function(
        f"() => {{ const e = window.kanseiAvatar.expressions; return {condition}; }}",
        timeout=20000)
    page.page.wait_for_timeout(300)  # a render or two with the values


def test_the_server_avatar_loads_and_words_move_its_expressions(browser: Any,
                                                                server: Server) -> None:
    page = open_avatar(browser, server.url)
    try:
        state = page.page.evaluate("() => window.kanseiAvatar.state")
        assert state["version"] == "1.0" and state["name"] == "test-face"
        assert page.page.locator("#avatar").is_visible()
        assert not page.page.locator("#face").is_visible()
        wait_expression(page, "e.happy !== undefined && e.happy < 0.05 && e.sad < 0.05")
        neutral = mouth_shot(page)
        page.say("joy merry")
        wait_expression(page, "e.happy > 0.5")
        morphs = page.page.evaluate("() => window.kanseiAvatar.morphs()")
        assert morphs["happy"] > 0.5 and morphs["sad"] < 0.1
        joy = mouth_shot(page)
        page.say("sorrow dark")
        wait_expression(page, "e.sad > 0.4 && e.happy < 0.2")
        morphs = page.page.evaluate("() => window.kanseiAvatar.morphs()")
        assert morphs["sad"] > 0.4 and morphs["happy"] < 0.2
        sorrow = mouth_shot(page)
        area = neutral.shape[0] * neutral.shape[1]
        assert differs(neutral, joy) > 0.02 * area
        assert differs(joy, sorrow) > 0.02 * area
        assert page.errors == []
    finally:
        page.close()


def test_spoken_words_move_the_mouth_shapes_and_the_eyes_blink(browser: Any,
                                                               server: Server) -> None:
    page = open_avatar(browser, server.url)
    try:
        page.page.check("#speak")
        page.say("hello everyone, welcome to the stream, how are you all doing today")
        wait_expression(page, "Math.max(e.aa, e.ih, e.ou, e.ee, e.oh) > 0.3")
        # The mouth shapes change every few frames: the morphs are read as they move.
        page.page.wait_for_function(
            "() => { const m = window.kanseiAvatar.morphs(); "
            "return Math.max(m.aa, m.ih, m.ou, m.ee, m.oh) > 0.3; }", timeout=20000, polling=20)
        # The engine blinks every few seconds (AU45): the rig's blink closes the lids.
        page.page.wait_for_function("() => window.kanseiAvatar.morphs().blink > 0.3",
                                    timeout=30000, polling=20)
        assert page.errors == []
    finally:
        page.close()


def test_perfect_sync_models_move_by_the_arkit_rig(browser: Any, tmp_path: Path) -> None:
    path = tmp_path / "sync.vrm"
    path.write_bytes(build_vrm("1.0", perfect_sync=True))
    srv = Server(0, "--avatar", str(path), "--avatar-rig", "arkit")
    try:
        page = open_avatar(browser, srv.url)
        try:
            page.say("joy merry")
            # MouthSmileLeft (the rig) reaches the model's mouthSmileLeft; MouthSmileRight
            # is spelt as the rig spells it.
            wait_expression(page, "e.mouthSmileLeft > 0.3 && e.MouthSmileRight > 0.3")
            assert page.page.evaluate("() => window.kanseiAvatar.morphs().happy") > 0.3
            assert "happy" not in page.page.evaluate("() => window.kanseiAvatar.expressions")
            assert page.errors == []
        finally:
            page.close()
    finally:
        srv.stop()


def test_the_head_bone_follows_the_frames(browser: Any, server: Server) -> None:
    page = open_avatar(browser, server.url)
    try:
        # The page applies what the frame says; with the live frames stopped (the socket
        # dropped without a reconnect), a frame with a turned head turns the bone.
        page.page.evaluate("""() => { const s = window.kanseiViewer.state;
            const socket = s.socket; s.socket = null; socket.close(); }""")
        page.page.wait_for_timeout(300)
        page.page.evaluate("""() => window.dispatchEvent(new CustomEvent('kansei:message',
            {detail: {type: 'frame', avatar: {}, head: {yaw: 20, pitch: 0, roll: 0},
                      gaze: {yaw: 10, pitch: 0}}}))""")
        # The next render applies it (whenever that is on a loaded machine).
        page.page.wait_for_function(
            "() => Math.abs(window.kanseiAvatar.bone('head') - 20 * 2 / 3) < 0.01",
            timeout=20000)  # the neck takes a third
        assert page.page.evaluate("() => window.kanseiAvatar.lookAt()") == pytest.approx(
            [10, 0], abs=0.01)
    finally:
        page.close()


def test_the_avatar_loads_when_its_script_runs_after_the_servers_hello(
        browser: Any, server: Server) -> None:
    # On a busy machine the avatar module can run after the WebSocket's hello came; it
    # loaded nothing then, for good (seen as a 60 s load timeout in a loaded suite run).
    context = browser.new_context(viewport=AVATAR_VIEWPORT)
    try:
        page = context.new_page()
        held: list[Any] = []
        page.route("**/avatar.js", held.append)
        page.goto(capped(server.url), wait_until="commit")
        page.wait_for_function("() => window.kanseiViewer && window.kanseiViewer.state.hello")
        assert len(held) == 1
        held[0].continue_()
        page.wait_for_function(LOADED, timeout=60000)
        assert page.evaluate("() => window.kanseiAvatar.state.error") is None
    finally:
        context.close()


def test_slow_frames_lower_the_render_rate_and_never_freeze(browser: Any,
                                                            server: Server) -> None:
    page = open_avatar(browser, server.url, fps=None)  # the rate is what it tests
    try:
        # The first frames (shaders compiling) may have stepped the rate down; cheap frames
        # bring it back to full.
        page.page.wait_for_function("() => window.kanseiAvatar.state.level === 0",
                                    timeout=20000)
        # Every update now costs 25 ms of the page's time (a heavy model on a slow machine).
        page.page.evaluate("""() => { const vrm = window.kanseiAvatar.model();
            const update = vrm.update.bind(vrm);
            vrm.update = (dt) => { const end = performance.now() + 25;
                                   while (performance.now() < end); update(dt); }; }""")
        page.page.wait_for_function("() => window.kanseiAvatar.state.level >= 2",
                                    timeout=20000)
        frames = page.page.evaluate("() => window.kanseiAvatar.state.frames")
        page.page.wait_for_function(
            f"() => window.kanseiAvatar.state.frames >= {frames + 5}", timeout=20000)
        page.say("joy merry")  # and it still follows the words
        wait_expression(page, "e.happy > 0.5")
        assert page.errors == []
    finally:
        page.close()


def test_the_render_rate_can_be_capped(browser: Any, server: Server) -> None:
    page = open_avatar(browser, f"{server.url}?fps=4", fps=None)
    try:
        start = page.page.evaluate("() => [window.kanseiAvatar.state.frames, performance.now()]")
        page.page.wait_for_timeout(3000)
        end = page.page.evaluate("() => [window.kanseiAvatar.state.frames, performance.now()]")
        rate = (end[0] - start[0]) / (end[1] - start[1]) * 1000
        assert 0 < rate <= 4.5
    finally:
        page.close()


def drop(page: Page, name: str, script: str) -> None:
    """Drop a file made in the page by ``script`` (an expression giving a BlobPart array)."""
    page.page.evaluate(f"""async () => {{
        const dt = new DataTransfer();
        dt.items.add(new File(await ({script}), {json.dumps(name)}));
        window.dispatchEvent(new DragEvent('drop', {{dataTransfer: dt, cancelable: true}}));
    }}""")


def message(page: Page) -> str:
    page.page.wait_for_function(ERROR, timeout=20000)
    text = str(page.page.locator("#avatar-message").inner_text())
    assert page.page.locator("#avatar-alert").inner_text() == text  # over the stage too
    return text


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode()


@pytest.mark.parametrize("payload", [b"just some text, not a model",
                                     glb({"asset": {"version": "2.0"}}, b"")])
def test_a_file_that_is_not_a_vrm_says_so(browser: Any, plain_server: Server,
                                          config_dir: Path, payload: bytes) -> None:
    page = Page(browser, plain_server.url, viewport=AVATAR_VIEWPORT)
    try:
        page.page.set_input_files("#avatar-file", files=[
            {"name": "notes.vrm", "mimeType": "application/octet-stream", "buffer": payload}])
        text = message(page)  # the server's check, its one line
        assert NOT_A_VRM in text and "notes.vrm" in text and "VRoid Studio" in text
        assert not page.page.evaluate("() => window.kanseiAvatar.state.loaded")
    finally:
        page.close()
    assert "notes.vrm" not in kept_files(config_dir)
    assert not [f for f in kept_files(config_dir) if f.endswith(".part")]


def test_an_oversize_file_says_so(browser: Any, plain_server: Server,
                                  config_dir: Path) -> None:
    page = Page(browser, plain_server.url, viewport=AVATAR_VIEWPORT)
    try:
        drop(page, "huge.vrm", "[new Uint8Array(64 * 1024 * 1024 + 1)]")
        text = message(page)
        assert TOO_LARGE in text and "huge.vrm" in text
    finally:
        page.close()
    assert "huge.vrm" not in kept_files(config_dir)


def drop_model(page: Any, model: Path, name: str) -> None:
    page.evaluate(f"""() => {{
        const bytes = Uint8Array.from(atob({json.dumps(b64(model.read_bytes()))}),
                                      (c) => c.charCodeAt(0));
        const dt = new DataTransfer();
        dt.items.add(new File([bytes], {json.dumps(name)}));
        window.dispatchEvent(new DragEvent('drop', {{dataTransfer: dt, cancelable: true}}));
    }}""")


def test_a_dropped_model_is_kept_in_the_config_directory_for_next_time(
        browser: Any, plain_server: Server, config_dir: Path, model: Path) -> None:
    context = browser.new_context(viewport=AVATAR_VIEWPORT)
    try:
        first = context.new_page()
        first.goto(capped(plain_server.url))
        drop_model(first, model, "My Model.vrm")
        first.wait_for_function(LOADED, timeout=60000)
        first.wait_for_function("() => window.kanseiAvatar.state.message.includes("
                                "'?avatar=My-Model')", timeout=20000)
        kept = config_dir / "avatars" / "My-Model.vrm"
        assert kept.read_bytes() == model.read_bytes()
        assert "avatar=My-Model" in first.url, "a reload shows it again"
        errors: list[str] = []
        first.on("pageerror", lambda e: errors.append(str(e)))
        first.reload()
        first.wait_for_function(LOADED, timeout=60000)
        assert first.evaluate("() => window.kanseiAvatar.state.name") == "My-Model"
        assert errors == []
    finally:
        context.close()
    # Kept by the server, not the browser: another browser profile (OBS's) finds it too.
    page = open_avatar(browser, f"{plain_server.url}?avatar=My-Model")
    try:
        assert page.page.evaluate("() => window.kanseiAvatar.state.name") == "My-Model"
    finally:
        page.close()


def test_the_control_page_keeps_a_dropped_model_and_refuses_what_is_not_one(
        browser: Any, plain_server: Server, config_dir: Path, model: Path) -> None:
    page = Page(browser, f"{plain_server.url}control", wait_frames=0)
    try:
        drop_model(page.page, model, "stage_two.vrm")
        out = page.page.locator("#avatar-message")
        out.get_by_role("link", name="/?avatar=stage_two").wait_for(timeout=20000)
        assert "kept in your config folder" in out.inner_text()
        assert (config_dir / "avatars" / "stage_two.vrm").read_bytes() == model.read_bytes()
        page.page.set_input_files("#avatar-file", files=[
            {"name": "photo.vrm", "mimeType": "image/png", "buffer": b"\x89PNG not a model"}])
        page.page.wait_for_function("() => document.querySelector('#avatar-message')"
                                    ".classList.contains('error')", timeout=20000)
        assert NOT_A_VRM in out.inner_text() and "photo.vrm" in out.inner_text()
        assert page.page.evaluate("() => window.kanseiControl.state.avatar.error")
    finally:
        page.close()
    assert "photo.vrm" not in kept_files(config_dir)


def test_a_model_kept_in_the_config_directory_is_picked_by_name(
        browser: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    config = tmp_path / "config"
    (config / "avatars").mkdir(parents=True)
    (config / "avatars" / "stage.vrm").write_bytes(build_vrm("0.0"))
    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(config))
    srv = Server()
    try:
        page = open_avatar(browser, f"{srv.url}?avatar=stage")
        try:
            state = page.page.evaluate("() => window.kanseiAvatar.state")
            assert state["name"] == "stage" and state["version"] == "0.x"
            assert page.errors == []
        finally:
            page.close()
    finally:
        srv.stop()


def test_vrm_0x_models_load_too(browser: Any, plain_server: Server) -> None:
    page = Page(browser, capped(plain_server.url), viewport=AVATAR_VIEWPORT)
    try:
        page.page.set_input_files("#avatar-file", files=[
            {"name": "old.vrm", "mimeType": "model/gltf-binary", "buffer": build_vrm("0.0")}])
        page.page.wait_for_function(LOADED, timeout=60000)
        assert page.page.evaluate("() => window.kanseiAvatar.state.version") == "0.x"
        page.say("joy merry")
        # VRM 0.x's Joy is three-vrm's happy: the vrm1 rig's names reach it.
        wait_expression(page, "e.happy > 0.5")
        assert page.errors == []
    finally:
        page.close()


def test_transparent_background_and_framing(browser: Any, server: Server) -> None:
    shots = {}
    for framing in ("face", "full"):
        page = open_avatar(browser, f"{server.url}?transparent=1&framing={framing}")
        try:
            png = page.page.locator("#avatar").screenshot(omit_background=True)
            shots[framing] = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)
            assert page.errors == []
        finally:
            page.close()
    face, full = shots["face"], shots["full"]
    assert face.shape[2] == 4
    assert face[5, 5, 3] == 0 and full[5, 5, 3] == 0  # the corners show what is behind
    # The face fills more of the picture framed on the face than framed in full.
    assert (face[:, :, 3] > 0).mean() > 3 * (full[:, :, 3] > 0).mean()


def test_axe_finds_no_accessibility_violations_with_an_avatar(browser: Any,
                                                              server: Server) -> None:
    page = open_avatar(browser, server.url)
    try:
        assert axe_violations(page) == []
    finally:
        page.close()


