"""The line a face says, drawn along the top of a rendered picture (``kansei render
--caption``), in any script.

OpenCV's ``putText`` has only its Hershey fonts (ASCII): the caption is drawn with Pillow
from a system font that has CJK glyphs, found per OS (:data:`FONT_CANDIDATES`) or given
(``--font FILE``). With none, a clear warning is printed once and the caption is drawn with
OpenCV, its non-ASCII characters as ``?`` — never a crash.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Final

import numpy as np
import numpy.typing as npt

from streamer.errors import ConfigError

__all__ = ["CAPTION_CHARS", "FONT_CANDIDATES", "NO_FONT", "Caption", "find_font"]

#: Fonts with Japanese, Chinese and Korean glyphs, per OS, first found wins.
FONT_CANDIDATES: Final[dict[str, tuple[str, ...]]] = {
    "win32": (
        "%WINDIR%/Fonts/YuGothM.ttc", "%WINDIR%/Fonts/YuGothR.ttc", "%WINDIR%/Fonts/meiryo.ttc",
        "%WINDIR%/Fonts/msgothic.ttc", "%WINDIR%/Fonts/msyh.ttc", "%WINDIR%/Fonts/malgun.ttf",
    ),
    "darwin": (
        "/System/Library/Fonts/ヒラギノ角ゴシック W3.ttc",
        "/System/Library/Fonts/Hiragino Sans GB.ttc",
        "/System/Library/Fonts/PingFang.ttc",
        "/System/Library/Fonts/AppleSDGothicNeo.ttc",
        "/Library/Fonts/Arial Unicode.ttf",
    ),
    "linux": (
        "/usr/share/fonts/opentype/noto/NotoSansCJK-Regular.ttc",
        "/usr/share/fonts/noto-cjk/NotoSansCJK-Regular.ttc",
        "/usr/share/fonts/google-noto-cjk/NotoSansCJK-Regular.ttc",
        "/usr/share/fonts/opentype/noto/NotoSerifCJK-Regular.ttc",
        "/usr/share/fonts/truetype/wqy/wqy-microhei.ttc",
        "/usr/share/fonts/truetype/droid/DroidSansFallbackFull.ttf",
    ),
}
NO_FONT: Final = ("kansei: warning: no CJK font found for the caption: install one (Windows: "
                  "Yu Gothic or Meiryo; macOS: Hiragino; Linux: fonts-noto-cjk) or pass "
                  "--font FILE; characters outside ASCII are drawn as '?'")
#: Characters of a caption drawn (one line along the top).
CAPTION_CHARS: Final = 120
#: Caption height as a share of the picture's height.
_BAND: Final = 0.11

Image = npt.NDArray[np.uint8]


def find_font(candidates: Sequence[str] | None = None) -> Path | None:
    """The first existing font of ``candidates`` (default: this OS's in
    :data:`FONT_CANDIDATES`; ``%WINDIR%`` expanded), or None."""
    if candidates is None:
        key = "win32" if sys.platform == "win32" else \
            "darwin" if sys.platform == "darwin" else "linux"
        candidates = FONT_CANDIDATES[key]
    windir = os.environ.get("WINDIR", "C:/Windows")
    for name in candidates:
        path = Path(name.replace("%WINDIR%", windir))
        if path.is_file():
            return path
    return None


@lru_cache(maxsize=64)
def _mask(text: str, font: Path, width: int, height: int) -> npt.NDArray[np.float32]:
    """The caption's coverage (0-1), ``width`` x ``height``: drawn once per clip."""
    from PIL import Image as PILImage
    from PIL import ImageDraw, ImageFont

    size = max(8, round(height * 0.72))
    try:
        face = ImageFont.truetype(str(font), size)
    except OSError as exc:
        raise ConfigError(f"cannot read the caption font {font}: {exc}; pass another "
                          "with --font FILE") from None
    while size > 8 and face.getlength(text) > width - 16:
        size = max(8, int(size * 0.9))
        face = ImageFont.truetype(str(font), size)
    band = PILImage.new("L", (width, height), 0)
    ImageDraw.Draw(band).text((8, height // 2), text, fill=255, font=face, anchor="lm")
    return np.asarray(band, dtype=np.float32) / 255.0


@dataclass(frozen=True, slots=True)
class Caption:
    """``text`` to draw with ``font`` (None: OpenCV's ASCII font, after :data:`NO_FONT`)."""

    text: str
    font: Path | None

    @classmethod
    def of(cls, text: str, font: Path | None = None, warn: bool = True) -> Caption:
        """A caption with ``font``, or the system's CJK font; warns once on stderr if a
        caption outside ASCII has no font."""
        line = " ".join(text.split())[:CAPTION_CHARS]
        found = font if font is not None else find_font()
        if font is not None and not font.is_file():
            raise ConfigError(f"caption font {font} not found: pass an existing "
                              ".ttf/.otf/.ttc file with --font")
        if found is None and not line.isascii() and warn:
            print(NO_FONT, file=sys.stderr)
        return cls(line, found)

    def draw(self, canvas: Image) -> None:
        """Draw the caption over a darkened band along the top of ``canvas`` (BGR, in place;
        a transparent render gets a translucent band from its black and white passes)."""
        if not self.text:
            return
        height, width = canvas.shape[:2]
        band_h = max(12, round(height * _BAND))
        band = canvas[:band_h, :, :3]
        band[:] = (band.astype(np.float32) * 0.45).astype(np.uint8)
        if self.font is None:
            import cv2  # only here: `kansei doctor` finds fonts without loading OpenCV

            ascii_text = "".join(ch if ch.isascii() else "?" for ch in self.text)
            cv2.putText(band, ascii_text, (8, round(band_h * 0.7)), cv2.FONT_HERSHEY_SIMPLEX,
                        max(0.3, band_h / 40), (235, 235, 235), 1, cv2.LINE_AA)
            return
        mask = _mask(self.text, self.font, width, band_h)[:, :, None]
        ink = np.float32(235)
        band[:] = (band.astype(np.float32) * (1 - mask) + ink * mask).astype(np.uint8)
