"""The sentence reader's gathers (``take``) give exactly what indexing the arrays by the
line's buckets gives: its readings do not move by a bit for being faster."""

from __future__ import annotations

import numpy as np

from streamer.bench.pipeline import CHAT_LINES, JA_LINES, OTHER_LINES, varied_lines
from streamer.meaning.reader import (
    LONG_SHARE,
    LONG_WORDS,
    NEUTRAL,
    READER_LABELS,
    line_features,
    line_words,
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
    if (reader.long_weights is not None and reader.long_bias is not None
            and line_words(text) >= LONG_WORDS):
        long = values @ reader.long_weights[index].astype(np.float32) + reader.long_bias
        out = np.float32(1.0 - LONG_SHARE) * out + np.float32(LONG_SHARE) * long
    return [float(v) for v in out]


def test_logits_equal_the_indexed_form_bit_for_bit() -> None:
    reader = shipped_reader()
    varied = varied_lines("en", 300)
    long = [" ".join(varied[i : i + 4]) for i in range(0, 80, 4)]  # comment-length lines
    lines = [*CHAT_LINES, *JA_LINES, *OTHER_LINES, "", "!!!", *varied, *long]
    assert any(line_words(line) >= LONG_WORDS for line in lines)  # the long-line reader too
    for line in lines:
        assert [float(v) for v in reader.logits(line)] == _indexed_logits(line), line


def test_probabilities_are_plain_floats_keyed_by_label() -> None:
    scores = shipped_reader().read("that was so scary").scores
    assert tuple(scores) == READER_LABELS and NEUTRAL in scores
    assert all(type(value) is float for value in scores.values())
    assert abs(sum(scores.values()) - 1.0) < 1e-9
