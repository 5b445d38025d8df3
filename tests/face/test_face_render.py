"""The OpenCV renderer, checked on pixels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from streamer.errors import ConfigError
from streamer.face.model import default_model
from streamer.face.render import Transform, hex_to_bgr, render_face
from streamer.vocab import AU_NAMES

SIZE = (256, 256)
UPPER_FACE = ("AU01", "AU02", "AU04", "AU05", "AU06", "AU07", "AU45")
LOWER_FACE = ("AU10", "AU12", "AU14", "AU15", "AU16", "AU17", "AU20", "AU23", "AU25", "AU26")


@pytest.fixture(scope="module")
def neutral() -> np.ndarray:
    return render_face({}, SIZE)


def to_px(point: str, au: dict[str, float] | None = None) -> tuple[float, float]:
    model = default_model()
    x, y = model.pose(au or {}).points[point]
    tf = Transform.fit(model.viewbox, *SIZE)
    return x * tf.scale + tf.dx, y * tf.scale + tf.dy


def diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a.astype(np.int16) - b.astype(np.int16)).sum(axis=2)


def test_image_shape_and_background() -> None:
    img = render_face({}, (320, 200))
    assert img.shape == (200, 320, 3) and img.dtype == np.uint8
    assert tuple(img[2, 2]) == hex_to_bgr(default_model().background)
    assert tuple(render_face({}, (64, 64), background=(0, 255, 0))[1, 1]) == (0, 255, 0)


def test_antialiased_edges_have_intermediate_colours(neutral: np.ndarray) -> None:
    # A hard-edged drawing of ~20 flat colours would have few distinct values.
    assert len(np.unique(neutral.reshape(-1, 3), axis=0)) > 500


def lip_rows(img: np.ndarray, x: int) -> float:
    """Mean row of lip-red pixels in the 8 columns around x."""
    lip = np.array(hex_to_bgr("#c4665f"), dtype=np.int16)
    cols = img[:, x - 4 : x + 4].astype(np.int16)
    close = np.abs(cols - lip).sum(axis=2) < 60
    rows = np.nonzero(close)[0]
    assert rows.size > 0
    return float(rows.mean())


def test_smile_lifts_the_mouth_corners(neutral: np.ndarray) -> None:
    happy = render_face({"AU06": 1.0, "AU12": 1.0}, SIZE)
    for corner in ("mouth_l", "mouth_r"):
        x = round(to_px(corner)[0])
        inward = x + (6 if corner == "mouth_l" else -6)
        assert lip_rows(happy, inward) < lip_rows(neutral, inward) - 2  # higher on screen
    sad = render_face({"AU15": 1.0}, SIZE)
    x = round(to_px("mouth_l")[0]) + 6
    assert lip_rows(sad, x) > lip_rows(neutral, x) + 2


def test_blink_hides_the_eye_whites(neutral: np.ndarray) -> None:
    closed = render_face({"AU45": 1.0}, SIZE)
    x, y = (round(v) for v in to_px("eye_l_top_mid"))
    box = (slice(y - 12, y + 24), slice(x - 25, x + 25))

    def whites(img: np.ndarray) -> int:
        return int((img[box].astype(np.int16).min(axis=2) > 225).sum())

    assert whites(neutral) > 40
    assert whites(closed) < whites(neutral) / 10


@pytest.mark.parametrize("au", AU_NAMES)
def test_each_au_changes_its_own_region_most(au: str, neutral: np.ndarray) -> None:
    model = default_model()
    d = diff(render_face({au: 1.0}, SIZE), neutral)
    # the region the AU acts on: its moved points (before and after), plus a margin
    xy = [to_px(p) for p in model.aus[au].moves] + [
        to_px(p, {au: 1.0}) for p in model.aus[au].moves
    ]
    xs, ys = [p[0] for p in xy], [p[1] for p in xy]
    inside = np.zeros(d.shape, bool)
    inside[
        max(0, math.floor(min(ys)) - 8) : math.ceil(max(ys)) + 8,
        max(0, math.floor(min(xs)) - 8) : math.ceil(max(xs)) + 8,
    ] = True
    assert d[inside].mean() > 5 * max(d[~inside].mean(), 0.01)
    # and, independently of the model's own bookkeeping, upper-face AUs act above the nose
    # tip and lower-face AUs below the lower lids (AU12 and AU10 lift the cheeks, too)
    nose_y = round(to_px("nose_tip")[1])
    lid_y = round(to_px("bag_l_mid")[1])
    if au in UPPER_FACE:
        assert d[:nose_y].sum() > 3 * d[nose_y:].sum()
    elif au in LOWER_FACE:
        assert d[lid_y:].sum() > 3 * d[:lid_y].sum()


def test_bad_values_are_clamped_or_ignored(neutral: np.ndarray) -> None:
    clean = render_face({"AU12": 1.0, "AU06": 0.0}, SIZE)
    dirty = render_face({"AU12": 7.0, "AU06": -2.0, "AU01": math.nan, "AU77": 1, "x": 1}, SIZE)
    assert np.array_equal(clean, dirty)
    assert np.array_equal(render_face({"nonsense": 1.0}, SIZE), neutral)


def test_bad_sizes_are_config_errors() -> None:
    with pytest.raises(ConfigError):
        render_face({}, (0, 10))
    with pytest.raises(ConfigError):
        render_face({}, (10, 10), supersample=9)
    with pytest.raises(ConfigError, match="supersampling"):
        render_face({}, (4096, 4096), supersample=4)  # would need a 805 MB canvas


def test_labels_draw_the_emotion_mix() -> None:
    plain = render_face({"AU12": 1.0}, SIZE)
    labelled = render_face({"AU12": 1.0}, SIZE, labels={"happiness": 0.7, "surprise": 0.2})
    d = diff(plain, labelled)
    assert d[: SIZE[1] // 2].sum() == 0  # captions stay at the bottom
    assert d[SIZE[1] * 3 // 4 :].sum() > 0


def test_transparent_render_composites_back_to_the_opaque_one() -> None:
    from streamer.face.render import render_face_bgra

    au = {"AU06": 1.0, "AU12": 1.0}
    bgra = render_face_bgra(au, SIZE, labels={"happiness": 0.8})
    alpha = bgra[:, :, 3].astype(np.float32)[:, :, None] / 255.0
    assert bgra[0, 0, 3] == 0 and bgra[SIZE[1] // 2, SIZE[0] // 2, 3] == 255
    assert ((bgra[:, :, 3] > 0) & (bgra[:, :, 3] < 255)).sum() > 200  # soft edges
    for bg in ((30, 36, 43), (0, 200, 0)):
        opaque = render_face(au, SIZE, background=bg, labels={"happiness": 0.8})
        composite = bgra[:, :, :3] * alpha + np.array(bg, np.float32) * (1 - alpha)
        assert np.abs(composite - opaque).max() < 6
