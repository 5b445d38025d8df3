"""The shipped default model: the paper's contexts, negation, calm neutral words, coverage,
and a regression guard on the bundled (licence-clean, held-out) WordNet test split."""

from __future__ import annotations

import random
from collections.abc import Mapping

import numpy as np
import pytest

from streamer.meaning.default import DefaultModel
from streamer.meaning.evaluate import evaluate_model
from streamer.meaning.lexicon import bundled_lexicon
from streamer.meaning.model import EmotionModel
from streamer.meaning.term import Term
from streamer.vocab import EMOTIONS


def scores(model: EmotionModel, *words: str | tuple[str, float]) -> Mapping[str, float]:
    terms = []
    for word in words:
        token, weight = (word, 1.0) if isinstance(word, str) else word
        lemma = model.lemmatize(token)
        assert lemma is not None, token
        terms.append(Term(lemma, weight))
    return model.correlations(terms)


def top(values: Mapping[str, float]) -> str:
    return max(EMOTIONS, key=lambda e: values[e])


def test_is_the_default_mmm(default_model: EmotionModel) -> None:
    assert default_model.name == "default"


@pytest.mark.parametrize(
    ("words", "expected"),
    [
        (("joy", "merry"), "happiness"),
        (("cheerful", "exciting"), "happiness"),
        (("sorrow", "dark"), "sadness"),
        (("terrifying",), "fear"),
        (("furious",), "anger"),
        (("astonished",), "surprise"),
        (("disgusting",), "disgust"),
        (("laughed",), "happiness"),
        (("weeping",), "sadness"),
    ],
)
def test_contexts_read_as_a_person_would(
    default_model: EmotionModel, words: tuple[str, ...], expected: str
) -> None:
    values = scores(default_model, *words)
    assert set(values) == set(EMOTIONS)
    assert all(v >= 0.0 for v in values.values())
    assert top(values) == expected, values


def test_negation_moves_the_face_away(default_model: EmotionModel) -> None:
    happy = scores(default_model, "happy")
    not_happy = scores(default_model, ("happy", -1.0))
    assert top(not_happy) != "happiness"
    assert not_happy["happiness"] < min(v for e, v in not_happy.items() if e != "happiness")
    assert not_happy["happiness"] < 0.2 * happy["happiness"]
    # "not sad" is not read as sad either
    assert top(scores(default_model, ("sad", -1.0))) != "sadness"


def test_intensity_weight_scales_nothing_but_the_centre(default_model: EmotionModel) -> None:
    # The centre is scaled to max |G| = 1, so a lone word's weight does not change its scores.
    plain = scores(default_model, "angry")
    strong = scores(default_model, ("angry", 2.0))
    assert strong == pytest.approx(plain)


@pytest.mark.parametrize("word", ["table", "window", "number", "seven", "street"])
def test_neutral_words_stay_calm(default_model: EmotionModel, word: str) -> None:
    neutral = scores(default_model, word)
    happy = scores(default_model, "happy")
    # low everywhere compared with a clear emotion word, and nearly uniform
    assert max(neutral.values()) < 0.5 * max(happy.values())
    assert max(neutral.values()) - min(neutral.values()) < 0.1


def test_scores_almost_every_single_word_lemma(
    default_model: EmotionModel, wordnet: object
) -> None:
    lemmas = sorted(w for w in wordnet.lemmas() if w.isalpha())  # type: ignore[attr-defined]
    sample = random.Random(20261213).sample(lemmas, 2000)
    scored = 0
    for word in sample:
        lemma = default_model.lemmatize(word)
        if lemma is None:
            continue
        values = default_model.correlations([Term(lemma)])
        scored += max(values.values()) > min(values.values())
    assert scored / len(sample) >= 0.98


