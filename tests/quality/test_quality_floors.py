"""Every bundled chat dev set through the whole pipeline, as ``kansei evaluate`` measures it,
held to a floor a few lines below its measurement: a regression fails, noise does not. The
history of each set's figures is in docs/model-card.md, docs/quality-japanese.md and
docs/research/meaning-experiments.md."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pytest

from streamer.cli import main


@dataclass(frozen=True)
class Floor:
    """The least a dev set may score (shares of its lines, as ``--json`` gives them)."""

    n: int
    top1: float
    balanced: float
    calm: float
    visible: float | None = None
    #: At most this share of the emotional lines may be refused (no word read at all).
    refused: float | None = None


FLOORS: dict[str, Floor] = {
    # Each floor is some 4-6 points (5-10 lines) under the shipped figures (top-1, balanced,
    # calm, visible; docs/model-card.md "Figures", model card step 20), so that a regression
    # of a few lines fails and a line's noise does not; calm stays at issue 22's 90 % or
    # near it (the bundled set: a few neutral statements of game talk are shown for many
    # more felt situations). The history of each set's figures is in the model card and
    # docs/quality-japanese.md, not here.
    # 97.1, 97.3, 91.9, 95.4 %
    "bundled:chat-dev": Floor(375, 0.93, 0.93, 0.9, 0.91),
    # 22 styles no training file covers: 84.7, 84.7, 98.0, 68.7 %
    "bundled:reader-chat-styles-dev": Floor(201, 0.79, 0.79, 0.92, 0.62),
    # situations in 17 styles no training file covers: 91.1, 91.1, 98.5, 80.2 %
    "bundled:reader-chat-situations-dev": Floor(260, 0.86, 0.86, 0.94, 0.75),
    # 97.7, 97.5, 96.9, 97.7 %, 1 of 132 emotional lines refused; issue 23's targets are
    # 80 / 80 / 85 / 65 % and <= 5 % refused
    "bundled:chat-ja-dev": Floor(164, 0.95, 0.95, 0.95, 0.93, refused=0.05),
    # 2ch, Niconico, superchats, games, keigo, romaji, emoji, kaomoji, Kansai dialect,
    # half-width: 97.3, 97.3, 98.4, 96.6 %
    "bundled:chat-ja-styles-dev": Floor(358, 0.93, 0.93, 0.9, refused=0.05),
    # dialects other than Kansai, sports, cooking, mahjong, alerts (the emotion mostly in the
    # situation): 76.0, 76.1, 93.8, 66.4 %
    "bundled:chat-ja-situations-dev": Floor(157, 0.7, 0.7, 0.9, 0.6, refused=0.32),
}


@pytest.mark.parametrize("name", list(FLOORS))
def test_each_dev_set_stays_at_its_measured_level(
        name: str, capsys: pytest.CaptureFixture[str]) -> None:
    floor = FLOORS[name]
    assert main(["evaluate", name, "--json", "--misses"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == floor.n
    assert out["top1"] >= floor.top1
    assert out["balanced_accuracy"] >= floor.balanced
    assert out["neutral_calm"] >= floor.calm
    if floor.visible is not None:
        assert out["visible"] >= floor.visible
    if floor.refused is not None:
        emotional = [line for line in out["lines"] if line["label"] != "neutral"]
        refused = [line["text"] for line in emotional if not line["words"]]
        assert len(refused) <= floor.refused * len(emotional), (len(refused), refused)
