"""Every bundled chat dev set through the whole pipeline, as ``kansei evaluate`` measures it,
held to a floor a few lines below its measurement: a regression fails, noise does not. The
history of each set's figures is beside its row (docs/model-card.md, docs/quality-japanese.md,
docs/research/meaning-experiments.md)."""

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
    # Round 5 top-1 94.0, balanced 94.0, calm 95.8, visible 84.2 %; round 6 (steering) 94.4,
    # 94.6, 96.9, 91.6 %; round 7 added 64 lines (statements of game talk, chat vocabulary,
    # LULL) on which round 6's code scored 92.9, 93.3, 84.4, 90.0 % and round 7's 93.3, 93.7,
    # 97.8, 90.8 %. With the sentence reader's lift (issue 22, model card steps 6-9) 96.7,
    # 96.8, 94.8, 94.6 %: a few neutral statements of game talk are shown for many more felt
    # situations; issue 22 asks >= 90 % calm.
    "bundled:chat-dev": Floor(375, 0.91, 0.91, 0.91, 0.88),
    # Chat in 22 styles no training file covers: before the styles training lines 54.0, 54.0,
    # 98.0, 17.3 %; with them 64.7, 64.7, 98.0, 27.3 %; with the situations, calm and
    # variety lines (model card steps 4-9) 75.3, 75.3, 98.0, 57.3 %.
    "bundled:reader-chat-styles-dev": Floor(201, 0.62, 0.62, 0.95, 0.24),
    # Situations in 17 styles no training file covers: before its training lines 73.4, 73.4,
    # 97.1, 38.0 %; with them 81.2, 81.2, 97.1, 50.0 %; with the variety lines (step 9) 85.4,
    # 85.4, 98.5, 69.3 %; with the fit converged (step 11) 86.5, 86.5, 97.1, 67.7 %.
    "bundled:reader-chat-situations-dev": Floor(260, 0.78, 0.78, 0.95, 0.46),
    # 99.2, 99.2, 100, 99.2 %, 1 of 132 emotional lines refused; issue 23's targets are
    # 80 / 80 / 85 / 65 % and <= 5 % refused.
    "bundled:chat-ja-dev": Floor(164, 0.95, 0.95, 0.95, 0.93, refused=0.05),
    # 2ch, Niconico, superchats, games, keigo, romaji, emoji, kaomoji, Kansai dialect,
    # half-width; each round written before it was measured: round 1, 158 lines, 61.4 % top-1
    # and 47 of 127 emotional lines refused before the fixes; rounds 2 to 4 (72, 64, 64
    # lines), each written after the fixes before it, 75.0, 85.2 and 81.5 %; all four 96.6,
    # 96.6, 96.8, 96.6 %, 7 of 295 refused; with the sentence reader 98.3, 98.3, 98.4, 97.6 %.
    "bundled:chat-ja-styles-dev": Floor(358, 0.92, 0.92, 0.9, refused=0.05),
    # Dialects other than Kansai, sports, cooking, mahjong, alerts (the emotion mostly in the
    # situation), written before it was first measured: 32.8, 32.7, 100, 32.8 % with the
    # tables alone, 76 of 125 emotional lines refused; 65.6, 65.7, 100, 50.4 %, 28 refused,
    # with the sentence reader trained on Japanese lines too; 60.0, 60.0, 96.9, 52.8 %, 38
    # refused, with the English situations and calm lines beside them; 64.8, 64.9, 96.9,
    # 53.6 % with the reader's logits sharpened (model card step 8); 61.6, 61.6, 100, 51.2 %
    # with the English variety lines (step 9); 62.4, 62.4, 100, 52.8 % with the fit converged
    # (step 11).
    "bundled:chat-ja-situations-dev": Floor(157, 0.6, 0.6, 0.95, 0.45, refused=0.32),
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
