"""Every Action Unit at full intensity, and the six EMFACS emotion prototypes.

No meaning model involved: fixed AU inputs straight into the OpenCV renderer, so a FACS
coder can check each AU and a lay viewer each emotion.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from streamer.face.model import default_model
from streamer.face.render import render_face
from streamer.vocab import AU_NAMES

DEFAULT_DIR = Path(__file__).resolve().parent / "figures"
#: EMFACS prototypes, as in METHOD.md §2 (Ekman & Friesen).
PROTOTYPES = {
    "neutral": (),
    "happiness 6+12": ("AU06", "AU12"),
    "sadness 1+4+15": ("AU01", "AU04", "AU15"),
    "surprise 1+2+5+26": ("AU01", "AU02", "AU05", "AU26"),
    "fear 1+2+4+5+7+20+26": ("AU01", "AU02", "AU04", "AU05", "AU07", "AU20", "AU26"),
    "anger 4+5+7+23": ("AU04", "AU05", "AU07", "AU23"),
    "disgust 9+15+16": ("AU09", "AU15", "AU16"),
}


def sheet(items: list[tuple[str, tuple[str, ...]]], size: int, columns: int) -> np.ndarray:
    tiles = []
    for caption, aus in items:
        tile = np.full((size + 26, size, 3), 255, np.uint8)
        tile[26:] = render_face(dict.fromkeys(aus, 1.0), (size, size), background=(238, 238, 238))
        cv2.putText(
            tile, caption, (4, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (40, 40, 40), 1, cv2.LINE_AA
        )
        tiles.append(tile)
    while len(tiles) % columns:
        tiles.append(np.full_like(tiles[0], 255))
    rows = [np.hstack(tiles[i : i + columns]) for i in range(0, len(tiles), columns)]
    return np.vstack(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("-o", "--output-dir", type=Path, default=DEFAULT_DIR)
    parser.add_argument("--size", type=int, default=180)
    args = parser.parse_args()
    args.output_dir.mkdir(parents=True, exist_ok=True)
    model = default_model()
    aus = [("neutral", ())] + [(f"{a} {model.aus[a].name}", (a,)) for a in AU_NAMES]
    for name, image in (
        ("au_gallery.png", sheet(aus, args.size, 5)),
        ("prototypes.png", sheet(list(PROTOTYPES.items()), args.size + 40, 4)),
    ):
        out = args.output_dir / name
        cv2.imwrite(str(out), image, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        print(f"wrote {out} ({out.stat().st_size // 1024} KB)")


if __name__ == "__main__":
    main()
