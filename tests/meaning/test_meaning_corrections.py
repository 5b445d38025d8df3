"""Corrections: the pure adjustment, the channel files, and a real reading corrected."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

from streamer.corrections.apply import read_corrected, scores_of
from streamer.corrections.files import MAX_FILE_BYTES, CorrectionFiles, file_name
from streamer.corrections.table import (
    NEUTRAL,
    SCORE_KEYS,
    SIMILAR_FLOOR,
    Correction,
    CorrectionTable,
    adjust,
    content_words,
    label_of,
    similarity,
)
from streamer.errors import ConfigError
from streamer.pipeline import Pipeline
from streamer.vocab import EMOTIONS

DOOR = "don't open that door don't open that door"
FEARISH = {"happiness": 0.0, "surprise": 0.05, "fear": 0.1, "anger": 0.05, "disgust": 0.6,
           "sadness": 0.0, NEUTRAL: 0.2}


def _table(*pairs: tuple[str, str]) -> CorrectionTable:
    return CorrectionTable.of(Correction(i, "local", text, label)
                              for i, (text, label) in enumerate(pairs, start=1))


def _top(scores: object) -> str:
    assert isinstance(scores, dict) or hasattr(scores, "items")
    return max(SCORE_KEYS, key=lambda k: scores[k])  # type: ignore[index]


def test_labels_take_aliases_and_calm_and_refuse_the_rest_with_the_list() -> None:
    assert label_of("joy") == "happiness" and label_of(" Calm ") == NEUTRAL
    assert label_of("neutral") == NEUTRAL and label_of("SURPRISE") == "surprise"
    with pytest.raises(ConfigError, match=r"use one of happiness.*calm"):
        label_of("hungry")
    with pytest.raises(ConfigError):
        label_of(3)


def test_the_same_line_reads_as_the_corrected_emotion_whatever_its_case_and_spacing() -> None:
    table = _table((DOOR, "fear"))
    out = adjust(table, "DON'T open that door!!  don't open that door", FEARISH)
    assert out.weight == 1.0 and out.label == "fear" and out.number == 1
    assert out.scores["fear"] == 1.0 and sum(out.scores.values()) == pytest.approx(1.0)


def test_a_similar_line_moves_toward_it_an_unrelated_one_not_at_all() -> None:
    table = _table((DOOR, "fear"))
    similar = adjust(table, "dont open that door please", FEARISH)
    assert 0.0 < similar.weight < 1.0
    assert similar.scores["fear"] > FEARISH["fear"] + 0.2
    assert _top(similar.scores) == "fear"
    unrelated = adjust(table, "what a lovely stream today", FEARISH)
    assert unrelated.weight == 0.0 and dict(unrelated.scores) == pytest.approx(FEARISH)


def test_the_weight_falls_with_dissimilarity() -> None:
    table = _table((DOOR, "fear"))
    lines = ["don't open that door don't open that", "please don't open the door",
             "please open the door", "open the window"]
    sims = [similarity(DOOR, line) for line in lines]
    weights = [adjust(table, line, FEARISH).weight for line in lines]
    assert sims == sorted(sims, reverse=True), sims
    assert weights == sorted(weights, reverse=True) and weights[0] > weights[2], weights
    assert similarity(DOOR, "hello") < SIMILAR_FLOOR


def test_content_words_become_channel_entries() -> None:
    assert content_words("the goldfish is so GONE, rip") == ("goldfish", "gone", "rip")
    table = _table(("rip the goldfish, he lived a good life", "sadness"))
    assert "goldfish" in table.words and "the" not in table.words
    happy = {"happiness": 0.8, NEUTRAL: 0.2}
    out = adjust(table, "my goldfish", happy)
    assert out.weight > 0.0 and out.scores["sadness"] > 0.0 and out.label == "sadness"


def test_the_newest_correction_of_a_line_wins_and_conflicting_similar_ones_mix() -> None:
    table = _table((DOOR, "fear"), (DOOR, "surprise"))
    assert adjust(table, DOOR, FEARISH).label == "surprise"
    mixed = _table(("open that door now", "fear"), ("open that door later", "anger"))
    out = adjust(mixed, "open that door", FEARISH)
    assert out.scores["fear"] > FEARISH["fear"] and out.scores["anger"] > FEARISH["anger"]


def test_bad_scores_are_made_safe() -> None:
    table = _table((DOOR, "fear"))
    out = adjust(table, "nothing alike", {"fear": float("nan"), "anger": -3.0})
    assert out.scores[NEUTRAL] == 1.0
    assert adjust(CorrectionTable(), "x", {"fear": 2.0, NEUTRAL: 2.0}).scores["fear"] == 0.5


# -- files ---------------------------------------------------------------------------------
def test_a_file_per_channel_with_a_safe_name(tmp_path: Path) -> None:
    files = CorrectionFiles(tmp_path)
    files.add("twitch:#Aki", DOOR, "fear", source="ws")
    files.add("twitch:#aki", "so tense", "calm", source="chat", user="mod")
    names = sorted(p.name for p in tmp_path.iterdir())
    assert len(names) == 2 and all(n.startswith("twitch_aki-") for n in names)
    assert file_name("../../etc/passwd").startswith("etc_passwd-")
    assert file_name("CON").startswith("con-")
    assert files.channels() == ["twitch:#Aki", "twitch:#aki"]
    assert [c.label for c in CorrectionFiles(tmp_path).table("twitch:#aki").corrections] \
        == [NEUTRAL]


def test_undo_takes_back_the_newest_or_a_numbered_one_and_is_kept(tmp_path: Path) -> None:
    files = CorrectionFiles(tmp_path)
    for text in ("one", "two", "three"):
        files.add("local", text, "anger")
    assert files.undo("local").text == "three"
    assert files.undo("local", 1).text == "one"
    assert [c.text for c in CorrectionFiles(tmp_path).table("local").corrections] == ["two"]
    with pytest.raises(ConfigError, match="no correction 7; see kansei corrections list"):
        files.undo("local", 7)
    files.undo("local")
    with pytest.raises(ConfigError, match="no corrections to undo"):
        files.undo("local")


def test_a_table_is_bounded_and_a_text_is_cut(tmp_path: Path) -> None:
    files = CorrectionFiles(tmp_path, max_entries=2)
    files.add("local", "x" * 2000, "fear")
    assert len(files.table("local").corrections[0].text) == 500
    files.add("local", "b", "fear")
    with pytest.raises(ConfigError, match="the most kept; undo some first"):
        files.add("local", "c", "fear")
    with pytest.raises(ConfigError, match="empty"):
        files.add("other", "   ", "fear")


def test_a_corrupt_file_is_one_warning_an_empty_table_and_is_moved_aside(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    files = CorrectionFiles(tmp_path)
    path = files.path("local")
    path.write_bytes(b'{"number": 1, "channel": "local", "text": "hi"\n\xff\xfe')
    with caplog.at_level(logging.WARNING):
        assert not files.table("local").corrections
        assert not files.table("local").corrections
    assert len([r for r in caplog.records if "cannot be read" in r.getMessage()]) == 1
    files.add("local", "fresh", "happiness")
    assert path.with_name(path.name + ".bad").exists()
    assert [c.text for c in CorrectionFiles(tmp_path).table("local").corrections] == ["fresh"]


@pytest.mark.parametrize("body", [
    b"[1, 2]\n",
    json.dumps({"number": 1, "channel": "local", "text": "a", "label": "hungry"}).encode(),
    json.dumps({"number": 1, "channel": "elsewhere", "text": "a", "label": "fear"}).encode(),
    b"[" * 100_000,
    b" " * (MAX_FILE_BYTES + 1),
])
def test_what_is_not_a_corrections_file_reads_as_none(tmp_path: Path, body: bytes) -> None:
    files = CorrectionFiles(tmp_path)
    files.path("local").write_bytes(body)
    assert not files.table("local").corrections


def test_warm_reads_every_channels_file(tmp_path: Path) -> None:
    CorrectionFiles(tmp_path).add("twitch:#a", DOOR, "fear")
    CorrectionFiles(tmp_path).add("local", DOOR, "anger")
    files = CorrectionFiles(tmp_path)
    assert files.warm() == 2 and set(files._loaded) == {"twitch:#a", "local"}
    assert CorrectionFiles(tmp_path / "none").warm() == 0


def test_a_change_to_the_file_is_seen_by_another_reader(tmp_path: Path) -> None:
    serving, cli = CorrectionFiles(tmp_path), CorrectionFiles(tmp_path)
    serving.add("local", DOOR, "fear")
    assert len(serving.table("local")) == 1
    cli.undo("local")
    assert len(serving.table("local")) == 0


def test_a_folder_that_cannot_be_written_is_a_clear_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ConfigError, match=r"cannot store corrections.*KANSEI_CONFIG_DIR"):
        CorrectionFiles(blocker / "corrections").add("local", "a", "fear")


# -- a real reading ------------------------------------------------------------------------
def test_a_reading_corrected_the_same_line_a_similar_one_not_an_unrelated_one(
        pipeline: Pipeline) -> None:
    before = pipeline.analyse(DOOR)
    assert scores_of(before)["surprise"] < 0.5
    table = _table((DOOR, "surprise"))
    same = read_corrected(table, pipeline.analyse(DOOR))
    assert max(EMOTIONS, key=lambda e: same.em[e]) == "surprise" and same.em["surprise"] == 100.0
    assert same.corrected is not None and same.corrected["label"] == "surprise"
    assert same.to_dict()["corrected"]["weight"] == 1.0 and same.gain > 0.5
    assert max(same.intensity.values()) > 0.0
    similar = read_corrected(table, pipeline.analyse("don't open that door!"))
    assert similar.em["surprise"] > pipeline.analyse("don't open that door!").em["surprise"]
    unrelated = pipeline.analyse("so happy to see you all")
    assert read_corrected(table, unrelated) is unrelated
    assert "corrected" not in unrelated.to_dict()


def test_a_calm_correction_calms_the_line(pipeline: Pipeline) -> None:
    text = "I hate mondays"
    assert pipeline.analyse(text).gain > 0.2
    calm = read_corrected(_table((text, "calm")), pipeline.analyse(text))
    assert calm.gain == 0.0 and not any(calm.intensity.values())


def test_an_unread_line_can_be_corrected_into_an_emotion(pipeline: Pipeline) -> None:
    text = "zxqv blorp"
    reading = pipeline.analyse(text)
    assert reading.gain == 0.0
    shown = read_corrected(_table((text, "surprise")), reading)
    assert shown.em["surprise"] == 100.0 and shown.gain == 1.0


def test_a_table_grown_one_by_one_reads_as_one_built_at_once() -> None:
    pairs = [(DOOR, "fear"), ("rip the goldfish", "sadness"), ("open the door now", "anger"),
             ("what game is this", "calm"), ("don't open it", "surprise")]
    grown = CorrectionTable()
    for i, (text, label) in enumerate(pairs, start=1):
        grown = grown.with_added(Correction(i, "local", text, label))
    built = _table(*pairs)
    for probe in ("open the door", "my goldfish", "don't open that door", "hello there"):
        a, b = adjust(grown, probe, FEARISH), adjust(built, probe, FEARISH)
        assert dict(a.scores) == pytest.approx(dict(b.scores)) and a.label == b.label
    assert adjust(built.without(1), DOOR, FEARISH).weight < 1.0
    assert dict(grown.words) == dict(built.words)
