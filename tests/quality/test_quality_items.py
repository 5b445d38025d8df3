"""The bundled WordNet-derived lexicon is reproducible from the dictionary alone."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from streamer.meaning.items import emotion_lexicon, emotion_synsets, split_of, write_splits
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
