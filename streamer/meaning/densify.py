"""Denser rows for the data matrix M: definitions spread along WordNet's relation graph.

WordNet definitions are short (≈ 6 content words, ≈ 3-4 of them basic words), so two
emotion words often share no basic word at all and the space cannot relate them
(METHOD.md §4). The default model therefore builds each synset's features from its own
definition *and* the definitions of the synsets it points to:

``F = S + R·S``

* ``S`` (synsets × basic words): the paper's row rule per synset definition
  (:func:`streamer.meaning.paper.gloss_row`: +1 used, −1 used in a negated sense), plus +1
  for each of the synset's own lemmas that is a basic word;
* ``R`` (synsets × synsets): one weighted step along the pointers in
  :attr:`DensifyParams.relations` — similar-to, derivation, pertainym, also-see and verb
  group pull in a neighbour's whole definition (weight 1 or 0.5), hypernyms half of it, and
  **antonyms subtract it** (weight −1): "sad" gets −(features of "happy").

Optionally a damped second step, ``F = S + R·S + γ·R₂·R·S`` (:attr:`DensifyParams.second_hop`
γ, :attr:`DensifyParams.second_relations` R₂): what the neighbours' *lexical* neighbours
(similar-to, derivation, pertainym, antonym) say, at a small weight. It reaches the
association-type evidence one step cannot ("frightening" → its cluster → the cluster's
derived nouns); the default model uses γ = 0.1 (measured on dev, see the docs).

Optionally each synset's ``F`` row is divided by ``‖F‖^p`` before the senses are summed
(:attr:`DensifyParams.synset_norm`; the default model uses p = 0.5): a synset with a long
definition and many neighbours otherwise outweighs a headword's other senses, so one
gloss-heavy sense decides the row.

A headword's row is the sum of the ``F`` rows of all its synsets, all parts of speech
(optionally weighted by sense rank, :attr:`DensifyParams.sense_decay`). Rows are cut to their
:attr:`DensifyParams.top_k` largest entries by magnitude to bound memory.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import sparse

from streamer.meaning.densify_params import DensifyParams
from streamer.meaning.paper import GlossRule
from streamer.meaning.vocabulary import (
    Vocabulary,
    definition_lemma,
    definition_tokens,
    gloss_tokens,
)
from streamer.meaning.wordnet import WordNet

__all__ = [
    "DensifyParams",
    "densified_matrix",
    "relation_matrix",
    "synset_matrix",
    "top_k_rows",
]


def synset_matrix(
    wordnet: WordNet,
    vocabulary: Vocabulary,
    synset_ids: Sequence[str],
    *,
    progress: bool = False,
    examples: float = 0.0,
) -> sparse.csr_matrix:
    """``S``: each synset's definition row (paper rule) plus its own basic-word lemmas."""
    from tqdm import tqdm  # a build's progress bar: a loaded engine never imports it

    rule = GlossRule(vocabulary, lambda token: definition_lemma(wordnet, token))
    definitions = definition_tokens(wordnet)
    indptr = [0]
    indices: list[int] = []
    data: list[float] = []
    for synset_id in tqdm(synset_ids, desc="definitions", unit="synset", disable=not progress,
                          leave=False):
        synset = wordnet.synsets[synset_id]
        row = rule.row(definitions[synset_id])
        if examples and synset.examples:
            used = rule.row(gloss_tokens(" ; ".join(synset.examples)))
            for used_column, value in used.items():
                if used_column not in row:
                    row[used_column] = examples * value
        for lemma in synset.lemmas:
            column = vocabulary.get(lemma)
            if column is not None:
                row[column] = 1.0
        columns = sorted(row)
        indices.extend(columns)
        data.extend([row[column] for column in columns])
        indptr.append(len(indices))
    return sparse.csr_matrix(
        (np.asarray(data), np.asarray(indices, dtype=np.int32), np.asarray(indptr)),
        shape=(len(synset_ids), len(vocabulary)),
    )


@dataclass(frozen=True, slots=True, eq=False)
class _Pointers:
    """Every pointer of a dictionary from one of its synsets to another, in synset and
    pointer order: positions in ``wordnet.synsets`` (``position``) and the pointer's
    symbol."""

    position: dict[str, int]
    sources: npt.NDArray[np.int64]
    targets: npt.NDArray[np.int64]
    symbols: npt.NDArray[np.int64]  # positions in names
    names: tuple[str, ...]


def _pointers(wordnet: WordNet) -> _Pointers:
    # Read once per parse: a build makes two relation matrices from its 380,000 pointers.
    position = {synset_id: i for i, synset_id in enumerate(wordnet.synsets)}
    codes: dict[str, int] = {}
    sources: list[int] = []
    targets: list[int] = []
    symbols: list[int] = []
    for i, synset in enumerate(wordnet.synsets.values()):
        for pointer in synset.pointers:
            j = position.get(pointer.target)
            if j is not None and j != i:
                sources.append(i)
                targets.append(j)
                symbols.append(codes.setdefault(pointer.symbol, len(codes)))
    return _Pointers(position, np.array(sources, dtype=np.int64),
                     np.array(targets, dtype=np.int64), np.array(symbols, dtype=np.int64),
                     tuple(codes))


