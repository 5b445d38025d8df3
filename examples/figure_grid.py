"""Shared layout for the paper-figure scripts: a row of faces, each with its g(em) table.

Faces are drawn by the OpenCV renderer from the pipeline's AU vector ``au = T g(em)``
(eq. 13). To show what k and α do to the *size* of the movements, as the paper's figures
do, every face in a figure is scaled by one fixed factor: ``au / g_max`` of the paper's
parameters (k = 10, α = 18), clipped to 0-1 (``--scale fixed``, the default).
``--scale params`` uses each expression's own 0-1 intensity instead (what the engine sends).
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from streamer.expression.synthesis import SynthesisParams, g_max
from streamer.face.render import render_face
from streamer.pipeline import Expression, Pipeline, load_pipeline
from streamer.vocab import EMOTIONS

__all__ = ["Cell", "figure_parser", "load", "output_path", "save_grid"]

DEFAULT_DIR = Path(__file__).resolve().parent / "figures"
BACKGROUND = (255, 255, 255)
INK = (40, 40, 40)
FACE_BG = (238, 238, 238)
FONT = cv2.FONT_HERSHEY_SIMPLEX


@dataclass(frozen=True)
class Cell:
    caption: str
    expression: Expression


def figure_parser(description: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument(
        "-o",
        "--output-dir",
        type=Path,
        default=DEFAULT_DIR,
        help=f"where to write the PNG (default {DEFAULT_DIR})",
    )
    parser.add_argument(
        "--mode",
        choices=("paper", "default"),
        default="paper",
        help="meaning model (default paper, for fidelity to the figures)",
    )
    parser.add_argument("--size", type=int, default=200, help="face size in pixels")
    parser.add_argument(
        "--scale",
        choices=("fixed", "params"),
        default="fixed",
        help="AU scaling: one factor for the whole figure, or per expression",
    )
    return parser


def output_path(args: argparse.Namespace, stem: str) -> Path:
    """``DIR/stem.png`` for the paper model, ``DIR/stem_default.png`` for the shipped one."""
    suffix = "" if args.mode == "paper" else f"_{args.mode}"
    return args.output_dir / f"{stem}{suffix}.png"


def load(args: argparse.Namespace) -> Pipeline:
    return load_pipeline(mode=args.mode, progress=False)


def face_levels(expr: Expression, scale: str) -> Mapping[str, float]:
    if scale == "params":
        return expr.intensity
    top = g_max(SynthesisParams())
    return {name: min(1.0, max(0.0, value / top)) for name, value in expr.au.items()}


def _text(
    img: np.ndarray,
    text: str,
    org: tuple[int, int],
    scale: float,
    bold: int = 1,
    colour: tuple[int, int, int] = INK,
) -> None:
    cv2.putText(img, text, org, FONT, scale, colour, bold, cv2.LINE_AA)


def _fitted_scale(text: str, width: int, scale: float) -> float:
    """The largest font scale <= ``scale`` at which ``text`` fits in ``width`` pixels."""
    (w, _), _ = cv2.getTextSize(text, FONT, scale, 1)
    return scale if w <= width else scale * width / w


def _cell(cell: Cell, size: int, scale: str) -> np.ndarray:
    row_h = max(14, size // 12)
    table_h = row_h * (len(EMOTIONS) + 1) + 6
    lines = cell.caption.split("\n")
    caption_h = row_h * len(lines) + 10
    img = np.full((caption_h + size + table_h, size, 3), BACKGROUND, np.uint8)
    for i, line in enumerate(lines):
        _text(img, line, (6, row_h * (i + 1) + 2), _fitted_scale(line, size - 10, row_h / 26), 1)
    img[caption_h : caption_h + size] = render_face(
        face_levels(cell.expression, scale), (size, size), background=FACE_BG
    )
    y = caption_h + size + row_h
    _text(img, "emotion", (6, y), row_h / 34, 1, (110, 110, 110))
    _text(img, "g(em)", (size - 62, y), row_h / 34, 1, (110, 110, 110))
    top = max(cell.expression.g.values(), default=0.0)
    for name in EMOTIONS:
        y += row_h
        value = cell.expression.g[name]
        weight = 2 if value > 0 and value == top else 1
        _text(img, name, (6, y), row_h / 30, weight)
        _text(img, f"{value:6.2f}", (size - 62, y), row_h / 30, weight)
    return img


def save_grid(
    cells: Sequence[Cell], title: str, path: Path, size: int, scale: str, columns: int = 0
) -> Path:
    """Lay the cells out in rows under a title and write the PNG."""
    columns = columns or len(cells)
    tiles = [_cell(c, size, scale) for c in cells]
    gap = 8
    tile_h, tile_w = tiles[0].shape[:2]
    rows = (len(tiles) + columns - 1) // columns
    title_h = 34
    width = columns * tile_w + (columns + 1) * gap
    height = title_h + rows * tile_h + (rows + 1) * gap
    sheet = np.full((height, width, 3), BACKGROUND, np.uint8)
    _text(sheet, title, (gap, 24), 0.6, 1)
    for i, tile in enumerate(tiles):
        r, c = divmod(i, columns)
        y = title_h + gap + r * (tile_h + gap)
        x = gap + c * (tile_w + gap)
        sheet[y : y + tile_h, x : x + tile_w] = tile
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), sheet, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise SystemExit(f"cannot write {path}")
    print(f"wrote {path} ({path.stat().st_size // 1024} KB)")
    return path
