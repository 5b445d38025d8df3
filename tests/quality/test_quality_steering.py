"""Kansei Face's own affect lexicon: the steering of covered words, its propagation along
WordNet links, the agreement rule, the held-out split and the shipped file."""

from __future__ import annotations

import random
import tomllib
from collections import Counter
from collections.abc import Mapping
from importlib import resources

import numpy as np
import pytest

from streamer.meaning.default import DefaultModel, DefaultParams, relearn
from streamer.meaning.evaluate import WordReader, evaluate_model
from streamer.meaning.lexicon import (
    BUNDLED_SPLITS,
    Lexicon,
    LexiconEntry,
    bundled_lexicon,
    data_lexicon,
)
from streamer.meaning.model import EmotionModel
from streamer.meaning.space import FloatArray, SemanticSpace, build_space
from streamer.meaning.steering import (
    AFFECT_FILE,
    Steering,
    affect_entries,
    affect_split,
    agreeing,
    propagated,
    steering_targets,
)
from streamer.meaning.term import Term
from streamer.meaning.wordnet import WordNet
from streamer.pipeline import Pipeline
from streamer.text.rules import DATA_DIR
from streamer.vocab import EMOTIONS

FEAR = EMOTIONS.index("fear")
JOY = EMOTIONS.index("happiness")


def _tiny_space() -> tuple[SemanticSpace, FloatArray]:
    """Four headwords over three basic words; items point along the first two axes."""
    rows = np.array([
        [1.0, 0.2, 0.0],  # cheer
        [0.1, 1.0, 0.3],  # gloom
        [0.0, 0.3, 1.0],  # spider: no emotion of its own
        [0.5, 0.5, 0.5],  # table
    ])
    space = build_space(rows, ["cheer", "gloom", "spider", "table"], ["a", "b", "c"])
    items = np.zeros((len(EMOTIONS), space.rank))
    items[JOY] = space.map_vector(np.array([1.0, 0.0, 0.0]))
    items[FEAR] = space.map_vector(np.array([0.0, 0.0, 1.0])) + 0.1
    items[EMOTIONS.index("sadness")] = space.map_vector(np.array([0.0, 1.0, 0.0]))
    for k in range(len(EMOTIONS)):
        if not items[k].any():
            items[k] = space.map_vector(np.array([0.3, -0.2, 0.1])) * (k + 1)
    return space, items


def test_lookup_gives_targets_of_steered_rows_and_zeros_elsewhere() -> None:
    targets = np.zeros((2, len(EMOTIONS)))
    targets[0, FEAR], targets[1, JOY] = 1.0, 0.5
    steering = Steering(np.array([3, 7]), targets)
    looked = steering.lookup([7, 0, 3, 9])
    assert looked[0, JOY] == 0.5 and looked[2, FEAR] == 1.0
    assert not looked[1].any() and not looked[3].any()
    assert not Steering.empty().lookup([1, 2]).any()
    with pytest.raises(ValueError):
        Steering(np.array([7, 3]), targets)


def test_only_listed_headwords_are_steered() -> None:
    space, _items = _tiny_space()
    entries = [LexiconEntry("spider", "fear"), LexiconEntry("cheers", "happiness"),
               LexiconEntry("unknownword", "anger")]
    steering = steering_targets(space, entries)
    assert list(steering.indices) == [space.index_of("spider")]
    assert steering.targets[0, FEAR] == 1.0 and steering.targets[0].sum() == 1.0


def test_a_steered_word_is_its_row_plus_a_pull_toward_its_item() -> None:
    space, items = _tiny_space()
    steering = steering_targets(space, [LexiconEntry("spider", "fear")])
    plain = DefaultModel(space, items, {})
    for beta in (0.5, 1.0, 3.0):
        model = DefaultModel(space, items, {}, steering=steering, steer_weight=beta)
        u = space.map_headword("spider")
        steered = u + beta * np.linalg.norm(u) * items[FEAR] / np.linalg.norm(items[FEAR])
        expected = items @ steered / (np.linalg.norm(items, axis=1) * np.linalg.norm(steered))
        got = model.score([Term("spider")])
        assert [got.signed[e] for e in EMOTIONS] == pytest.approx(expected, abs=1e-9)
        assert got.signed["fear"] > plain.score([Term("spider")]).signed["fear"]
    # Unsteered words read exactly as before.
    model = DefaultModel(space, items, {}, steering=steering)
    assert model.score([Term("table")]).signed == pytest.approx(
        plain.score([Term("table")]).signed)


