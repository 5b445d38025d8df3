"""The basic vocabulary: open, ~2,000 words, affect words included, pluggable."""

from __future__ import annotations

import pytest

from streamer.errors import ConfigError
from streamer.meaning.vocabulary import (
    AFFECT_WORDS,
    NEGATION_CUES,
    STOPWORDS,
    Vocabulary,
    canonical_lemma,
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
    assert gloss_tokens("A well-known (usually) man's hat; doesn't fit") == [
        "a", "well-known", "(", "usually", ")", "man", "hat", ";", "not", "fit",
    ]


@pytest.mark.parametrize(
    ("token", "lemma"),
    [
        ("showing", "show"),  # inflected form reduced although "showing" is a noun lemma
        ("things", "thing"),
        ("running", "run"),  # exception list
        ("feelings", "feeling"),
        ("geese", "goose"),
        ("larger", "large"),
        ("feed", "feed"),  # not "fee" + -ed
        ("seed", "seed"),
        ("physics", "physics"),  # not a plural
        ("species", "species"),
        ("boss", "boss"),
        ("born", "born"),  # not a regular inflection: the lemma itself
        ("cheerful", "cheerful"),
        ("xyzzyish", None),
    ],
)
def test_canonical_lemma(wordnet, token, lemma) -> None:
    assert canonical_lemma(wordnet, token) == lemma


def test_default_vocabulary_holds_base_forms(default_vocabulary, wordnet) -> None:
    inflected = {w for w in default_vocabulary if canonical_lemma(wordnet, w) != w}
    # one reduction step: a plural of an -ing noun stays ("buildings" -> "building"); the
    # forced affect words may be inflected ("tears", "feeling"); nothing else
    assert len(inflected - set(AFFECT_WORDS)) <= 5
    assert {"showing", "things", "expressed", "marked"}.isdisjoint(default_vocabulary)
    assert {"show", "thing", "express", "mark"} <= set(default_vocabulary)
    assert {"ha", "wa", "doe"}.isdisjoint(default_vocabulary)  # not from has/was/does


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
