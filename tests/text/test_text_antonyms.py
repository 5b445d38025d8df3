"""The shipped antonym table is exactly what WordNet gives by the documented rules."""

from __future__ import annotations

from pathlib import Path

import pytest

from streamer.errors import ConfigError
from streamer.meaning.wordnet import WordNet
from streamer.text.antonyms import antonym_of, build_antonyms, read_antonyms


def test_shipped_table_equals_a_fresh_build(wordnet: WordNet) -> None:
    assert read_antonyms() == build_antonyms(wordnet)


def test_rules_on_real_words(wordnet: WordNet) -> None:
    assert antonym_of(wordnet, "happy") == "unhappy"
    assert antonym_of(wordnet, "sad") == "glad"
    assert antonym_of(wordnet, "like") == "dislike"  # feeling verb before adjective "unlike"
    # action and thinking verbs name no opposite feeling
    assert antonym_of(wordnet, "know") is None  # not "ignore"
    assert antonym_of(wordnet, "stop") is None  # not "start"
    assert antonym_of(wordnet, "cool") == "warm"  # the adjective, not the verb "heat"
    assert antonym_of(wordnet, "love") == "hate"
    # satellite adjective -> its head's antonym (afraid -> unafraid)
    assert antonym_of(wordnet, "terrified") == "unafraid"
    # "unangry" is defined as "not angry": not a usable opposite
    assert antonym_of(wordnet, "angry") is None
    table = read_antonyms()
    assert all(a.isascii() and a[0].isalpha() and "_" not in a + b for a, b in table.items())


def test_malformed_table_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "antonyms.tsv"
    path.write_text("# header\nhappy\tunhappy\nbroken line\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"antonyms\.tsv:3"):
        read_antonyms(path)
    with pytest.raises(ConfigError, match="cannot read"):
        read_antonyms(tmp_path / "missing.tsv")