def test_fast_path_equals_literal_path_with_steering_and_negation() -> None:
    space, items = _tiny_space()
    pulls = {2: np.zeros(len(EMOTIONS)), 3: np.zeros(len(EMOTIONS))}  # spider, table
    pulls[2][FEAR] = 1.0
    pulls[3][[JOY, FEAR]] = 0.3, 0.2  # a propagated, mixed pull
    assert space.index_of("spider") == 2 and space.index_of("table") == 3
    steering = Steering(np.array([2, 3]), np.stack([pulls[2], pulls[3]]))
    model = DefaultModel(space, items, {}, steering=steering)
    rng = random.Random(3)
    words = ["cheer", "gloom", "spider", "table"]
    for _ in range(50):
        terms = [Term(w, rng.choice([1.0, -1.0, 2.0, 0.5]))
                 for w in rng.sample(words, rng.randint(1, 4))]
        assert model.score(terms).signed == pytest.approx(
            model.score(terms, fast=False).signed, abs=1e-9)
    # "not spider": the pull flips with the word.
    assert model.score([Term("spider", -1.0)]).signed["fear"] < 0


def test_propagation_pulls_linked_words_by_the_share_of_labelled_links() -> None:
    rows = np.eye(4)
    space = build_space(rows, ["spider", "tarantula", "arachnid", "chair"], ["a", "b", "c", "d"])
    direct = steering_targets(space, [LexiconEntry("spider", "fear")])
    edges = [("tarantula", "@", "spider"), ("arachnid", "~", "spider"),
             ("arachnid", "~", "mite"), ("arachnid", "~", "tick"), ("arachnid", "~", "chair")]
    out = propagated(space, direct, edges, [], relations=(("@", 1.0), ("~", 0.3)),
                     gamma=0.5, min_share=0.3, rounds=1)
    pulls = dict(zip(out.indices.tolist(), out.targets, strict=True))
    # tarantula's only link leads to spider: half a fear pull.
    assert pulls[space.index_of("tarantula")][FEAR] == pytest.approx(0.5)
    # arachnid has one labelled link of four (share 0.25 < 0.3): left alone.
    assert space.index_of("arachnid") not in pulls
    # spider keeps its own one-hot target.
    assert pulls[space.index_of("spider")][FEAR] == 1.0
    looser = propagated(space, direct, edges, [], relations=(("@", 1.0), ("~", 0.3)),
                        gamma=0.5, min_share=0.2, rounds=1)
    arachnid = dict(zip(looser.indices.tolist(), looser.targets, strict=True))[
        space.index_of("arachnid")]
    assert arachnid[FEAR] == pytest.approx(0.5 * 0.25)
    # Synonyms (lemmas of one synset) link too.
    syn = propagated(space, direct, [], [("spider", "chair")], gamma=0.5, min_share=0.1)
    assert space.index_of("chair") in syn.indices.tolist()


def test_a_second_round_spreads_from_the_words_the_first_reached() -> None:
    rows = np.eye(3)
    space = build_space(rows, ["spider", "tarantula", "wolf_spider"], ["a", "b", "c"])
    direct = steering_targets(space, [LexiconEntry("spider", "fear")])
    edges = [("tarantula", "@", "spider"), ("wolf_spider", "@", "tarantula")]
    one = propagated(space, direct, edges, [], relations=(("@", 1.0),), gamma=0.5,
                     min_share=0.1, rounds=1)
    assert space.index_of("wolf_spider") not in one.indices.tolist()
    two = propagated(space, direct, edges, [], relations=(("@", 1.0),), gamma=0.5,
                     min_share=0.1, rounds=2)
    pulls = dict(zip(two.indices.tolist(), two.targets, strict=True))
    assert pulls[space.index_of("wolf_spider")][FEAR] == pytest.approx(0.25)
    assert pulls[space.index_of("tarantula")][FEAR] == pytest.approx(0.5)


