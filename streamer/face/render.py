"""The OpenCV renderer: the shared face model drawn into a BGR image.

Shapes are painted in file order, exactly as the canvas viewer does; curves come from
:func:`streamer.face.geometry.sample_curve`. Edges are anti-aliased twice over: cv2.LINE_AA
with sub-pixel coordinates, at ``supersample`` times the size, then an area-averaging
downscale.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import cv2
import numpy as np
import numpy.typing as npt

from streamer import checks
from streamer.errors import ConfigError
from streamer.face.caption import Caption
from streamer.face.geometry import sample_curve
from streamer.face.model import FaceModel, Motion, Shape, default_model
from streamer.vocab import EMOTIONS

__all__ = [
    "CIRCLE_SEGMENTS",
    "MAX_SIZE",
    "Transform",
    "hex_to_bgr",
    "render_face",
    "render_face_bgra",
    "shape_outline",
]

Image = npt.NDArray[np.uint8]
FloatArray = npt.NDArray[np.float64]

#: Circles are polygons with this many corners in both renderers.
CIRCLE_SEGMENTS: Final[int] = 48
#: Fixed-point bits for cv2's sub-pixel drawing.
_SHIFT: Final[int] = 4
MAX_SIZE: Final[int] = 4096
#: Largest side of the supersampled drawing canvas (8192² x 3 bytes = 192 MiB).
MAX_CANVAS: Final[int] = 8192
_LABEL_ROWS: Final[int] = 3
#: Blurs wider than this (pixels) run on a downscaled mask.
_BLUR_SIGMA_AT_FULL_RES: Final[float] = 3.0


def hex_to_bgr(colour: str) -> tuple[int, int, int]:
    r, g, b = (int(colour[i : i + 2], 16) for i in (1, 3, 5))
    return b, g, r


@dataclass(frozen=True)
class Transform:
    """Model coordinates -> pixels: the viewbox fitted (aspect kept) and centred."""

    scale: float
    dx: float
    dy: float

    @classmethod
    def fit(cls, viewbox: tuple[float, float, float, float], width: int, height: int) -> Transform:
        vx, vy, vw, vh = viewbox
        scale = min(width / vw, height / vh)
        return cls(
            scale, (width - vw * scale) / 2 - vx * scale, (height - vh * scale) / 2 - vy * scale
        )

    def apply(self, pts: FloatArray) -> FloatArray:
        # cv2 puts pixel centres on integers, a canvas at +0.5: shift so both agree.
        out: FloatArray = pts * self.scale + np.array([self.dx - 0.5, self.dy - 0.5])
        return out


def shape_outline(model: FaceModel, shape: Shape, pts: FloatArray) -> FloatArray:
    """The polyline (model units) a shape is drawn along, for posed points ``pts``."""
    if shape.kind == "circle":
        assert shape.center is not None
        cx, cy = pts[model.index(shape.center)]
        angles = np.arange(CIRCLE_SEGMENTS) * (2 * math.pi / CIRCLE_SEGMENTS)
        return np.stack([cx + shape.radius * np.cos(angles), cy + shape.radius * np.sin(angles)], 1)
    control = pts[[model.index(p) for p in shape.points]]
    return sample_curve(
        control, closed=shape.closed, smooth=shape.smooth, samples=model.samples_per_segment
    )


def render_face(
    au: Mapping[str, Any],
    size: tuple[int, int] = (512, 512),
    *,
    model: FaceModel | None = None,
    supersample: int = 2,
    background: str | tuple[int, int, int] | None = None,
    labels: Mapping[str, float] | None = None,
    motion: Motion | None = None,
    caption: Caption | None = None,
) -> Image:
    """Draw the face for AU intensities ``au`` (0-1; bad values clamped, unknown names ignored).

    ``size`` is (width, height) in pixels; ``background`` a BGR triple or '#rrggbb' (default:
    the model's). ``labels``, an emotion -> share (0-1) mapping, adds the strongest emotions
    of the mix as captions with bars along the bottom. ``motion`` turns the head, moves the
    eyes and shapes the mouth for speech (see :class:`~streamer.face.model.Motion`).
    ``caption`` draws a line of text along the top, in any script
    (:class:`~streamer.face.caption.Caption`).
    """
    width, height = size
    if not (1 <= width <= MAX_SIZE and 1 <= height <= MAX_SIZE):
        raise ConfigError(f"image size must be within 1-{MAX_SIZE} pixels, got {width}x{height}")
    if not 1 <= supersample <= 4:
        raise ConfigError(f"supersample must be 1-4, got {supersample}")
    if max(width, height) * supersample > MAX_CANVAS:
        raise ConfigError(
            f"{width}x{height} at {supersample}x supersampling exceeds {MAX_CANVAS} px a side;"
            " lower the size or the supersampling"
        )
    face = model if model is not None else default_model()
    if background is None:
        bg = hex_to_bgr(face.background)
    elif isinstance(background, str):
        bg = hex_to_bgr(background)
    else:
        bg = background
    big_w, big_h = width * supersample, height * supersample
    canvas = np.empty((big_h, big_w, 3), dtype=np.uint8)
    canvas[:] = bg
    pts, overlays = face.pose_array(au, motion)
    _paint_face(canvas, face, pts, overlays, Transform.fit(face.viewbox, big_w, big_h))
    if supersample > 1:
        canvas = np.asarray(
            cv2.resize(canvas, (width, height), interpolation=cv2.INTER_AREA), dtype=np.uint8
        )
    if labels:
        _draw_labels(canvas, labels)
    if caption is not None:
        caption.draw(canvas)
    return canvas


def render_face_bgra(
    au: Mapping[str, Any],
    size: tuple[int, int] = (512, 512),
    *,
    model: FaceModel | None = None,
    supersample: int = 2,
    labels: Mapping[str, float] | None = None,
    motion: Motion | None = None,
    caption: Caption | None = None,
) -> Image:
    """The face on a transparent background: BGRA with straight (unpremultiplied) alpha.

    Rendered once over black and once over white; per pixel the difference between the two
    is exactly the background's share, so anti-aliased edges and translucent overlays get
    the right partial alpha.
    """
    kwargs: dict[str, Any] = {
        "model": model,
        "supersample": supersample,
        "labels": labels,
        "motion": motion,
        "caption": caption,
    }
    black = render_face(au, size, background=(0, 0, 0), **kwargs).astype(np.float32)
    white = render_face(au, size, background=(255, 255, 255), **kwargs).astype(np.float32)
    alpha = np.clip(255.0 - (white - black).mean(axis=2), 0.0, 255.0)
    safe = np.maximum(alpha, 1.0)[:, :, None]
    colour = np.clip(black * 255.0 / safe, 0.0, 255.0)
    out = np.empty((size[1], size[0], 4), dtype=np.uint8)
    out[:, :, :3] = np.round(colour).astype(np.uint8)
    out[:, :, 3] = np.round(alpha).astype(np.uint8)
    return out


def _thickness(width_px: float) -> int:
    """cv2 thickness whose anti-aliased line is closest to ``width_px`` wide.

    Measured: a LINE_AA line of thickness 1 covers ~1.4 px, and thickness t >= 2 covers
    ~2*floor(t/2) + 1.4 px, so the canvas viewer's lineWidth is matched by this rule.
    """
    if width_px < 2.4:
        return 1
    # cv2 refuses a thickness over 32767; wider than the canvas looks the same anyway
    return max(2, 2 * round((min(width_px, 2.0 * MAX_CANVAS) - 1.4) / 2))


#: Farthest a point is drawn off the canvas, in pixels: the fixed-point coordinates must
#: fit an int32 (a model's coordinates are bounded, its viewbox's scale is not).
_FAR: Final[float] = float(1 << (30 - _SHIFT))


def _fixed(px: FloatArray) -> npt.NDArray[np.int32]:
    inside = np.clip(px, -_FAR, _FAR)
    return np.round(inside * (1 << _SHIFT)).astype(np.int32).reshape(-1, 1, 2)


def _paint_face(
    canvas: Image, face: FaceModel, pts: FloatArray, overlays: Mapping[str, float], tf: Transform
) -> None:
    outlines: dict[str, FloatArray] = {}  # closed paths in pixels, for clipping
    for shape in face.shapes:
        px = tf.apply(shape_outline(face, shape, pts))
        if shape.kind == "path" and shape.closed:
            outlines[shape.name] = px
        alpha = shape.opacity * (overlays.get(shape.overlay, 0.0) if shape.overlay else 1.0)
        if alpha < 1.0 / 255.0:
            continue
        closed = shape.closed or shape.kind == "circle"
        thickness = _thickness(shape.width * tf.scale)
        simple = alpha >= 0.999 and shape.clip is None and shape.blur <= 0.0
        if simple:
            if shape.fill is not None:
                cv2.fillPoly(canvas, [_fixed(px)], hex_to_bgr(shape.fill), cv2.LINE_AA, _SHIFT)
            if shape.stroke is not None:
                cv2.polylines(
                    canvas,
                    [_fixed(px)],
                    closed,
                    hex_to_bgr(shape.stroke),
                    thickness,
                    cv2.LINE_AA,
                    _SHIFT,
                )
            continue
        blur_px = shape.blur * tf.scale
        margin = thickness + 3.0 * blur_px + 2.0
        x0 = max(0, math.floor(px[:, 0].min() - margin))
        y0 = max(0, math.floor(px[:, 1].min() - margin))
        x1 = min(canvas.shape[1], math.ceil(px[:, 0].max() + margin))
        y1 = min(canvas.shape[0], math.ceil(px[:, 1].max() + margin))
        if x1 <= x0 or y1 <= y0:
            continue
        origin = np.array([x0, y0], dtype=np.float64)
        clip = None
        if shape.clip is not None:
            clip = np.zeros((y1 - y0, x1 - x0), np.uint8)
            cv2.fillPoly(clip, [_fixed(outlines[shape.clip] - origin)], 255, cv2.LINE_AA, _SHIFT)
        local = _fixed(px - origin)
        if shape.fill is not None:
            mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
            cv2.fillPoly(mask, [local], 255, cv2.LINE_AA, _SHIFT)
            _composite(canvas[y0:y1, x0:x1], mask, clip, blur_px, hex_to_bgr(shape.fill), alpha)
        if shape.stroke is not None:
            mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
            cv2.polylines(mask, [local], closed, 255, thickness, cv2.LINE_AA, _SHIFT)
            _composite(canvas[y0:y1, x0:x1], mask, clip, blur_px, hex_to_bgr(shape.stroke), alpha)


def _composite(
    region: Image,
    mask: npt.NDArray[np.uint8],
    clip: npt.NDArray[np.uint8] | None,
    blur_px: float,
    bgr: tuple[int, int, int],
    alpha: float,
) -> None:
    if blur_px > 0.5:
        mask = _soften(mask, blur_px)
    if clip is not None:
        mask = np.minimum(mask, clip)
    _blend(region, mask, bgr, alpha)


def _soften(mask: npt.NDArray[np.uint8], sigma: float) -> npt.NDArray[np.uint8]:
    """Gaussian blur; wide ones on a downscaled copy (same look, a fraction of the cost)."""
    factor = max(1.0, sigma / _BLUR_SIGMA_AT_FULL_RES)
    if factor <= 1.0:
        return np.asarray(cv2.GaussianBlur(mask, (0, 0), sigma), dtype=np.uint8)
    h, w = mask.shape
    small_size = (max(1, round(w / factor)), max(1, round(h / factor)))
    small = cv2.resize(mask, small_size, interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), sigma / factor)
    return np.asarray(cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR), dtype=np.uint8)


def _blend(
    region: Image, mask: npt.NDArray[np.uint8], bgr: tuple[int, int, int], alpha: float
) -> None:
    weight = mask.astype(np.float32)[:, :, None] * (alpha / 255.0)
    colour = np.array(bgr, dtype=np.float32)
    region[:] = np.clip(region * (1.0 - weight) + colour * weight + 0.5, 0, 255).astype(np.uint8)


def _draw_labels(canvas: Image, labels: Mapping[str, float]) -> None:
    """The strongest emotions of the mix, as 'name 62%' captions with bars."""
    shares = []
    for name in EMOTIONS:
        value = labels.get(name, 0.0)
        if checks.is_number(value) and value > 0:
            shares.append((min(1.0, float(value)), name))
    shares.sort(reverse=True)
    rows: Sequence[tuple[float, str]] = shares[:_LABEL_ROWS]
    height, width = canvas.shape[:2]
    font_scale = max(0.3, height / 900)
    line = max(12, round(height * 0.045))
    thickness = max(1, round(height / 500))
    if rows:
        # a translucent band keeps the captions readable over the neck and any background
        top = height - line * len(rows) - line // 2
        band = canvas[top:]
        band[:] = (band.astype(np.float32) * 0.45).astype(np.uint8)
    for i, (share, name) in enumerate(rows):
        y = height - line * (len(rows) - i) + line // 4
        bar = round(share * width * 0.35)
        cv2.rectangle(canvas, (8, y - line // 2), (8 + bar, y), (90, 170, 230), -1, cv2.LINE_AA)
        cv2.putText(
            canvas,
            f"{name} {share * 100:.0f}%",
            (14 + round(width * 0.35), y),
            cv2.FONT_HERSHEY_SIMPLEX,
            font_scale,
            (235, 235, 235),
            thickness,
            cv2.LINE_AA,
        )
