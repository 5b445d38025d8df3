"""Captions in any script on rendered faces (streamer/face/caption.py, `kansei render
--caption`): a Japanese line drawn with the system's CJK font (fonts-noto-cjk here, through
Pillow) shows its glyphs — it differs from the same line in a font without CJK (boxes),
and two lines of the same length differ from each other; with no CJK font the render warns
in one line and still draws."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from streamer.cli import main
from streamer.face.caption import NO_FONT, Caption, find_font
from streamer.face.render import render_face

LINE = "このホラーゲーム怖すぎる"
OTHER = "草ｗｗｗかわいいてぇてぇ尊い"[: len(LINE)]
#: A font without CJK glyphs: Pillow draws boxes (.notdef) for the line's characters.
LATIN = Path("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")
AU = {"AU01": 0.6, "AU04": 0.4}
SIZE = (384, 384)


def _band(image: np.ndarray) -> np.ndarray:
    return image[: round(image.shape[0] * 0.11)].astype(np.int16)


def _differ(a: np.ndarray, b: np.ndarray) -> int:
    return int((np.abs(_band(a) - _band(b)).max(axis=2) > 40).sum())


@pytest.fixture(scope="module")
def cjk() -> Path:
    font = find_font()
    assert font is not None, "kansei: no CJK font: apt-get install fonts-noto-cjk"
    return font


def test_a_japanese_caption_draws_glyphs_not_boxes(cjk: Path) -> None:
    blank = render_face(AU, SIZE, caption=Caption("", cjk))
    line = render_face(AU, SIZE, caption=Caption(LINE, cjk))
    other = render_face(AU, SIZE, caption=Caption(OTHER, cjk))
    tofu = render_face(AU, SIZE, caption=Caption(LINE, LATIN))
    tofu_other = render_face(AU, SIZE, caption=Caption(OTHER, LATIN))
    assert _differ(line, blank) > 400, "ink in the caption band"
    assert _differ(line, tofu) > 400, "glyphs, not the boxes of a Latin font"
    assert _differ(line, other) > 300, "different words draw differently"
    assert _differ(tofu, tofu_other) < _differ(line, other) / 4, "boxes are all alike"
    # the face below the band is the face
    uncaptioned = render_face(AU, SIZE)
    cut = round(SIZE[1] * 0.11)
    assert np.array_equal(line[cut:], uncaptioned[cut:])


def test_without_a_cjk_font_it_warns_once_and_still_draws(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert find_font(["/nonexistent/font.ttc"]) is None
    caption = Caption(LINE, None)
    image = render_face(AU, SIZE, caption=caption)
    assert _differ(image, render_face(AU, SIZE)) > 0  # the band and '?'s
    assert Caption.of("plain ascii", None).text == "plain ascii"


def test_the_no_font_warning_is_one_line_with_the_fix(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import streamer.face.caption as caption

    monkeypatch.setattr(caption, "find_font", lambda candidates=None: None)
    made = caption.Caption.of(LINE)
    assert made.font is None
    err = capsys.readouterr().err
    assert err.strip() == NO_FONT and "fonts-noto-cjk" in err and "--font" in err
    caption.Caption.of("ascii only")
    assert capsys.readouterr().err == ""


def test_kansei_render_caption(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                               cjk: Path) -> None:
    out = tmp_path / "face.png"
    assert main(["render", LINE, "--caption", "--size", "256", "-o", str(out)]) == 0
    plain = tmp_path / "plain.png"
    assert main(["render", LINE, "--size", "256", "-o", str(plain)]) == 0
    a, b = cv2.imread(str(out)), cv2.imread(str(plain))
    assert _differ(a, b) > 200
    capsys.readouterr()
    assert main(["render", LINE, "--caption", "--font", str(tmp_path / "no.ttf"),
                 "-o", str(out)]) != 0
    err = capsys.readouterr().err.strip()
    assert "--font" in err and len(err.splitlines()) == 1
    assert main(["render", LINE, "--font", str(cjk), "-o", str(out)]) != 0
    assert "add --caption" in capsys.readouterr().err
