"""The Japanese chat dev set (streamer/meaning/data/chat_ja_dev.tsv) through the whole
pipeline, as ``kansei evaluate bundled:chat-ja-dev`` measures it: its figures as a floor."""

from __future__ import annotations

import json

import pytest

from streamer.cli import main


def test_bundled_japanese_chat_dev_set_stays_at_its_measured_level(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Measured (docs/quality-japanese.md): top-1 99.2, balanced 99.2, calm 100, visible
    # 99.2 %, 1 of 132 emotional lines refused; issue 23's targets are 80 / 80 / 85 / 65 %
    # and <= 5 % refused. The guard sits a few lines below the measurement.
    assert main(["evaluate", "bundled:chat-ja-dev", "--json", "--misses"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 164
    assert out["top1"] >= 0.95
    assert out["balanced_accuracy"] >= 0.95
    assert out["neutral_calm"] >= 0.95
    assert out["visible"] >= 0.93
    emotional = [line for line in out["lines"] if line["label"] != "neutral"]
    refused = [line for line in emotional if not line["words"]]
    assert len(refused) <= 0.05 * len(emotional), refused


def test_bundled_japanese_styles_dev_set_stays_at_its_measured_level(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # streamer/meaning/data/chat_ja_styles_dev.tsv (2ch, Niconico, superchats, games,
    # keigo, romaji, emoji, kaomoji, Kansai dialect, half-width), each round written before
    # it was measured: round 1, 158 lines, 61.4 % top-1 and 47 of 127 emotional lines refused
    # before the fixes; rounds 2 to 4 (72, 64, 64 lines), each written after the fixes before
    # it, 75.0, 85.2 and 81.5 %; all four now 96.6 / 96.6 / 96.8 / 96.6 %, 7 of 295 refused
    # (docs/quality-japanese.md).
    assert main(["evaluate", "bundled:chat-ja-styles-dev", "--json", "--misses"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 358
    assert out["top1"] >= 0.92
    assert out["balanced_accuracy"] >= 0.92
    assert out["neutral_calm"] >= 0.9
    emotional = [line for line in out["lines"] if line["label"] != "neutral"]
    refused = [line for line in emotional if not line["words"]]
    assert len(refused) <= 0.05 * len(emotional), refused


def test_bundled_japanese_situations_dev_set_stays_at_its_measured_level(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # streamer/meaning/data/chat_ja_situations_dev.tsv (dialects other than Kansai, sports,
    # cooking, mahjong, alerts; the emotion mostly in the situation), written before it was
    # first measured: 32.8 / 32.7 / 100 / 32.8 % with the tables alone, 76 of 125 emotional
    # lines refused; 65.6 / 65.7 / 100 / 50.4 %, 28 refused, with the sentence reader
    # trained on Japanese lines too; 60.0 / 60.0 / 96.9 / 52.8 %, 38 refused, with the
    # English situations and calm lines trained beside them (docs/quality-japanese.md).
    assert main(["evaluate", "bundled:chat-ja-situations-dev", "--json", "--misses"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 157
    assert out["top1"] >= 0.6
    assert out["balanced_accuracy"] >= 0.6
    assert out["neutral_calm"] >= 0.95
    assert out["visible"] >= 0.45
    emotional = [line for line in out["lines"] if line["label"] != "neutral"]
    refused = [line for line in emotional if not line["words"]]
    assert len(refused) <= 0.32 * len(emotional), len(refused)
