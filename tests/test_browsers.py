"""The browser tests' Chromium (tests/fixtures/browsers.py): a missing one names its package."""

from __future__ import annotations

from pathlib import Path

import pytest
from fixtures import browsers


def test_a_missing_chromium_names_the_package_to_install(tmp_path: Path) -> None:
    missing = tmp_path / "chromium-headless-shell"
    with pytest.raises(AssertionError, match="apt install chromium-headless-shell"):
        browsers.chromium_path(str(missing))
    present = tmp_path / "chromium"
    present.write_text("")
    assert browsers.chromium_path(str(present)) == str(present)

