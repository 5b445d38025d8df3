"""Stills and clips of the face: the expression's peak as an image, its envelope as a video.

A clip is sampled from the engine's own animation code (:class:`streamer.animation.Animator`):
the target is triggered at t=0 — and, for a spoken clip, the text is spoken from t=0 as the
engine does for a text marked ``speak`` — and the animator sampled at ``i / fps`` until the
expression and the speech have ended, plus a short tail. So a clip shows what a live viewer
would see: expression, blinks, head motion, gaze and, when spoken, the mouth shapes of speech.

Videos are encoded by PyAV, whose wheels ship FFmpeg with libx264 and libvpx (no system
ffmpeg needed): ``.mp4`` is H.264 in yuv420p with the index at the front (``faststart``), so
browsers play it while it downloads; ``.webm`` is VP9 (with an alpha channel for
``transparent``, which Chromium and OBS honour); ``.gif`` takes a fresh 256-colour palette
per frame (FFmpeg's palettegen/paletteuse filters).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Final

import av
import cv2
import numpy as np
import numpy.typing as npt

from streamer.animation import AnimationConfig, AnimationState, Animator, Target
from streamer.errors import ConfigError, RecordingError
from streamer.face.caption import Caption
from streamer.face.model import FaceModel, Motion
from streamer.face.render import render_face, render_face_bgra

__all__ = [
    "ALPHA_SUFFIXES",
    "IMAGE_SUFFIXES",
    "VIDEO_FORMATS",
    "ClipSpec",
    "ClipStates",
    "VideoFormat",
    "clip_states",
    "write_clip",
    "write_still",
]


@dataclass(frozen=True)
class VideoFormat:
    """How one container suffix is encoded."""

    codec: str  # an FFmpeg encoder in PyAV's wheel
    pix_fmt: str
    alpha_pix_fmt: str | None  # None: the format has no alpha channel
    label: str  # for messages: "H.264", ...
    options: Mapping[str, str] = field(default_factory=dict)
    container_options: Mapping[str, str] = field(default_factory=dict)
    even_size: bool = True  # 4:2:0 chroma needs even width and height
    default_fps: float | None = None  # None: the engine's rate


#: The one table of video outputs. CRFs are visually lossless for flat cartoon colours
#: (measured: a face at crf 20 is indistinguishable from the PNG at 1:1).
VIDEO_FORMATS: Final[Mapping[str, VideoFormat]] = {
    ".mp4": VideoFormat(
        "libx264",
        "yuv420p",
        None,
        "H.264",
        options={"crf": "20", "preset": "fast", "tune": "animation"},
        container_options={"movflags": "+faststart"},
    ),
    ".webm": VideoFormat(
        "libvpx-vp9",
        "yuv420p",
        "yuva420p",
        "VP9",
        options={"crf": "30", "b": "0", "deadline": "good", "cpu-used": "4", "row-mt": "1"},
    ),
    # GIF delays are whole centiseconds: 25 fps is exact (4 cs), 60 fps is not.
    ".gif": VideoFormat("gif", "pal8", None, "GIF", even_size=False, default_fps=25.0),
}
IMAGE_SUFFIXES: Final[frozenset[str]] = frozenset({".png", ".jpg", ".jpeg", ".bmp", ".webp"})
#: Still formats with an alpha channel (for clips: VideoFormat.alpha_pix_fmt).
ALPHA_SUFFIXES: Final[frozenset[str]] = frozenset({".png", ".webp"})
#: Seconds of idle face after the last event has ended.
DEFAULT_TAIL: Final[float] = 0.5
MAX_CLIP_SECONDS: Final[float] = 600.0

Image = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class ClipSpec:
    size: tuple[int, int] = (512, 512)
    fps: float = 30.0
    labels: bool = False
    supersample: int = 2
    transparent: bool = False  # the face on alpha: .png/.webp stills, .webm clips
    caption: Caption | None = None  # a line of text along the top (any script)


class ClipStates:
    """Animator states at ``i / fps``, lazily; ``len()`` is the frame count (for progress)."""

    def __init__(self, animator: Animator, fps: float, count: int) -> None:
        self._animator = animator
        self.fps = fps
        self._count = count

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator[AnimationState]:
        return (self._animator.sample(i / self.fps) for i in range(self._count))


def clip_states(
    target: Target,
    fps: float,
    config: AnimationConfig | None = None,
    tail: float = DEFAULT_TAIL,
    *,
    speak: str | None = None,
    duration: float | None = None,
) -> ClipStates:
    """Animator states at ``i / fps`` from the trigger (t=0) until the expression and any
    speech have ended, plus ``tail``. With ``speak``, that text is mouthed from t=0 — over
    ``duration`` seconds if given, else at the configured speaking rate.

    A bad rate, speech duration or length is refused here, before a video file is opened.
    """
    _check_fps(fps)
    animator = Animator(config)
    if speak is not None:
        animator.speak(speak, 0.0, duration)  # as the engine: the line, then its expression
    animator.trigger(target, 0.0)
    end = max(animator.busy_until, animator.speech.speaking_until) + max(0.0, tail)
    if end > MAX_CLIP_SECONDS:
        raise ConfigError(f"clip would last {end:.0f} s (limit {MAX_CLIP_SECONDS:.0f} s)")
    return ClipStates(animator, fps, math.floor(end * fps) + 1)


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
        image = render_face_bgra(au, spec.size, model=model, supersample=spec.supersample,
                                 labels=labels, caption=spec.caption)
    else:
        image = render_face(au, spec.size, model=model, supersample=spec.supersample,
                            labels=labels, caption=spec.caption)
    try:
        ok = cv2.imwrite(str(out), image)
    except cv2.error as exc:
        raise RecordingError(f"cannot write {out}: {exc}") from exc
    if not ok:
        raise RecordingError(f"cannot write {out} (does the directory exist?)")
    return out


def video_format(path: Path, transparent: bool = False) -> VideoFormat:
    """The format for a video file name; a clear error for anything else."""
    fmt = VIDEO_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ConfigError(
            f"{path}: unknown video type (use {', '.join(VIDEO_FORMATS)};"
            f" stills: {', '.join(sorted(IMAGE_SUFFIXES))})"
        )
    if transparent and fmt.alpha_pix_fmt is None:
        raise ConfigError(
            f"{path}: {fmt.label} has no alpha channel; a transparent clip needs .webm (VP9)"
        )
    return fmt


def write_clip(
    states: Iterable[AnimationState],
    path: str | Path,
    spec: ClipSpec = ClipSpec(),
    *,
    model: FaceModel | None = None,
    progress: Callable[[int], None] | None = None,
) -> int:
    """Encode animator states as a video (format from the suffix); returns the frame count.

    ``progress`` is called with 1 after each frame (a tqdm ``update``, say).
    """
    out = Path(path)
    fmt = video_format(out, spec.transparent)
    _check_fps(spec.fps)
    width, height = spec.size
    if fmt.even_size and (width % 2 or height % 2):
        raise ConfigError(
            f"{fmt.label} needs an even width and height, got {width}x{height} (try"
            f" --size {width + width % 2}x{height + height % 2})"
        )
    alpha = spec.transparent
    if not out.parent.is_dir():
        raise RecordingError(f"cannot write {out}: the directory {out.parent} does not exist")
    try:
        container = av.open(str(out), mode="w", options=dict(fmt.container_options))
    except (OSError, av.FFmpegError) as exc:
        raise RecordingError(f"cannot write {out}: {exc} (does the directory exist?)") from exc
    count = 0
    try:
        rate = Fraction(spec.fps).limit_denominator(1001)
        stream: Any = container.add_stream(fmt.codec, rate=rate, options=dict(fmt.options))
        stream.width, stream.height = width, height
        stream.pix_fmt = fmt.alpha_pix_fmt if alpha else fmt.pix_fmt
        if fmt.pix_fmt.startswith("yuv"):
            _tag_bt709(stream.codec_context)
        encoder = _GifPalette(width, height, rate) if fmt.codec == "gif" else None
        for state in states:
            # RGB order: swscale's bgr24 -> yuv path is off by ~3 levels; rgb24 is exact to ±1
            image: Image = np.asarray(
                cv2.cvtColor(
                    _frame_image(state, spec, model),
                    cv2.COLOR_BGRA2RGBA if alpha else cv2.COLOR_BGR2RGB,
                ),
                dtype=np.uint8,
            )
            frame = av.VideoFrame.from_ndarray(image, format="rgba" if alpha else "rgb24")
            frame.pts = count
            frame.time_base = 1 / rate
            frames = encoder.push(frame) if encoder is not None else [frame]
            for ready in frames:
                container.mux(stream.encode(_to_stream_format(ready, stream.pix_fmt)))
            count += 1
            if progress is not None:
                progress(1)
        if encoder is not None:
            for ready in encoder.flush():
                container.mux(stream.encode(ready))
        container.mux(stream.encode(None))
    except (av.FFmpegError, OSError) as exc:
        raise RecordingError(f"cannot encode {out}: {exc}") from exc
    finally:
        container.close()
    return count


def _tag_bt709(ctx: Any) -> None:
    """Say which colours the YUV means (BT.709, limited range), as browsers assume for HD."""
    ctx.colorspace = av.video.reformatter.Colorspace.ITU709
    ctx.color_range = av.video.reformatter.ColorRange.MPEG
    ctx.color_primaries = 1  # BT.709 (ISO/IEC 23091-4)
    ctx.color_trc = 1


def _to_stream_format(frame: av.VideoFrame, pix_fmt: str) -> av.VideoFrame:
    if frame.format.name == pix_fmt:
        return frame
    return frame.reformat(
        format=pix_fmt,
        dst_colorspace=av.video.reformatter.Colorspace.ITU709,
        dst_color_range=av.video.reformatter.ColorRange.MPEG,
    )


def _frame_image(state: AnimationState, spec: ClipSpec, model: FaceModel | None) -> Image:
    draw = render_face_bgra if spec.transparent else render_face
    labels = state.emotions if spec.labels else None
    return draw(
        state.au,
        spec.size,
        model=model,
        supersample=spec.supersample,
        labels=labels,
        motion=Motion.of(state),
        caption=spec.caption,
    )


class _GifPalette:
    """FFmpeg's palettegen + paletteuse, one palette per frame (streams: no whole-clip buffer)."""

    def __init__(self, width: int, height: int, rate: Fraction) -> None:
        graph = av.filter.Graph()
        src = graph.add_buffer(width=width, height=height, format="rgb24", time_base=1 / rate)
        split = graph.add("split")
        palette = graph.add("palettegen", "stats_mode=single:reserve_transparent=0")
        use = graph.add("paletteuse", "new=1:dither=sierra2_4a")
        sink = graph.add("buffersink")
        src.link_to(split)
        split.link_to(palette, 0, 0)
        split.link_to(use, 1, 0)
        palette.link_to(use, 0, 1)
        use.link_to(sink)
        graph.configure()
        self.graph = graph

    def push(self, frame: av.VideoFrame) -> list[av.VideoFrame]:
        self.graph.push(frame)
        return self._drain()

    def flush(self) -> list[av.VideoFrame]:
        self.graph.push(None)
        return self._drain()

    def _drain(self) -> list[av.VideoFrame]:
        out: list[av.VideoFrame] = []
        while True:
            try:
                frame = self.graph.pull()
            except (av.error.BlockingIOError, av.error.EOFError):
                return out
            assert isinstance(frame, av.VideoFrame)
            out.append(frame)
