"""The sentence reader's gathers (``take``) give exactly what indexing the arrays by the
line's buckets gives: its readings do not move by a bit for being faster."""

from __future__ import annotations

import math

import numpy as np

from streamer.bench.pipeline import CHAT_LINES, JA_LINES, OTHER_LINES, varied_lines
from streamer.meaning.reader import (
    COMMENT_FLOOR,
    LONG_SHARE,
    NEUTRAL,
    READER_LABELS,
    comment_features,
    line_features,
    shipped_reader,
)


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
    grade = _indexed_grade(text, index, values)
    if reader.long_weights is not None and reader.long_bias is not None and grade > 0.0:
        long = values @ reader.long_weights[index].astype(np.float32) + reader.long_bias
        share = np.float32(LONG_SHARE * grade)
        out = (np.float32(1.0) - share) * out + share * long
    return [float(v) for v in out]


def _indexed_grade(text: str, index: np.ndarray, values: np.ndarray) -> float:
    reader = shipped_reader()
    assert reader.gate is not None and reader.gate_weights is not None
    z = reader.gate[-1] + sum(w * f for w, f in zip(reader.gate[:-1], comment_features(text),
                                                     strict=True))
    z += float(values @ reader.gate_weights[index].astype(np.float32))
    probability = 1.0 / (1.0 + math.exp(-z))
    return max(0.0, (probability - COMMENT_FLOOR) / (1.0 - COMMENT_FLOOR))


def test_logits_equal_the_indexed_form_bit_for_bit() -> None:
    reader = shipped_reader()
    varied = varied_lines("en", 300)
    long = [" ".join(varied[i : i + 4]) for i in range(0, 80, 4)]  # comment-length lines
    lines = [*CHAT_LINES, *JA_LINES, *OTHER_LINES, "", "!!!", *varied, *long]
    assert any(reader.comment(line) > 0.0 for line in lines)  # the long-line reader too
    for line in lines:
        assert [float(v) for v in reader.logits(line)] == _indexed_logits(line), line


def test_probabilities_are_plain_floats_keyed_by_label() -> None:
    scores = shipped_reader().read("that was so scary").scores
    assert tuple(scores) == READER_LABELS and NEUTRAL in scores
    assert all(type(value) is float for value in scores.values())
    assert abs(sum(scores.values()) - 1.0) < 1e-9