def _propagated_word_by_word(
    space: SemanticSpace,
    steering: Steering,
    edges: list[tuple[str, str, str]],
    synsets: list[tuple[str, ...]],
    relations: tuple[tuple[str, float], ...],
    gamma: float,
    min_share: float,
    rounds: int,
) -> Steering:
    """The propagation as the plain loop over every word of the graph, one at a time."""
    weights = dict(relations)
    graph: dict[str, dict[str, float]] = {}

    def link(a: str, b: str, weight: float) -> None:
        if a != b:
            row = graph.setdefault(a, {})
            row[b] = max(row.get(b, 0.0), weight)

    for lemmas in synsets:
        for a in lemmas:
            for b in lemmas:
                link(a.lower(), b.lower(), 1.0)
    for a, symbol, b in edges:
        if weights.get(symbol):
            link(a.lower(), b.lower(), weights[symbol])
    rows = {int(i): steering.targets[n] for n, i in enumerate(steering.indices)}
    for _round in range(rounds):
        sources = {space.headwords[i]: target for i, target in rows.items()}
        reached = {}
        for word, links in graph.items():
            index = space.index_of(word)
            if index is None or index in rows or space.row_size(index) == 0:
                continue
            total = sum(links.values())
            pull = np.zeros(len(EMOTIONS))
            for neighbour, weight in links.items():
                if neighbour in sources:
                    pull += weight * sources[neighbour]
            if pull.any() and float(pull.sum()) / total >= min_share:
                reached[index] = gamma * pull / total
        rows.update(reached)
    indices = np.array(sorted(rows), dtype=np.int64)
    return Steering(indices, np.stack([rows[int(i)] for i in indices]))


def test_propagation_sums_exactly_as_word_by_word() -> None:
    # The build visits only the words linked to a source and adds all words' terms at once;
    # the cached steering must stay bit for bit what one word at a time gives.
    rng = np.random.default_rng(7)
    words = [f"w{n}" for n in range(300)]
    rows = rng.random((300, 5)) * (rng.random((300, 5)) < 0.5)
    rows[:10] = 0.0  # headwords without a row are never pulled
    space = build_space(rows, words, ["a", "b", "c", "d", "e"])
    relations = (("@", 1.0), ("~", 0.3), ("&", 0.7))
    pool = [*words, "Outside", "w3".upper()]  # not headwords; mixed case
    edges = [(str(rng.choice(pool)), str(rng.choice(["@", "~", "&", "!"])), str(rng.choice(pool)))
             for _ in range(3000)]
    synsets = [tuple(str(w) for w in rng.choice(pool, size=int(rng.integers(1, 5))))
               for _ in range(150)]
    steered = np.sort(rng.choice(np.arange(10, 300), size=20, replace=False)).astype(np.int64)
    direct = Steering(steered, rng.random((20, len(EMOTIONS))))
    for rounds in (1, 2, 3):
        got = propagated(space, direct, edges, synsets, relations=relations,
                         synonym_weight=1.0, gamma=0.5, min_share=0.05, rounds=rounds)
        want = _propagated_word_by_word(space, direct, edges, synsets, relations, 0.5, 0.05,
                                        rounds)
        assert len(got) > len(direct)
        assert got.indices.tobytes() == want.indices.tobytes()
        assert got.targets.dtype == want.targets.dtype
        assert got.targets.tobytes() == want.targets.tobytes()


def test_agreement_keeps_the_dictionary_reading_of_its_own_emotion_words() -> None:
    entries = [LexiconEntry("worrying", "fear"), LexiconEntry("gleeful", "happiness"),
               LexiconEntry("spider", "fear")]
    readings = {"worrying": "sadness", "gleeful": "happiness"}
    kept = agreeing(entries, {"worrying", "gleeful"}, readings.get)
    assert [e.word for e in kept] == ["gleeful", "spider"]


def test_split_is_a_fixed_function_that_keeps_word_families_together() -> None:
    assert affect_split("terrify") == affect_split("terrified") == affect_split("terrifying")
    words = data_lexicon(AFFECT_FILE).words
    dev = [w for w in words if affect_split(w) == "dev"]
    assert 0.15 <= len(dev) / len(words) <= 0.25
    assert affect_entries(data_lexicon(AFFECT_FILE).entries, "dev") == [
        e for e in data_lexicon(AFFECT_FILE).entries if e.word in set(dev)]
    with pytest.raises(ValueError):
        affect_entries([], "test")


