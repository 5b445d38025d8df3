"""Shared test setup.

The semantic space is built once per cache directory. CI points ``KANSEI_CACHE_DIR`` at a
fresh directory; a developer's runs reuse ``.pytest_cache/kansei-cache`` so that only the
first run pays for the build. Tests never touch the user's own cache.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

os.environ.setdefault("KANSEI_CACHE_DIR", str(ROOT / ".pytest_cache" / "kansei-cache"))

# Session-wide fixtures, one module per area (meaning: the paper model and WordNet;
# pipeline: the text -> Expression pipeline; default_model: the shipped model).
pytest_plugins = ["fixtures.meaning", "fixtures.pipeline", "fixtures.default_model"]
