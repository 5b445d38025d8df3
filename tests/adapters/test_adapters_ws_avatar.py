"""The viewer's VRM models over real loopback sockets: /avatar/current.vrm and the kept
ones, the Origin rule, the size and kind checks, and the avatar rig's values in each frame."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest
from conftest import ROOT
from fixtures.vrm_builder import build_vrm, glb
from test_adapters_ws import _frames, _get, _of, running
from websockets.asyncio.client import connect

from adapters.avatars import AVATAR_MAX_BYTES, avatar_table, check_avatar, vrm_version
from adapters.ws_server import SPEC
from streamer.contract.frame import TextEvent
from streamer.errors import ConfigError
from streamer.pipeline import Pipeline


@pytest.fixture
def model(tmp_path: Path) -> Path:
    path = tmp_path / "My Model.vrm"
    path.write_bytes(build_vrm("1.0"))
    return path


def test_vrm_version_reads_the_extension() -> None:
    assert vrm_version(build_vrm("1.0")) == "1.0"
    assert vrm_version(build_vrm("0.0")) == "0.x"
    assert vrm_version(glb({"asset": {"version": "2.0"}}, b"")) is None
    assert vrm_version(b"glTF" + b"\xff" * 100) is None
    assert vrm_version(b"") is None


def test_a_bad_avatar_is_one_line_with_the_fix(tmp_path: Path) -> None:
    text = tmp_path / "notes.vrm"
    text.write_text("not a model")
    with pytest.raises(ConfigError, match=r"not a VRM model .* VRoid Studio"):
        check_avatar(text)
    huge = tmp_path / "huge.vrm"
    with huge.open("wb") as f:
        f.write(build_vrm("1.0"))
        f.truncate(AVATAR_MAX_BYTES + 1)  # sparse: nothing is written
    with pytest.raises(ConfigError, match="at most 64 MB"):
        check_avatar(huge)
    with pytest.raises(ConfigError, match=r"give the path of a \.vrm file"):
        check_avatar(tmp_path / "missing.vrm")
    with pytest.raises(ConfigError, match="must be a VRM model file"):
        SPEC.also[0].option("avatar").check("face.png", "--avatar")  # [viewer]


def test_kept_models_are_listed_by_safe_names_only(tmp_path: Path, model: Path) -> None:
    kept = tmp_path / "avatars"
    kept.mkdir()
    for name in ("alice.vrm", "bob_2.vrm", "bad name.vrm", "current.vrm", "x.glb"):
        (kept / name).write_bytes(b"x")
    table = avatar_table(model, kept)
    assert sorted(table) == ["/avatar/alice.vrm", "/avatar/bob_2.vrm", "/avatar/current.vrm"]


async def test_the_model_is_served_with_the_origin_rule(pipeline: Pipeline, model: Path,
                                                        tmp_path: Path) -> None:
    kept = tmp_path / "avatars"
    kept.mkdir()
    (kept / "second.vrm").write_bytes(build_vrm("0.0"))
    async with running(pipeline, avatar=model, avatars_dir=kept) as (_, server):
        async with connect(server.ws_url) as ws:
            hello = json.loads(await ws.recv())
        assert hello["avatar"] == {"name": "My-Model", "url": "/avatar/current.vrm"}
        assert "avatar: My Model.vrm in the viewer (rig vrm1)" in SPEC.describe(server)
        assert hello["avatars"] == ["second"]
        status, kind, body = await asyncio.to_thread(_get, server.http_url + "avatar/current.vrm")
        assert status == 200 and kind == "model/gltf-binary" and body == model.read_bytes()
        status, _, body = await asyncio.to_thread(_get, server.http_url + "avatar/second.vrm")
        assert status == 200 and vrm_version(body) == "0.x"
        status, _, _ = await asyncio.to_thread(_get, server.http_url + "avatar/other.vrm")
        assert status == 404
        request = urllib.request.Request(server.http_url + "avatar/current.vrm",
                                         headers={"Origin": "http://evil.example"})
        status, _, _ = await asyncio.to_thread(_get, request)  # type: ignore[arg-type]
        assert status == 403
        # Replaced on disk by something else: refused when asked for, with the reason.
        model.write_text("not a model any more")
        status, _, body = await asyncio.to_thread(_get, server.http_url + "avatar/current.vrm")
        assert status == 404 and b"not a VRM model" in body


async def test_a_server_without_an_avatar_says_none(pipeline: Pipeline) -> None:
    async with running(pipeline) as (_, server):
        async with connect(server.ws_url) as ws:
            hello = json.loads(await ws.recv())
        assert hello["avatar"] is None and hello["avatars"] == []
        status, _, body = await asyncio.to_thread(_get, server.http_url + "avatar/current.vrm")
        assert status == 404 and b"--avatar" in body


@pytest.mark.parametrize(("rig", "joy"), [("vrm1", "happy"), ("vrm0", "Joy")])
async def test_frames_carry_the_avatar_rig(pipeline: Pipeline, rig: str, joy: str) -> None:
    async with running(pipeline, avatar_rig=rig) as (engine, server), \
            connect(server.ws_url) as ws:
        engine.submit(TextEvent("joy merry", source="test"))
        frames = _of(await _frames(ws, 1.5), "frame")
    assert frames and all(set(f["avatar"]) == set(server.rig.names) for f in frames)
    assert max(f["avatar"][joy] for f in frames) > 0.5
    # The values are the rig's, as the VMC output computes them (one source).
    assert frames[-1]["avatar"][joy] == pytest.approx(frames[-1]["emotions"]["happiness"],
                                                      abs=1e-3)




def test_kansei_serve_refuses_a_bad_avatar_at_start_in_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "notes.vrm"
    bad.write_text("not a model")
    proc = subprocess.run([sys.executable, "-m", "streamer", "serve", "--ws", "127.0.0.1:0",
                           "--avatar", str(bad)], capture_output=True, text=True, timeout=120,
                          cwd=ROOT)
    assert proc.returncode != 0
    assert proc.stderr.strip().splitlines()[-1] == (
        f"kansei: error: --avatar {bad}: not a VRM model (no VRMC_vrm or VRM extension) — "
        "export it as .vrm from VRoid Studio or UniVRM")
