"""The paper-figure scripts regenerate their PNG grids (into a temporary directory)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import pytest
from conftest import ROOT

FIGURES = {
    "fig07_k_sweep.py": ("fig07_k_sweep.png", 6),
    "fig09_alpha_sweep.py": ("fig09_alpha_sweep.png", 6),
    "fig11_removal.py": ("fig11_removal.png", 4),
    "fig13_contexts.py": ("fig13_contexts.png", 4),
}


@pytest.mark.parametrize("script", sorted(FIGURES))
def test_figure_script_writes_its_grid(script: str, tmp_path: Path) -> None:
    name, faces = FIGURES[script]
    result = subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), "-o", str(tmp_path), "--size", "120"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    out = tmp_path / name
    image = cv2.imread(str(out))
    assert image is not None
    # one column per face: 120 px tiles (at least) side by side
    assert image.shape[1] >= faces * 120
    assert out.stat().st_size < 300_000


def test_committed_figures_are_small_enough() -> None:
    pngs = sorted((ROOT / "examples" / "figures").glob("*.png"))
    assert {p.name for p in pngs} >= {name for name, _ in FIGURES.values()}
    for png in pngs:
        assert png.stat().st_size < 300_000, png