def relation_matrix(
    wordnet: WordNet, synset_ids: Sequence[str], relations: Sequence[tuple[str, float]]
) -> sparse.csr_matrix:
    """``R``: weight of the pointer from synset i to synset j (summed over pointers), for
    distinct ``synset_ids``."""
    pointers = wordnet.derived(_pointers)
    weights = dict(relations)
    weight_of = np.array([weights.get(name) or 0.0 for name in pointers.names],
                         dtype=np.float64)
    # Each synset's position among synset_ids (-1: not among them).
    local = np.full(len(pointers.position), -1, dtype=np.int64)
    local[[pointers.position[synset_id] for synset_id in synset_ids]] = np.arange(len(synset_ids))
    rows, cols = local[pointers.sources], local[pointers.targets]
    vals = weight_of[pointers.symbols]
    kept = (rows >= 0) & (cols >= 0) & (vals != 0.0)
    # By row, each row's pointers in their order: the entries, and so their sums, as
    # reading synset_ids one after the other gives.
    order = np.argsort(rows[kept], kind="stable")
    n = len(synset_ids)
    return sparse.csr_matrix(
        (vals[kept][order], (rows[kept][order], cols[kept][order])), shape=(n, n))


def top_k_rows(matrix: sparse.csr_matrix, k: int) -> sparse.csr_matrix:
    """Keep the ``k`` entries of largest magnitude in every row."""
    matrix = sparse.csr_matrix(matrix)
    matrix.sum_duplicates()
    matrix.eliminate_zeros()
    counts = np.diff(matrix.indptr)
    if counts.max(initial=0) <= k:
        return matrix
    keep = np.ones(matrix.nnz, dtype=bool)
    for i in np.flatnonzero(counts > k):
        start, stop = matrix.indptr[i], matrix.indptr[i + 1]
        values = np.abs(matrix.data[start:stop])
        order = np.argsort(-values, kind="stable")
        keep[start + order[k:]] = False
    rows = np.repeat(np.arange(matrix.shape[0]), counts)[keep]
    return sparse.csr_matrix(
        (matrix.data[keep], (rows, matrix.indices[keep])), shape=matrix.shape
    )


def densified_matrix(
    wordnet: WordNet,
    vocabulary: Vocabulary,
    headwords: Sequence[str],
    params: DensifyParams,
    *,
    progress: bool = False,
    tick: Callable[[str], None] | None = None,
) -> sparse.csr_matrix:
    """The raw (not yet column-normalised) densified M for ``headwords``."""
    synset_ids = list(wordnet.synsets)
    position = {synset_id: i for i, synset_id in enumerate(synset_ids)}
    own = synset_matrix(wordnet, vocabulary, synset_ids, progress=progress,
                        examples=params.examples)
    if tick:
        tick("relations")
    related = relation_matrix(wordnet, synset_ids, params.relations)
    step = sparse.csr_matrix(related @ own)
    features = sparse.csr_matrix(own + step)
    if params.second_hop and params.second_relations:
        second = relation_matrix(wordnet, synset_ids, params.second_relations)
        features = sparse.csr_matrix(features + params.second_hop * (second @ step))
    if params.synset_norm:
        features = _scaled_rows(features, params.synset_norm)
    rows: list[int] = []
    cols: list[int] = []
    weights: list[float] = []
    for i, headword in enumerate(headwords):
        for synset in wordnet.synsets_of(headword):
            rows.append(i)
            cols.append(position[synset.id])
            if params.sense_decay:
                number = wordnet.sense_number(headword, synset.id) or 1
                weights.append(float(number) ** -params.sense_decay)
            else:
                weights.append(1.0)
    senses = sparse.csr_matrix(
        (weights, (rows, cols)), shape=(len(headwords), len(synset_ids))
    )
    matrix = sparse.csr_matrix(senses @ features)
    if params.expand:
        matrix = _expand(matrix, headwords, vocabulary, params)
    return top_k_rows(matrix, params.top_k)


def _scaled_rows(matrix: sparse.csr_matrix, power: float) -> sparse.csr_matrix:
    """Every row divided by its 2-norm to the ``power`` (all-zero rows stay zero)."""
    norms = np.sqrt(np.asarray(matrix.multiply(matrix).sum(axis=1)).ravel())
    norms[norms == 0] = 1.0
    return sparse.csr_matrix(sparse.diags(norms ** -power) @ matrix)


def _unit(matrix: sparse.csr_matrix) -> sparse.csr_matrix:
    norms = np.sqrt(np.asarray(matrix.multiply(matrix).sum(axis=1)).ravel())
    norms[norms == 0] = 1.0
    return sparse.csr_matrix(sparse.diags(1.0 / norms) @ matrix)


def _expand(
    matrix: sparse.csr_matrix,
    headwords: Sequence[str],
    vocabulary: Vocabulary,
    params: DensifyParams,
) -> sparse.csr_matrix:
    position = {word: i for i, word in enumerate(headwords)}
    own = [position.get(word, -1) for word in vocabulary.words]
    present = [i for i in own if i >= 0]
    basic = sparse.lil_matrix((len(vocabulary), matrix.shape[1]))
    rows = _unit(top_k_rows(sparse.csr_matrix(matrix[present]), params.expand_k))
    basic[[j for j, i in enumerate(own) if i >= 0]] = rows
    unit = _unit(top_k_rows(matrix, params.top_k))
    return sparse.csr_matrix(unit + params.expand * (unit @ sparse.csr_matrix(basic)))
