"""Corrections as a nudge of the sentence reader (streamer.corrections.nearest): lines like a
corrected one, in the reader's own TF-IDF space, read more as the corrected emotion."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from streamer.corrections.apply import with_nudge
from streamer.corrections.files import MAX_ENTRIES
from streamer.corrections.nearest import CAP, FULL, THRESHOLD, ReaderCorrections, reader_vector
from streamer.corrections.table import Correction, CorrectionTable
from streamer.meaning.reader import READER_LABELS, shipped_reader
from streamer.pipeline import Pipeline

DOOR = "don't open that door"
PLEASE = "please don't open the door"
UNRELATED = "so happy to see you"


def _table(*pairs: tuple[str, str]) -> CorrectionTable:
    return CorrectionTable.of(Correction(i, "local", text, label)
                              for i, (text, label) in enumerate(pairs, start=1))


def _cosine(a: str, b: str) -> float:
    reader = shipped_reader()
    (ia, va), (ib, vb) = reader_vector(reader, a), reader_vector(reader, b)
    common, at_a, at_b = np.intersect1d(ia, ib, assume_unique=True, return_indices=True)
    return float(va[at_a] @ vb[at_b]) if len(common) else 0.0


def test_the_similarity_is_the_readers_own_cosine() -> None:
    nearest = ReaderCorrections(_table((DOOR, "surprise"), (UNRELATED, "sadness")))
    sims = nearest.similarities(PLEASE)
    assert sims[0] == pytest.approx(_cosine(DOOR, PLEASE), abs=1e-6)
    assert sims[0] > THRESHOLD and sims[1] < 0.1
    assert nearest.similarities(DOOR)[0] == pytest.approx(1.0, abs=1e-6)
    assert list(nearest.similarities("")) == [0.0, 0.0]


def test_a_similar_line_moves_toward_the_corrected_emotion_an_unrelated_one_not_at_all() -> None:
    reader = shipped_reader()
    nearest = ReaderCorrections(_table((DOOR, "surprise")))
    before = reader.read(PLEASE)
    assert before.top == "fear"
    after = nearest(PLEASE, before.scores)
    assert max(READER_LABELS, key=lambda k: after[k]) == "surprise"
    assert sum(after.values()) == pytest.approx(1.0)
    nudge = nearest.nudge(PLEASE)
    assert nudge is not None and nudge.label == "surprise" and nudge.number == 1
    s = _cosine(DOOR, PLEASE)
    assert nudge.weight == pytest.approx(CAP * (s - THRESHOLD) / (FULL - THRESHOLD))
    unrelated = reader.read(UNRELATED).scores
    assert nearest(UNRELATED, unrelated) is unrelated and nearest.nudge(UNRELATED) is None


def test_the_pull_grows_with_similarity_and_is_capped() -> None:
    nearest = ReaderCorrections(_table((DOOR, "surprise")))
    same, near = nearest.nudge(DOOR), nearest.nudge(PLEASE)
    far = nearest.nudge("the door is open")
    assert same is not None and near is not None and far is not None
    assert same.weight == CAP  # the same line: the reader keeps a say
    assert same.weight > near.weight > far.weight > 0.0


def test_several_corrections_combine_mixed_by_weight_and_capped() -> None:
    one = ReaderCorrections(_table((DOOR, "surprise"))).nudge(PLEASE)
    two = ReaderCorrections(_table((DOOR, "surprise"),
                                   ("don't open the door", "surprise"))).nudge(PLEASE)
    mixed = ReaderCorrections(_table((DOOR, "surprise"),
                                     ("don't open the door", "anger"))).nudge(PLEASE)
    assert one is not None and two is not None and mixed is not None
    assert one.weight < two.weight <= CAP
    assert mixed.toward["surprise"] > 0.0 and mixed.toward["anger"] > 0.0
    assert sum(mixed.toward.values()) == pytest.approx(1.0)
    assert mixed.label == "anger" and mixed.number == 2  # the closer one
    calm = ReaderCorrections(_table((DOOR, "neutral")))
    moved = calm(PLEASE, shipped_reader().read(PLEASE).scores)
    assert max(READER_LABELS, key=lambda k: moved[k]) == "neutral"


def test_pure_and_a_new_table_reuses_the_old_vectors() -> None:
    table = _table((DOOR, "surprise"), (UNRELATED, "sadness"))
    first = ReaderCorrections(table)
    again = ReaderCorrections(table)
    p = shipped_reader().read(PLEASE).scores
    assert first(PLEASE, p) == again(PLEASE, p)
    grown = ReaderCorrections(table.with_added(Correction(3, "local", "open it", "anger")),
                              previous=first)
    assert len(grown) == 3
    assert grown.similarities(PLEASE)[:2] == pytest.approx(first.similarities(PLEASE))
    built = grown._built
    old = first._built
    assert built is not None and old is not None
    assert built.vectors[0] is old.vectors[0] and built.vectors[1] is old.vectors[1]
    shrunk = ReaderCorrections(table.without(1), previous=grown)
    assert shrunk.nudge(PLEASE) is None  # the door correction undone: nothing moves it


def test_one_built_on_first_use_by_one_thread() -> None:
    nearest = ReaderCorrections(_table((DOOR, "surprise")))
    assert nearest._built is None  # made on the event loop at once
    results: list[object] = []
    threads = [threading.Thread(target=lambda: results.append(nearest.nudge(PLEASE)))
               for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    built = nearest._built
    assert built is not None and len(results) == 4 and all(r == results[0] for r in results)
    nearest.nudge.cache_clear()
    assert nearest.nudge(PLEASE) == results[0] and nearest._built is built  # not built again


def test_a_full_channel_finds_the_closest_of_its_corrections() -> None:
    # MAX_ENTRIES corrections (the per-line cost is measured by kansei bench pipeline).
    texts = [f"line number {i} about topic {i % 37} and thing {i % 11}"
             for i in range(MAX_ENTRIES)]
    table = CorrectionTable.of(Correction(i + 1, "local", t, READER_LABELS[i % 7])
                               for i, t in enumerate(texts))
    nearest = ReaderCorrections(table)
    sims = nearest.similarities(texts[42])
    assert sims.shape == (MAX_ENTRIES,) and int(np.argmax(sims)) == 42
    assert nearest.similarities("完全に無関係")[0] == 0.0
    nudge = nearest.nudge(texts[42])
    assert nudge is not None and nudge.number == 43


def test_an_analysis_names_the_correction_that_nudged_its_reader(pipeline: Pipeline) -> None:
    nearest = ReaderCorrections(_table((DOOR, "surprise")))
    adjusted = pipeline.with_adjust(nearest)
    plain = pipeline.analyse(PLEASE)
    moved = with_nudge(adjusted.analyse(PLEASE), nearest)
    assert "adjusted" not in plain.reader
    assert moved.reader["adjusted"] == nearest.nudge(PLEASE).to_dict()  # type: ignore[union-attr]
    assert moved.reader["model"]["surprise"] > plain.reader["model"]["surprise"]
    assert max(moved.em, key=lambda e: moved.em[e]) == "surprise"
    assert max(plain.em, key=lambda e: plain.em[e]) != "surprise"
    same = with_nudge(adjusted.analyse(UNRELATED), nearest)
    assert "adjusted" not in same.reader
    assert same.to_dict() == pipeline.analyse(UNRELATED).to_dict()


def test_the_newest_correction_of_a_line_wins() -> None:
    nearest = ReaderCorrections(_table((DOOR, "fear"), ("DON'T open that door!", "surprise")))
    nudge = nearest.nudge(PLEASE)
    assert nudge is not None and nudge.label == "surprise" and nudge.number == 2
    assert nudge.toward["fear"] == 0.0


def test_a_nudge_that_fails_leaves_the_readers_own_reading(
        monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    from streamer.corrections import nearest as module

    def broken(*_: object) -> None:
        raise ValueError("boom")

    monkeypatch.setattr(module, "reader_vector", broken)
    p = shipped_reader().read(PLEASE).scores
    assert ReaderCorrections(_table((DOOR, "surprise")))(PLEASE, p) is p
    assert "corrections not applied to the sentence reader" in caplog.text


def test_a_long_corrected_line_keeps_its_strongest_features_only() -> None:
    from streamer.corrections.nearest import MAX_FEATURES, kept_vector

    reader = shipped_reader()
    long = " ".join(f"word{i} thing{i} stuff{i}" for i in range(60))
    full_index, _ = reader_vector(reader, long)
    index, values = kept_vector(reader, long)
    assert len(full_index) > MAX_FEATURES and len(index) == MAX_FEATURES
    assert list(index) == sorted(index) and float(values @ values) == pytest.approx(1.0)
    assert kept_vector(reader, DOOR)[0].tolist() == reader_vector(reader, DOOR)[0].tolist()
    nearest = ReaderCorrections(_table((long, "anger")))
    assert nearest.similarities(long)[0] > FULL  # still finds its own line
    built = nearest._built
    assert built is not None and len(built.values) == MAX_FEATURES
