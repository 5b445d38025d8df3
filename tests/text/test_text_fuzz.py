"""Arbitrary junk never breaks text processing (the engine analyses every chat event)."""

from __future__ import annotations

import math
import random

from streamer.text.analysis import STRENGTH_MAX, TextAnalyzer

ALPHABET = (
    "abcdefghijklmnopqrstuvwxyz ABCDEFGHIJKLMNOPQRSTUVWXYZ  '’-!?.,:;()<>^_@#/\\\"*&%$0123456789"
    "\n\t\r\x00\x07\u200b\u0301\u00e9\u00df\u4e00\u3042\u0627\ufb01\ue000\ue001"
    "😂👍🏽🇯🇵❤️‍🔥🫠\U0001f9d1\u200d\U0001f4bb"
)


def test_random_text_never_raises_and_stays_in_range() -> None:
    words = {"happy": "happy", "sad": "sad", "so": "so", "lol": "lol", "not": "not"}
    analyzer = TextAnalyzer(words.get)
    rng = random.Random(20031213)
    for _ in range(400):
        length = rng.randint(0, 200)
        pieces = [rng.choice(ALPHABET) for _ in range(length)]
        if rng.random() < 0.5:
            pieces.insert(rng.randint(0, len(pieces)), rng.choice([" happy ", " sooo ", " NOT "]))
        result = analyzer.analyse("".join(pieces))
        assert len(result.terms) == len(result.words)
        assert all(math.isfinite(t.weight) for t in result.terms)
        assert 0.0 <= result.strength <= STRENGTH_MAX
