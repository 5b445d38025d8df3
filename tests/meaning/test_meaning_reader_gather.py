"""The sentence reader's gathers (``take``) give exactly what indexing the arrays by the
line's buckets gives: its readings do not move by a bit for being faster."""

from __future__ import annotations

import numpy as np

from streamer.bench.pipeline import CHAT_LINES, JA_LINES, OTHER_LINES, varied_lines
from streamer.meaning.reader import NEUTRAL, READER_LABELS, line_features, shipped_reader


def _indexed_logits(text: str) -> list[float]:
    reader = shipped_reader()
    counts = line_features(text)
    if not counts:
        return [float(v) for v in reader.bias]
    index = np.fromiter(counts, dtype=np.int64, count=len(counts))
    tf = 1.0 + np.log(np.fromiter(counts.values(), dtype=np.float64, count=len(counts)))
    values = tf.astype(np.float32) * reader.idf[index].astype(np.float32)
    norm = float(np.sqrt(values @ values))
    if norm > 0.0:
        values /= norm
    out = values @ reader.weights[index].astype(np.float32) + reader.bias
    return [float(v) for v in out]


def test_logits_equal_the_indexed_form_bit_for_bit() -> None:
    reader = shipped_reader()
    lines = [*CHAT_LINES, *JA_LINES, *OTHER_LINES, "", "!!!", *varied_lines("en", 300)]
    for line in lines:
        assert [float(v) for v in reader.logits(line)] == _indexed_logits(line), line


def test_probabilities_are_plain_floats_keyed_by_label() -> None:
    scores = shipped_reader().read("that was so scary").scores
    assert tuple(scores) == READER_LABELS and NEUTRAL in scores
    assert all(type(value) is float for value in scores.values())
    assert abs(sum(scores.values()) - 1.0) < 1e-9
