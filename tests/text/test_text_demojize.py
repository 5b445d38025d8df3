"""The piecewise, remembered emoji names of :func:`streamer.text.tokens.demojize` equal the
emoji package's own reading of the whole text, whatever surrounds an emoji."""

from __future__ import annotations

import random

import emoji
import pytest

from streamer.pipeline import Pipeline
from streamer.text import tokens
from streamer.text.tokens import demojize

_DELIMITERS = (f" {tokens._OPEN}", f"{tokens._CLOSE} ")


def _whole(text: str) -> str:
    return emoji.demojize(text, delimiters=_DELIMITERS)


def test_every_emoji_reads_as_in_the_whole_text() -> None:
    keys = list(emoji.EMOJI_DATA)
    rng = random.Random(23)
    for key in keys:
        left, right = rng.choice(["", " ", "a", "\u200d", "\ufe0f"]), rng.choice(["", " ", "!"])
        text = f"x{left}{key}{right}{rng.choice(keys)} y"
        assert demojize(text) == _whole(text), repr(text)


@pytest.mark.parametrize("seed", range(4))
def test_random_mixtures_of_emoji_parts_and_spaces(seed: int) -> None:
    rng = random.Random(seed)
    keys = list(emoji.EMOJI_DATA)
    parts = ["\u200d", "\ufe0f", "\ufe0e", "\u20e3", "#", "1", "\U0001f3fb", "\U0001f1fa",
             "\U0001f1f8", " ", "  ", "\t", "\n", "\u00a0", "\u3000", "a", "é", "草", "w"]
    for _ in range(3000):
        text = "".join(rng.choice(keys) if rng.random() < 0.3 else rng.choice(parts)
                       for _ in range(rng.randint(1, 12)))
        assert demojize(text) == _whole(text), repr(text)


def test_long_pieces_are_read_but_not_remembered() -> None:
    tokens._demojized.cache_clear()
    piece = "😂" * 100
    assert demojize(f"{piece} ok 😂") == _whole(f"{piece} ok 😂")
    assert tokens._demojized.cache_info().currsize == 1  # only the short piece


def test_warm_builds_the_emoji_search_tree(monkeypatch: pytest.MonkeyPatch,
                                           pipeline: Pipeline) -> None:
    # The package builds its tree on its first emoji (~10 ms): the first emoji line after
    # start-up paid for it, in the middle of a stream.
    import emoji.tokenizer

    monkeypatch.setattr(emoji.tokenizer, "_SEARCH_TREE", {})
    pipeline.warm()
    assert emoji.tokenizer._SEARCH_TREE  # built (it starts empty)
