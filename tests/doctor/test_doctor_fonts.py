"""`kansei doctor` on the CJK font `kansei render --caption` draws with (issue 23)."""

from __future__ import annotations

import pytest

from streamer.doctor.checks import CHECKS, check_fonts
from streamer.doctor.findings import Setup


def test_the_font_found_here_is_reported() -> None:
    (finding,) = check_fonts(Setup())
    assert finding.check == "fonts" and finding.status == "ok"
    assert "CJK" in finding.found, finding  # fonts-noto-cjk (.ci/install)


def test_no_cjk_font_is_a_warning_with_the_fix_per_os(monkeypatch: pytest.MonkeyPatch) -> None:
    import streamer.face.caption as caption

    monkeypatch.setattr(caption, "find_font", lambda candidates=None: None)
    (finding,) = check_fonts(Setup())
    assert finding.status == "warn" and "'?'" in finding.found
    assert all(part in finding.fix for part in ("Yu Gothic", "Hiragino", "fonts-noto-cjk",
                                                "--font"))


def test_the_check_is_listed() -> None:
    assert "fonts" in [check.name for check in CHECKS]