def test_held_out_wordnet_split_regression_guard(
    default_model: EmotionModel, paper_model: EmotionModel
) -> None:
    # Measured when the model shipped: top-1 93.9 %, balanced 95.3 %, paper mode 42.7 % /
    # 46.7 % on these 213 words; round 4 95.8 / 96.3 %; round 6 (steering) 94.4 / 93.7 %.
    # The guard sits below that, to catch regressions only.
    test = bundled_lexicon("test")
    ours = evaluate_model(default_model, test)
    paper = evaluate_model(paper_model, test)
    assert ours.coverage >= 0.98
    assert ours.top1_all >= 0.92
    assert ours.balanced_all >= 0.91
    assert ours.top1_all >= paper.top1_all + 0.35
    assert ours.mean_rank_all < paper.mean_rank_all


def test_fast_path_equals_the_literal_mmm(default_model: EmotionModel) -> None:
    # The sparse fast path must give exactly the subspace computation in the space.
    assert isinstance(default_model, DefaultModel)
    score = default_model.score
    words = ["joy", "merry", "sorrow", "dark", "table", "terrifying", "kitchen", "laugh"]
    rng = random.Random(7)
    for _ in range(40):
        chosen = rng.sample(words, rng.randint(1, 4))
        terms = [Term(w, rng.choice([1.0, -1.0, 1.5, 0.5])) for w in chosen]
        fast = score(terms).signed
        literal = score(terms, fast=False).signed
        assert fast == pytest.approx(literal, abs=1e-9)


def _sorted_union_signed(model: DefaultModel, terms: list[Term]) -> list[float]:
    """The fast path as a sort-based union of the rows' columns (``np.unique``) and a
    binary search of the steering table: the form the dense-sum fast path must equal bit
    for bit."""
    matrix = model.space.matrix
    indices = [model.space.index_of(t.lemma) for t in terms]
    weights = [t.weight for t in terms]
    rows, parts = [], []
    for i, weight in zip(indices, weights, strict=True):
        a, b = matrix.span(i)
        rows.append(matrix.indices[a:b])
        parts.append(weight * matrix.data[a:b].astype(np.float64))
    columns, where = np.unique(np.concatenate(rows), return_inverse=True)
    values = np.bincount(where, weights=np.concatenate(parts), minlength=len(columns))
    dots = values @ model._items_in_features[columns]
    squared = float(values @ values)
    pull = np.asarray(weights, dtype=np.float64) @ model._pull.lookup(indices)
    norms = model._item_norms
    if np.any(pull):
        along = dots / np.where(norms > 0, norms, 1.0)
        squared += 2.0 * float(pull @ along) + float(pull @ model._pull_gram @ pull)
        dots = dots + pull @ model._pull_dots
    norm = float(np.sqrt(max(squared, 0.0)))
    out = np.zeros(len(EMOTIONS))
    if norm > 1e-12:
        out[norms > 0] = dots[norms > 0] / (norm * norms[norms > 0])
    return [float(v) for v in out]


def test_fast_path_sums_exactly_as_a_sorted_union(default_model: EmotionModel) -> None:
    # Readings must not move by a bit when the fast path changes how it finds the union of
    # a context's columns: one word, repeated words, negated ones, steered and not.
    assert isinstance(default_model, DefaultModel)
    words = ["joy", "merry", "sorrow", "dark", "table", "terrifying", "kitchen", "laugh",
             "happy", "coffee", "monday", "like", "great", "cry", "insane", "fire"]
    steered = {w for w in words
               if default_model._pull.lookup([default_model.space.index_of(w)]).any()}
    assert steered and steered != set(words)  # both kinds are exercised
    rng = random.Random(22)
    for _ in range(300):
        chosen = rng.choices(words, k=rng.randint(1, 6))
        terms = [Term(w, rng.choice([1.0, -1.0, 1.5, 0.5, 0.33, -0.2])) for w in chosen]
        signed = default_model.score(terms).signed
        assert [signed[e] for e in EMOTIONS] == _sorted_union_signed(default_model, terms)
