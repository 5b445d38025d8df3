"""Stills and clips of the face: the expression's peak as an image, its envelope as a video.

A clip is sampled from the engine's own animation code (:class:`streamer.animation.Animator`):
the target is triggered at t=0 and the animator sampled at ``i / fps`` until ``busy_until``
plus a short tail, so a clip shows exactly what a live viewer would see.

Codecs: the opencv-python(-headless) wheel writes MPEG-4 Part 2 (``mp4v``) and Motion-JPEG
(``MJPG``) but not H.264, so ``.mp4`` defaults to mp4v and ``.avi`` to MJPG.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import cv2

from streamer.animation import AnimationConfig, AnimationState, Animator, Target
from streamer.errors import ConfigError, RecordingError
from streamer.face.model import FaceModel
from streamer.face.render import render_face, render_face_bgra

__all__ = [
    "ALPHA_SUFFIXES",
    "CODECS",
    "IMAGE_SUFFIXES",
    "ClipSpec",
    "clip_states",
    "write_clip",
    "write_still",
]

#: Default FourCC per video container (both are in the pip wheel's FFmpeg build).
CODECS: Final[Mapping[str, str]] = {".mp4": "mp4v", ".avi": "MJPG"}
IMAGE_SUFFIXES: Final[frozenset[str]] = frozenset({".png", ".jpg", ".jpeg", ".bmp", ".webp"})
ALPHA_SUFFIXES: Final[frozenset[str]] = frozenset({".png", ".webp"})
#: Seconds of idle face after the last event has ended.
DEFAULT_TAIL: Final[float] = 0.5
MAX_CLIP_SECONDS: Final[float] = 600.0


@dataclass(frozen=True)
class ClipSpec:
    size: tuple[int, int] = (512, 512)
    fps: float = 30.0
    labels: bool = False
    codec: str | None = None  # FourCC; None = CODECS[suffix]
    supersample: int = 2
    transparent: bool = False  # stills only: BGRA PNG/WebP with the face on alpha


def clip_states(
    target: Target, fps: float, config: AnimationConfig | None = None, tail: float = DEFAULT_TAIL
) -> Iterator[AnimationState]:
    """Animator states at ``i / fps`` from the trigger (t=0) until ``busy_until + tail``.

    Not a generator itself, so a bad rate or length is refused at the call, before a
    video file is opened.
    """
    _check_fps(fps)
    animator = Animator(config)
    animator.trigger(target, 0.0)
    end = animator.busy_until + max(0.0, tail)
    if end > MAX_CLIP_SECONDS:
        raise ConfigError(f"clip would last {end:.0f} s (limit {MAX_CLIP_SECONDS:.0f} s)")
    return (animator.sample(i / fps) for i in range(math.floor(end * fps) + 1))


def _check_fps(fps: float) -> None:
    if not (math.isfinite(fps) and 0 < fps <= 240):
        raise ConfigError(f"fps must be within (0, 240], got {fps:g}")


def write_still(
    au: Mapping[str, float],
    path: str | Path,
    spec: ClipSpec = ClipSpec(),
    *,
    emotions: Mapping[str, float] | None = None,
    model: FaceModel | None = None,
) -> Path:
    """Render one face to an image file (format from the suffix)."""
    out = Path(path)
    if out.suffix.lower() not in IMAGE_SUFFIXES:
        raise ConfigError(
            f"{out}: unknown image type (use one of {', '.join(sorted(IMAGE_SUFFIXES))})"
        )
    labels = emotions if spec.labels else None
    if spec.transparent:
        if out.suffix.lower() not in ALPHA_SUFFIXES:
            raise ConfigError(f"{out}: a transparent still needs .png or .webp")
        image = render_face_bgra(
            au, spec.size, model=model, supersample=spec.supersample, labels=labels
        )
    else:
        image = render_face(au, spec.size, model=model, supersample=spec.supersample, labels=labels)
    try:
        ok = cv2.imwrite(str(out), image)
    except cv2.error as exc:
        raise RecordingError(f"cannot write {out}: {exc}") from exc
    if not ok:
        raise RecordingError(f"cannot write {out} (does the directory exist?)")
    return out


def write_clip(
    states: Iterable[AnimationState],
    path: str | Path,
    spec: ClipSpec = ClipSpec(),
    *,
    model: FaceModel | None = None,
) -> int:
    """Encode animator states as a video; returns the number of frames written."""
    out = Path(path)
    suffix = out.suffix.lower()
    if spec.transparent:
        raise ConfigError("mp4v and MJPG have no alpha channel: --transparent is for .png stills")
    codec = spec.codec or CODECS.get(suffix)
    if codec is None:
        raise ConfigError(f"{out}: unknown video type (use {' or '.join(CODECS)})")
    if len(codec) != 4:
        raise ConfigError(f"a FourCC codec has four characters, got {codec!r}")
    _check_fps(spec.fps)
    writer = cv2.VideoWriter(str(out), cv2.VideoWriter.fourcc(*codec), spec.fps, spec.size)
    if not writer.isOpened():
        raise RecordingError(
            f"cannot open a {codec} video writer for {out} (the OpenCV wheel writes mp4v and MJPG,"
            " not H.264; does the directory exist?)"
        )
    count = 0
    try:
        for state in states:
            writer.write(
                render_face(
                    state.au,
                    spec.size,
                    model=model,
                    supersample=spec.supersample,
                    labels=state.emotions if spec.labels else None,
                )
            )
            count += 1
    finally:
        writer.release()
    return count