def test_bundled_affect_lexicon_is_authored_broad_and_usable(
    default_model: EmotionModel, pipeline: Pipeline
) -> None:
    text = resources.files("streamer.meaning.data").joinpath(AFFECT_FILE).read_text("utf-8")
    header = "".join(line for line in text.splitlines(True) if line.startswith("#"))
    assert "authored for Kansei Face" in header and "MIT" in header
    lexicon = data_lexicon(AFFECT_FILE)
    counts = Counter(e.emotion for e in lexicon.entries)
    assert len(lexicon) >= 5000
    assert min(counts[e] for e in EMOTIONS) >= 250, counts
    # Every word is a headword of the model or read by the text step (slang tables).
    unusable = [w for w in lexicon.words
                if default_model.lemmatize(w) is None and pipeline.read(w).empty]
    assert unusable == []


@pytest.mark.parametrize(
    ("word", "expected"),
    [("spider", "fear"), ("funeral", "sadness"), ("garbage", "disgust"),
     ("birthday", "happiness"), ("betrayal", "anger"), ("bombshell", "surprise")],
)
def test_associated_words_read_as_people_associate_them(
    default_model: EmotionModel, word: str, expected: str
) -> None:
    assert dict((e.word, e.emotion) for e in data_lexicon(AFFECT_FILE).entries)[word] == expected
    values = default_model.correlations([Term(word)])
    assert max(EMOTIONS, key=lambda e: values[e]) == expected, values


def test_steered_dictionary_emotion_words_keep_their_dictionary_reading(
    default_model: EmotionModel,
) -> None:
    assert isinstance(default_model, DefaultModel)
    unsteered = DefaultModel(default_model.space, default_model.items, {})
    authored = {e.word: e.emotion for e in data_lexicon(AFFECT_FILE).entries}
    checked = 0
    for split in BUNDLED_SPLITS:
        for word in bundled_lexicon(split).words:
            label = authored.get(word)
            index = default_model.space.index_of(word)
            if label is None or index is None:
                continue
            target = default_model.steering.lookup([index])[0]
            if target.max() < 1.0:  # not steered directly
                continue
            values = unsteered.correlations([Term(word)])
            assert max(EMOTIONS, key=lambda e: values[e]) == label, word
            checked += 1
    assert checked > 300


def test_chat_senses_agree_with_the_authored_labels(pipeline: Pipeline) -> None:
    authored = {e.word: e.emotion for e in data_lexicon(AFFECT_FILE).entries}
    senses = tomllib.loads((DATA_DIR / "senses.toml").read_text("utf-8"))
    compared = 0
    for word, entry in senses.items():
        if word not in authored or not entry["words"]:
            continue
        # the senses are the lexicon's: its reading before the sentence reader is fused in
        # (a lone chat word such as "shook" the reader may read otherwise: "i'm shook")
        expression = pipeline.analyse(word)
        assert expression.reader, word
        values: Mapping[str, float] = expression.reader["lexicon"]
        assert max(EMOTIONS, key=lambda e: values[e]) == authored[word], word
        compared += 1
    assert compared >= 10


def _reader(pipeline: Pipeline) -> WordReader:
    # What ``kansei evaluate`` does for a word the dictionary lacks: the text step.
    def read(word: str) -> tuple[list[Term], str] | None:
        reading = pipeline.read(word)
        return None if reading.empty else (list(reading.terms), ", ".join(reading.words))

    return read


def test_held_out_authored_words_regression_guard(
    default_model: EmotionModel, pipeline: Pipeline, wordnet: WordNet
) -> None:
    # Measured when round 6 shipped: 76.1 % top-1, 74.6 % balanced on the 1,190 held-out
    # authored words (the model learning from the other 80 % only; before round 6: 57.2 /
    # 55.1). The guard sits a little below, to catch regressions.
    assert isinstance(default_model, DefaultModel)
    # the worker's parse (the users of the wordnet fixture share one worker: markers.SHARED)
    held_out = relearn(default_model, DefaultParams(affect_part="train"), wordnet=wordnet)
    dev = Lexicon(tuple(affect_entries(data_lexicon(AFFECT_FILE).entries, "dev")), "dev")
    text_step = Pipeline(held_out, speller=pipeline.speller)
    figures = evaluate_model(held_out, dev, _reader(text_step))
    assert figures.coverage == 1.0
    assert figures.top1_all >= 0.73
    assert figures.balanced_all >= 0.71
    # The shipped model learned these words, so it reads (almost) all of them as labelled.
    assert evaluate_model(default_model, dev).top1_all >= 0.95
