"""The basic vocabulary: open, ~2,000 words, affect words included, pluggable."""

from __future__ import annotations

import pytest

from streamer.errors import ConfigError
from streamer.meaning.vocabulary import (
    AFFECT_WORDS,
    NEGATION_CUES,
    STOPWORDS,
    Vocabulary,
    gloss_frequency_vocabulary,
    gloss_tokens,
    make_vocabulary,
    vocabulary_from_file,
)
from streamer.vocab import EMOTIONS


@pytest.fixture(scope="module")
def default_vocabulary(wordnet) -> Vocabulary:
    return gloss_frequency_vocabulary(wordnet)


def test_default_vocabulary_shape(default_vocabulary) -> None:
    assert len(default_vocabulary) == 2000
    assert list(default_vocabulary.words) == sorted(default_vocabulary.words)
    assert set(EMOTIONS) <= set(default_vocabulary)
    assert set(AFFECT_WORDS) <= set(default_vocabulary)
    assert not (STOPWORDS | NEGATION_CUES) & set(default_vocabulary)


def test_frequency_fills_the_rest(default_vocabulary) -> None:
    # the most used definition words of WordNet are in, rare ones are not
    for common in ("person", "make", "small", "body", "state", "act"):
        assert common in default_vocabulary
    assert "zygodactyl" not in default_vocabulary


def test_gloss_tokens() -> None:
    assert gloss_tokens("A well-known (usually) man's hat; not red") == [
        "a", "well-known", "(", "usually", ")", "man", "'", "s", "hat", ";", "not", "red",
    ]


def test_vocabulary_from_file(tmp_path, wordnet) -> None:
    path = tmp_path / "words.txt"
    path.write_text("# basic words\nhappy\nsad  # comment\nnotaword\nice cream\n", "utf-8")
    vocab = vocabulary_from_file(path, wordnet)
    assert vocab.words == ("happy", "sad", "ice_cream")
    assert make_vocabulary(wordnet, str(path)).words == vocab.words
    empty = tmp_path / "empty.txt"
    empty.write_text("notaword\n", "utf-8")
    with pytest.raises(ConfigError):
        vocabulary_from_file(empty, wordnet)


def test_unknown_vocabulary_name(wordnet) -> None:
    with pytest.raises(ConfigError, match="unknown vocabulary"):
        make_vocabulary(wordnet, "no-such-vocabulary")


def test_duplicate_words_refused() -> None:
    with pytest.raises(ConfigError):
        Vocabulary("x", ("a", "a"), "test")
