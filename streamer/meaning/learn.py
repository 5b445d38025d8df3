"""The learning mechanism (paper §5, its ref. 9): emotion items adapted from labelled words.

The paper proposes to adapt the space from examples; we adapt the *candidates* instead,
which keeps the space paper-shaped: each emotion's item is the **class centroid** of its
labelled words in the metadata space (every word's mapped vector scaled to unit length
first, so frequent, many-sense words do not dominate), one centroid per training file, each
scaled to unit length and weighted, added to the unit composite of its seed words
(:data:`streamer.meaning.items.SEED_WORDS`, the §2.3 composite item). Finally
the mean of the six items is subtracted: what all emotion words share ("feeling",
"emotion", "state") says nothing about *which* emotion, and removing it is what lets a
neutral word correlate near zero with every emotion.

Training words must be licence-clean: the default model learns from the bundled
WordNet-derived ``train`` split and gloss pseudo-labels (:mod:`streamer.meaning.items`,
WordNet licence) and the ``train`` split of Empath's emotion categories
(``data/empath_train.tsv``, MIT). A ridge map
(:func:`ridge_items`) was measured too and is off by default (no dev gain).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence

import numpy as np

from streamer.meaning.lexicon import LexiconEntry
from streamer.meaning.space import FloatArray, SemanticSpace
from streamer.vocab import EMOTIONS

__all__ = ["centroid_items", "composite_items", "learned_items", "ridge_items", "unit_rows"]


def unit_rows(x: FloatArray) -> FloatArray:
    """Rows scaled to unit 2-norm (zero rows stay zero)."""
    norms = np.linalg.norm(x, axis=-1, keepdims=True)
    out: FloatArray = np.divide(x, norms, out=np.zeros_like(x), where=norms > 0)
    return out


def _mapped(space: SemanticSpace, headword: str | None) -> FloatArray | None:
    if headword is None:
        return None
    index = space.index_of(headword)
    if index is None or space.row_size(index) == 0:
        return None
    return space.map_index(index)


def centroid_items(
    space: SemanticSpace,
    entries: Iterable[LexiconEntry],
    lemmatize: Callable[[str], str | None],
) -> tuple[FloatArray, dict[str, int]]:
    """Mean unit vector of each emotion's words (6 × ν) and how many words each used."""
    sums = np.zeros((len(EMOTIONS), space.rank))
    counts = dict.fromkeys(EMOTIONS, 0)
    for entry in entries:
        vector = _mapped(space, lemmatize(entry.word))
        if vector is None:
            continue
        norm = float(np.linalg.norm(vector))
        if norm == 0.0:
            continue
        sums[EMOTIONS.index(entry.emotion)] += vector / norm
        counts[entry.emotion] += 1
    divisor = np.array([max(1, counts[e]) for e in EMOTIONS], dtype=np.float64)[:, None]
    return sums / divisor, counts


def ridge_items(
    space: SemanticSpace,
    entries: Iterable[LexiconEntry],
    lemmatize: Callable[[str], str | None],
    lam: float = 0.1,
) -> FloatArray:
    """A ridge map from unit space vectors to centred one-hot emotions; its six columns
    are items (6 × ν): ``W = (XᵀX + λI)⁻¹ Xᵀ (Y − Ȳ)``."""
    rows: list[FloatArray] = []
    labels: list[int] = []
    for entry in entries:
        vector = _mapped(space, lemmatize(entry.word))
        if vector is None or not np.any(vector):
            continue
        rows.append(vector / np.linalg.norm(vector))
        labels.append(EMOTIONS.index(entry.emotion))
    if not rows:
        return np.zeros((len(EMOTIONS), space.rank))
    x = np.stack(rows)
    y = np.eye(len(EMOTIONS))[labels]
    y -= y.mean(axis=0, keepdims=True)
    weights = np.linalg.solve(x.T @ x + lam * np.eye(x.shape[1]), x.T @ y)
    out: FloatArray = np.asarray(weights.T, dtype=np.float64)
    return out


def composite_items(
    space: SemanticSpace,
    seeds: Mapping[str, Iterable[str]],
    lemmatize: Callable[[str], str | None],
) -> FloatArray:
    """Each emotion as the sum of its seed words' unit vectors (6 × ν)."""
    out = np.zeros((len(EMOTIONS), space.rank))
    for k, emotion in enumerate(EMOTIONS):
        for word in seeds[emotion]:
            vector = _mapped(space, lemmatize(word))
            if vector is not None:
                out[k] += unit_rows(vector)
    return out


def learned_items(
    space: SemanticSpace,
    sources: Sequence[tuple[Sequence[LexiconEntry], float]],
    seeds: Mapping[str, Iterable[str]],
    lemmatize: Callable[[str], str | None],
    *,
    seed_weight: float = 1.0,
    centroid_weight: float = 1.0,
    ridge_weight: float = 0.0,
    ridge_lambda: float = 0.1,
    centre: bool = True,
) -> tuple[FloatArray, dict[str, int]]:
    """The default model's six emotion items (see the module docstring).

    ``sources`` are (entries, weight) pairs, one per training file: each file's centroids
    are scaled to unit length before they are weighted and added, so a file with many words
    of one emotion (Empath has five happiness categories) doesn't outweigh the others.
    """
    items = seed_weight * unit_rows(composite_items(space, seeds, lemmatize))
    counts = dict.fromkeys(EMOTIONS, 0)
    everything: list[LexiconEntry] = []
    for entries, weight in sources:
        centroids, used = centroid_items(space, entries, lemmatize)
        items = items + centroid_weight * weight * unit_rows(centroids)
        for emotion, n in used.items():
            counts[emotion] += n
        everything.extend(entries)
    if ridge_weight:
        ridge = ridge_items(space, everything, lemmatize, ridge_lambda)
        items = items + ridge_weight * unit_rows(ridge)
    if centre:
        items = items - items.mean(axis=0, keepdims=True)
    return unit_rows(items), counts
