"""The bundled WordNet-derived lexicon is reproducible from the dictionary alone."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from streamer.meaning.items import (
    emotion_lexicon,
    emotion_synsets,
    gloss_labels,
    gloss_lexicon,
    split_of,
    write_splits,
)
from streamer.meaning.lexicon import data_lexicon
from streamer.meaning.wordnet import WordNet


def test_bundled_splits_regenerate_exactly(wordnet: WordNet, tmp_path: Path) -> None:
    sizes = write_splits(wordnet, tmp_path)
    assert sum(sizes.values()) > 700
    data = resources.files("streamer.meaning.data")
    for split in ("train", "dev", "test"):
        name = f"wordnet_emotions_{split}.tsv"
        assert (tmp_path / name).read_text() == data.joinpath(name).read_text()


def test_trees_hold_the_expected_words(wordnet: WordNet) -> None:
    labels = emotion_lexicon(wordnet)
    for word, emotion in [("terror", "fear"), ("glee", "happiness"), ("fury", "anger"),
                          ("astonishment", "surprise"), ("revulsion", "disgust"),
                          ("grief", "sadness"), ("frightened", "fear"), ("joyful", "happiness")]:
        assert labels.get(word) == emotion, word
    # attribute pointers are not followed: the opposite pole stays out
    assert "fearless" not in labels
    assert all(len(ids) > 20 for ids in emotion_synsets(wordnet).values())


def test_split_is_a_fixed_function() -> None:
    assert {split_of(f"g{i}") for i in range(200)} == {"train", "dev", "test"}
    assert split_of("07519253-n") == split_of("07519253-n")


def test_gloss_labels_find_one_emotion_and_skip_negated_mentions() -> None:
    assert gloss_labels("a feeling of great joy") == {"happiness"}
    assert gloss_labels("free from fear") == set()
    assert gloss_labels("sudden fear and astonishment") == {"fear", "surprise"}
    assert gloss_labels("a wooden table") == set()


def test_gloss_lexicon_skips_synsets_that_share_a_lemma_with_excluded_words(
    wordnet: WordNet,
) -> None:
    full = gloss_lexicon(wordnet, ())
    assert full.get("acarophobia") == "fear"
    kept = gloss_lexicon(wordnet, ("acarophobia",))
    assert "acarophobia" not in kept
    assert len(kept) < len(full)


def test_bundled_gloss_labels_stay_clear_of_every_evaluation_split(wordnet: WordNet) -> None:
    bundled = data_lexicon("wordnet_gloss_train.tsv").entries
    assert len(bundled) > 400
    held = set(data_lexicon("wordnet_emotions_dev.tsv").words)
    held |= set(data_lexicon("wordnet_emotions_test.tsv").words)
    trained = set(data_lexicon("wordnet_emotions_train.tsv").words)
    trained |= set(data_lexicon("empath_train.tsv").words)
    for entry in bundled:
        assert entry.word not in held and entry.word not in trained, entry.word
        # each label comes from one of the word's own definitions naming that emotion alone
        senses = wordnet.synsets_of(entry.word)
        assert any(gloss_labels(s.definition) == {entry.emotion} for s in senses), entry.word
