"""The bundled browser viewer (plain HTML/JS/canvas) and the shared face model data.

This is a package only so that its files ship with the distribution; it holds no code.
"""

from pathlib import Path

__all__ = ["VIEWER_DIR"]

VIEWER_DIR = Path(__file__).resolve().parent
