"""Stills and clips: the files ffprobe sees, and `kansei render` as a user runs it."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from streamer.animation import Animator, Target
from streamer.errors import ConfigError, RecordingError
from streamer.face.render import render_face
from streamer.face.video import DEFAULT_TAIL, ClipSpec, clip_states, write_clip, write_still

FFPROBE = "/usr/bin/ffprobe"
HAPPY = Target.make({"AU06": 1.0, "AU12": 1.0}, {"happiness": 1.0})


def probe(path: Path) -> dict:
    out = subprocess.run(
        [
            FFPROBE,
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-count_frames",
            "-show_entries",
            "stream=codec_name,width,height,r_frame_rate,nb_read_frames",
            "-of",
            "json",
            str(path),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout)["streams"][0]


def expected_frames(target: Target, fps: float) -> int:
    animator = Animator()
    animator.trigger(target, 0.0)
    return math.floor((animator.busy_until + DEFAULT_TAIL) * fps) + 1


@pytest.mark.parametrize(("suffix", "codec"), [(".mp4", "mpeg4"), (".avi", "mjpeg")])
def test_clip_has_the_envelope_frames_at_the_rate(tmp_path: Path, suffix: str, codec: str) -> None:
    out = tmp_path / f"clip{suffix}"
    spec = ClipSpec(size=(96, 80), fps=24.0, supersample=1)
    written = write_clip(clip_states(HAPPY, spec.fps), out, spec)
    assert written == expected_frames(HAPPY, 24.0)
    info = probe(out)
    assert info["codec_name"] == codec
    assert (info["width"], info["height"]) == (96, 80)
    assert info["r_frame_rate"] == "24/1"
    assert int(info["nb_read_frames"]) == written


def test_clip_starts_neutral_and_peaks_happy(tmp_path: Path) -> None:
    states = list(clip_states(HAPPY, 30.0))
    peak = max(states, key=lambda s: s.au["AU12"])
    assert states[0].au["AU12"] == pytest.approx(0.0, abs=0.05)
    assert peak.au["AU12"] > 0.9
    assert states[-1].au["AU12"] < 0.05  # the tail is after release


def test_still_is_the_rendered_face(tmp_path: Path) -> None:
    out = write_still(HAPPY.au, tmp_path / "face.png", ClipSpec(size=(128, 128)))
    assert np.array_equal(cv2.imread(str(out)), render_face(HAPPY.au, (128, 128)))


def test_unwritable_and_unknown_outputs_are_clear(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="cannot open a mp4v video writer"):
        write_clip([], tmp_path / "no" / "such" / "dir.mp4")
    with pytest.raises(ConfigError, match="unknown video type"):
        write_clip([], tmp_path / "clip.gif")
    with pytest.raises(RecordingError, match="cannot write"):
        write_still({}, tmp_path / "missing" / "face.png")
    with pytest.raises(ConfigError, match="fps"):
        clip_states(HAPPY, 0.0)
    with pytest.raises(ConfigError, match="fps"):
        write_clip([], tmp_path / "clip.mp4", ClipSpec(fps=-3.0))
    assert not (tmp_path / "clip.mp4").exists()


def kansei(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "streamer", *args], capture_output=True, text=True, timeout=300
    )


def test_cli_renders_explicit_aus_as_png_and_video(tmp_path: Path) -> None:
    png = tmp_path / "face.png"
    result = kansei("render", "--au", "6+12", "-o", str(png), "--size", "160x120")
    assert result.returncode == 0, result.stderr
    assert np.array_equal(cv2.imread(str(png)), render_face(HAPPY.au, (160, 120)))
    clip = tmp_path / "face.avi"
    result = kansei("render", "--au", "AU45=1", "-o", str(clip), "--size", "64", "--fps", "20")
    assert result.returncode == 0, result.stderr
    info = probe(clip)
    assert info["r_frame_rate"] == "20/1" and info["codec_name"] == "mjpeg"
    assert int(info["nb_read_frames"]) == expected_frames(Target.make({"AU45": 1.0}), 20.0)


def test_cli_text_still_and_clip_show_the_same_face(tmp_path: Path) -> None:
    png, mp4 = tmp_path / "joy.png", tmp_path / "joy.mp4"
    first = kansei("render", "joy merry", "-o", str(png), "--size", "128")
    assert first.returncode == 0, first.stderr
    assert "joy" in first.stderr
    second = kansei("render", "joy merry", "-o", str(mp4), "--size", "128", "--fps", "30")
    assert second.returncode == 0, second.stderr
    still = cv2.imread(str(png)).astype(np.int16)
    # the clip frame at the peak is the still (up to codec loss and the idle micro-motion)
    video = cv2.VideoCapture(str(mp4))
    frames = []
    while True:
        ok, frame = video.read()
        if not ok:
            break
        frames.append(np.abs(frame.astype(np.int16) - still).mean())
    video.release()
    assert len(frames) == int(probe(mp4)["nb_read_frames"])
    assert min(frames) < 4.0 < frames[0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--au", "6", "-o", "face.gif"], "unknown output type"),
        (["--au", "99", "-o", "face.png"], "unknown AU"),
        (["--au", "AU12=3", "-o", "face.png"], "within 0-1"),
        (["joy", "--au", "12", "-o", "face.png"], "either TEXT or --au"),
        (["--au", "12", "-o", "face.mp4", "--fps", "0"], "fps must be within"),
    ],
)
def test_cli_errors_are_one_line(tmp_path: Path, args: list[str], message: str) -> None:
    result = kansei(
        "render", *[a if not a.startswith("face.") else str(tmp_path / a) for a in args]
    )
    assert result.returncode == 1
    assert message in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_cli_reports_a_broken_face_model(tmp_path: Path) -> None:
    broken = tmp_path / "face.json"
    broken.write_text("{ not json", "utf-8")
    result = kansei(
        "render", "--au", "12", "-o", str(tmp_path / "f.png"), "--face-model", str(broken)
    )
    assert result.returncode == 1
    assert "not valid JSON" in result.stderr and "Traceback" not in result.stderr


def test_cli_transparent_still(tmp_path: Path) -> None:
    png = tmp_path / "face.png"
    result = kansei("render", "--au", "6+12", "--transparent", "-o", str(png), "--size", "96")
    assert result.returncode == 0, result.stderr
    image = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
    assert image.shape == (96, 96, 4) and image[0, 0, 3] == 0 and image[48, 48, 3] == 255
    for bad in ("face.mp4", "face.jpg"):
        result = kansei("render", "--au", "12", "--transparent", "-o", str(tmp_path / bad))
        assert result.returncode == 1 and "Traceback" not in result.stderr
