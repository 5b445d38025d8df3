"""Steering: the words of Kansei Face's own affect lexicon lean toward their emotion.

The default model reads a word through its WordNet definitions and relations. That is right
for dictionary emotion words ("terrified", "gleeful") but misses what people *associate* with
a word without a definition saying so ("spider", "funeral", "garbage"). Kansei Face ships an
affect lexicon written for it (:data:`AFFECT_FILE`, MIT): thousands of everyday words, each
with the basic emotion it most evokes.

A covered headword's vector in the space becomes its own row plus a pull toward its
emotion's item::

    u'(w) = u(w) + β · ‖u(w)‖ · Σ_k t_k(w) · ê_k

``t(w)`` is the word's target (one-hot for a labelled word; :func:`steering_targets`),
``ê_k`` the unit item of emotion k and β the model's steer weight
(:data:`streamer.meaning.default.STEER_WEIGHT`). It is still vector arithmetic in the
metadata space: a context's semantic centre sums the steered vectors with their weights, so
"not scared" flips the pull with the word, and "spider in the soup" composes both words.
The paper model is not touched.

:func:`affect_split` keeps a fixed part of the lexicon out of everything the model learns,
for measuring how well it reads affect words it was *not* given (the dev figures in
docs/research/meaning-experiments.md, round 6).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Collection, Iterable, Mapping
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from streamer.meaning.lexicon import LexiconEntry
from streamer.meaning.space import FloatArray, SemanticSpace
from streamer.vocab import EMOTIONS

__all__ = [
    "AFFECT_FILE",
    "AFFECT_SALT",
    "DEV_SHARE",
    "GROUP_PREFIX",
    "MIN_SHARE",
    "PROPAGATION",
    "PROPAGATION_GAMMA",
    "PROPAGATION_ROUNDS",
    "SYNONYM_WEIGHT",
    "Steering",
    "affect_entries",
    "affect_split",
    "agreeing",
    "propagated",
    "steering_targets",
]

#: The authored affect lexicon (streamer/meaning/data; MIT).
AFFECT_FILE: Final = "kansei_affect.tsv"
AFFECT_SALT: Final = "kansei-affect-v1:"
#: Words sharing their first letters fall in one split, so a held-out word's derived forms
#: (terrify, terrified, terrifying) are not in the training part.
GROUP_PREFIX: Final = 5
#: Tenths of the lexicon's groups held out as ``dev``.
DEV_SHARE: Final = 2
#: WordNet pointers a pull propagates along, with their weights (synonyms sharing a synset
#: count :data:`SYNONYM_WEIGHT`).
PROPAGATION: Final[tuple[tuple[str, float], ...]] = (
    ("&", 1.0),
    ("+", 1.0),
    ("\\", 1.0),
    ("^", 0.5),
    ("$", 0.5),
    ("@", 0.3),
    ("~", 0.3),
)
SYNONYM_WEIGHT: Final = 1.0
#: γ: a word whose neighbours are all labelled with one emotion gets half a labelled pull
#: (0.3 / 0.5 / 0.7 measured alike on dev; 1.0 made neutral chat lines less calm).
PROPAGATION_GAMMA: Final = 0.5
#: Rounds of propagation: the second spreads from the words the first reached (dev: +0.7
#: top-1 on the held-out authored words, +1 WordNet dev word, chat dev unchanged).
PROPAGATION_ROUNDS: Final = 2
#: Smallest share of a word's link weight that must lead to labelled words: 0 measured
#: best on the held-out authored words (+0.5) but let one labelled neighbour colour
#: neutral words ("using", "controller"), 2 fewer neutral chat dev lines stayed calm.
MIN_SHARE: Final = 0.1


def affect_entries(entries: Iterable[LexiconEntry], part: str = "all") -> list[LexiconEntry]:
    """The entries of the authored lexicon in ``part``: ``all``, ``train`` or ``dev``."""
    if part not in ("all", "train", "dev"):
        raise ValueError(f"unknown part {part!r} of the affect lexicon")
    return [e for e in entries if part == "all" or affect_split(e.word) == part]


def affect_split(word: str) -> str:
    """``train`` (80 %) or ``dev`` (20 %), fixed by a SHA-256 of the word's first letters."""
    group = word.lower()[:GROUP_PREFIX]
    bucket = int(hashlib.sha256((AFFECT_SALT + group).encode()).hexdigest(), 16) % 10
    return "dev" if bucket < DEV_SHARE else "train"


