"""The reader's styles and situations dev sets (streamer/meaning/data: reader_chat_styles_dev.tsv,
chat in 22 styles no training file covers; reader_chat_situations_dev.tsv, situations in 17
more) through the whole pipeline, as ``kansei evaluate`` measures them: their figures as a
floor, so that the generalisation the styles and situations training lines bought is kept."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from streamer.cli import main

DEV = Path(__file__).resolve().parents[2] / "streamer" / "meaning" / "data" / (
    "reader_chat_styles_dev.tsv")


def test_the_styles_dev_set_stays_at_its_measured_level(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Measured (docs/model-card.md): before the styles training lines top-1 54.0, balanced
    # 54.0, calm 98.0, visible 17.3 %; with them 64.7, 64.7, 98.0, 27.3 %. The guard sits a
    # few lines below the measurement.
    assert main(["evaluate", str(DEV), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 201
    assert out["top1"] >= 0.62
    assert out["balanced_accuracy"] >= 0.62
    assert out["neutral_calm"] >= 0.95
    assert out["visible"] >= 0.24


def test_the_situations_dev_set_stays_at_its_measured_level(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Measured (docs/model-card.md) on reader_chat_situations_dev.tsv, situations in 17 styles
    # no training file covers: before its training lines top-1 73.4, balanced 73.4, calm 97.1,
    # visible 38.0 %; with them 81.2, 81.2, 97.1, 50.0 %. The guard sits a few lines below.
    assert main(["evaluate", "bundled:reader-chat-situations-dev", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 260
    assert out["top1"] >= 0.78
    assert out["balanced_accuracy"] >= 0.78
    assert out["neutral_calm"] >= 0.95
    assert out["visible"] >= 0.46