@dataclass(frozen=True, slots=True, eq=False)
class Steering:
    """Which headwords are steered and toward what: ``indices`` (sorted row indices of the
    space) and ``targets`` (one row of six emotion weights per index)."""

    indices: npt.NDArray[np.int64]
    targets: FloatArray

    def __post_init__(self) -> None:
        if self.targets.shape != (len(self.indices), len(EMOTIONS)):
            raise ValueError("steering targets must be one row of six weights per index")
        if len(self.indices) > 1 and not np.all(np.diff(self.indices) > 0):
            raise ValueError("steering indices must be sorted and distinct")

    def __len__(self) -> int:
        return len(self.indices)

    @classmethod
    def empty(cls) -> Steering:
        return cls(np.zeros(0, dtype=np.int64), np.zeros((0, len(EMOTIONS))))

    def lookup(self, indices: npt.ArrayLike) -> FloatArray:
        """The targets of ``indices`` (zeros for headwords that are not steered)."""
        wanted = np.asarray(indices, dtype=np.int64)
        out = np.zeros((len(wanted), len(EMOTIONS)))
        if not len(self.indices):
            return out
        where = np.searchsorted(self.indices, wanted)
        where = np.minimum(where, len(self.indices) - 1)
        found = self.indices[where] == wanted
        out[found] = self.targets[where[found]]
        return out


def steering_targets(space: SemanticSpace, entries: Iterable[LexiconEntry]) -> Steering:
    """One-hot targets for the words of ``entries`` that are headwords of ``space``.

    Only the listed form is steered: an inflected form is read through its headword, which
    must be listed itself to be steered (a plural's base can mean something else: "mines" is
    fear, "mine" mostly a pronoun).
    """
    direct: dict[int, int] = {}
    for entry in entries:
        index = space.index_of(entry.word.lower())
        if index is not None and space.row_size(index) > 0:
            direct[index] = EMOTIONS.index(entry.emotion)
    indices = np.array(sorted(direct), dtype=np.int64)
    targets = np.zeros((len(indices), len(EMOTIONS)))
    for row, index in enumerate(indices):
        targets[row, direct[int(index)]] = 1.0
    return Steering(indices, targets)


def agreeing(
    entries: Iterable[LexiconEntry],
    protected: Collection[str],
    reading: Callable[[str], str | None],
) -> list[LexiconEntry]:
    """``entries`` less the ``protected`` words whose label differs from ``reading(word)``
    (the emotion the model reads them as; None: the model cannot read the word)."""
    return [
        entry for entry in entries
        if entry.word not in protected or reading(entry.word) == entry.emotion
    ]


def _neighbours(
    edges: Iterable[tuple[str, str, str]],
    synsets: Iterable[tuple[str, ...]],
    weights: Mapping[str, float],
    synonym_weight: float,
) -> dict[str, dict[str, float]]:
    # Each pair keeps its strongest link (two words can be synonyms and derivations). A
    # word's links keep the order they were first made in: propagated sums them in it.
    # The linking is written out in both loops: they make about 1.3 million links.
    out: dict[str, dict[str, float]] = {}
    if synonym_weight:
        for lemmas in synsets:
            lower = [lemma.lower() for lemma in lemmas]
            if len(lower) < 2:
                continue
            for a in lower:
                row = out.get(a)
                for b in lower:
                    if a != b:
                        if row is None:
                            row = out[a] = {}
                        old = row.get(b, 0.0)
                        row[b] = synonym_weight if synonym_weight > old else old
    for a, symbol, b in edges:
        weight = weights.get(symbol)
        if weight:
            a, b = a.lower(), b.lower()
            if a != b:
                row = out.get(a)
                if row is None:
                    row = out[a] = {}
                old = row.get(b, 0.0)
                row[b] = weight if weight > old else old
    return out


@dataclass(frozen=True, slots=True, eq=False)
class _Links:
    """The links of the words that can be pulled (headwords with a row) as arrays, each
    word's links together and in the order :func:`_neighbours` made them."""

    #: Each word's row in the space, and the summed weight of all its links.
    rows: npt.NDArray[np.int64]
    totals: FloatArray
    #: Each link's word (a position in ``rows``), its neighbour's row in the space (one
    #: past the last row for a word that is not a headword) and its weight.
    owners: npt.NDArray[np.int64]
    neighbours: npt.NDArray[np.int64]
    weights: FloatArray


class _RowOf(dict[str, int]):
    """Word -> its row in the space, or one past the last row for a word that is not a
    headword; looked up in the space once per word (a dict lookup after that: the graph
    has a million links)."""

    def __init__(self, space: SemanticSpace) -> None:
        super().__init__()
        self._space = space

    def __missing__(self, word: str) -> int:
        index = self._space.index_of(word)
        row = self[word] = len(self._space.headwords) if index is None else index
        return row


def _links(space: SemanticSpace, graph: Mapping[str, Mapping[str, float]]) -> _Links:
    row_of = _RowOf(space)
    outside = len(space.headwords)
    rows: list[int] = []
    totals: list[float] = []
    lengths: list[int] = []
    neighbours: list[int] = []
    weights: list[float] = []
    for word, links in graph.items():
        row = row_of[word]
        if row == outside:
            continue
        rows.append(row)
        totals.append(sum(links.values()))  # the word's links summed in their order
        lengths.append(len(links))
        neighbours.extend(map(row_of.__getitem__, links))
        weights.extend(links.values())
    # Only a headword with a row can be pulled.
    has_row = np.diff(space.matrix.indptr)[rows] > 0
    kept = np.repeat(has_row, lengths)
    return _Links(
        rows=np.array(rows, dtype=np.int64)[has_row],
        totals=np.array(totals, dtype=np.float64)[has_row],
        owners=np.repeat(np.arange(int(has_row.sum()), dtype=np.int64),
                         np.array(lengths, dtype=np.int64)[has_row]),
        neighbours=np.array(neighbours, dtype=np.int64)[kept],
        weights=np.array(weights, dtype=np.float64)[kept],
    )


def _pulls(links: _Links, steered: npt.NDArray[np.bool_], table: FloatArray) -> FloatArray:
    """Each word's Σ weight · target over its links to ``steered`` rows (targets in
    ``table``), zero for a word that is steered itself.

    The terms of a word are added in the order of its links, from zero, as a loop over its
    links adding ``weight * target`` to a vector would: step r adds every word's r-th
    labelled link at once, so the sums are the same bit for bit.
    """
    pulls = np.zeros((len(links.rows), len(EMOTIONS)))
    open_words = ~steered[links.rows]
    labelled = np.flatnonzero(steered[links.neighbours] & open_words[links.owners])
    if not len(labelled):
        return pulls
    owners = links.owners[labelled]
    # How many labelled links of its word come before each one (owners are ascending).
    rank = np.arange(len(owners)) - np.searchsorted(owners, owners)
    by_rank = labelled[np.argsort(rank, kind="stable")]
    ends = np.cumsum(np.bincount(rank))
    for begin, end in zip(np.concatenate(([0], ends[:-1])), ends, strict=True):
        step = by_rank[begin:end]  # at most one link of each word
        pulls[links.owners[step]] += links.weights[step, None] * table[links.neighbours[step]]
    return pulls


def propagated(
    space: SemanticSpace,
    steering: Steering,
    edges: Iterable[tuple[str, str, str]],
    synsets: Iterable[tuple[str, ...]],
    *,
    relations: Iterable[tuple[str, float]] = PROPAGATION,
    synonym_weight: float = SYNONYM_WEIGHT,
    gamma: float = PROPAGATION_GAMMA,
    min_share: float = MIN_SHARE,
    rounds: int = PROPAGATION_ROUNDS,
) -> Steering:
    """``steering`` plus damped pulls for the headwords linked to its words (see the module
    docstring). ``edges`` are ``(lemma, pointer symbol, lemma)`` triples
    (:meth:`~streamer.meaning.wordnet.WordNet.edges`), ``synsets`` each synset's lemmas.
    Each of ``rounds`` rounds spreads from every word steered so far (a word reached in the
    second round gets γ² of a labelled pull); a word keeps the first target it gets."""
    links = _links(space, _neighbours(edges, synsets, dict(relations), synonym_weight))
    # Every row's target, and whether it has one; the extra last row stands for the
    # neighbours that are not headwords, which are never steered.
    steered = np.zeros(len(space.headwords) + 1, dtype=bool)
    table = np.zeros((len(steered), len(EMOTIONS)))
    steered[steering.indices] = True
    table[steering.indices] = steering.targets
    for _round in range(rounds):
        pulls = _pulls(links, steered, table)
        pulled = np.flatnonzero(pulls.any(axis=1))
        # The share counts each labelled link by how strongly its word is pulled. Each
        # row's sum runs along it, as the sum of that one row would.
        shares = pulls[pulled].sum(axis=1) / links.totals[pulled]
        reached = pulled[shares >= min_share]
        rows = links.rows[reached]
        table[rows] = gamma * pulls[reached] / links.totals[reached, None]
        steered[rows] = True
    indices = np.flatnonzero(steered[:-1]).astype(np.int64)
    return Steering(indices, table[indices])
