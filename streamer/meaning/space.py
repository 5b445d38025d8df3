"""The Mathematical Model of Meaning (paper §2): the metadata space and its operators.

Building (reusable by any row construction, see :func:`build_space`):

* **M** (m × n): one row per headword, one column per basic word, entries +1 / −1 / 0 as
  given by the caller; :func:`build_space` normalises every column to unit 2-norm.
* **Eigendecomposition** (1): ``MᵀM = Q diag(λ₁…λ_ν, 0…0) Qᵀ``; ν = rank M counts the
  eigenvalues above ``λ_max · n · ε_machine`` (numpy's ``matrix_rank`` tolerance).
* **MDS basis** (3): the ν eigenvectors q₁…q_ν (columns of :attr:`SemanticSpace.basis`),
  by decreasing eigenvalue. An eigenvector's sign is arbitrary but the subspace selection
  ``G⁺_j > ε_s`` is not sign-blind, so we fix it as scikit-learn's ``svd_flip`` does: the
  component of largest magnitude is made positive.

Operators (pure functions of arrays; tests check them against hand-computed values):

* :func:`fourier` — ``ŵ_j = ⟨w, q_j⟩`` (mapping an item into the space);
* :func:`sensation` — eq. 17, ``g(x)_j = k·log_α|x_j| + 1`` for ``x_j > 0`` else 0. This is
  the one implementation in :mod:`streamer.expression.synthesis` (re-exported here), which
  also clamps negative results (stimuli below ``α^(−1/k)``) to 0;
* :func:`composite_item` — §2.3: per feature, the sum over the item's words is the stimulus
  strength; ``g`` turns it into the feature value. Feed it raw ±1 rows (word counts), not
  the column-normalised ones: with k = 10, α = 18 any stimulus below ~0.75 gives 0;
* :func:`semantic_centre` — ``G⁺(s) = Σᵢ wᵢ ûᵢ / ‖Σᵢ wᵢ ûᵢ‖_∞`` (``wᵢ`` the term weight:
  1 plain, >1 intensified, <0 negated);
* :func:`select_subspace` — ``Λ = { j : G⁺_j > ε_s }``;
* :func:`correlation` — ``η(x; s) = sqrt(Σ_{j∈Λ} (G⁺_j · x̂_j)²) / ‖x̂‖``, the published form.

Storage: M stays sparse (CSR, :class:`~streamer.meaning.rows.SparseRows`), Q dense float64
(n × ν); rows are mapped at query time. Only building imports scipy (see :mod:`.rows` why).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Final

import numpy as np
import numpy.typing as npt

from streamer.errors import DictionaryError, InputError
from streamer.expression.synthesis import sensation
from streamer.meaning.rows import SparseRows

if TYPE_CHECKING:
    from scipy import sparse

__all__ = [
    "DEFAULT_EPSILON_S",
    "FloatArray",
    "SemanticSpace",
    "build_space",
    "composite_item",
    "correlation",
    "fourier",
    "normalise_columns",
    "select_subspace",
    "semantic_centre",
    "sensation",
]

FloatArray = npt.NDArray[np.float64]

#: Default ε_s of the subspace selection: keep the axes where the centre is positive.
#: The paper does not print its value; 0 is the weakest threshold that still makes the
#: selection depend on the context (G⁺ is "the positive part" of the centre).
DEFAULT_EPSILON_S: Final = 0.0


def normalise_columns(matrix: sparse.csr_matrix) -> sparse.csr_matrix:
    """Scale every column to unit 2-norm (all-zero columns stay zero)."""
    from scipy import sparse  # building only: see streamer.meaning.rows

    m = sparse.csr_matrix(matrix, dtype=np.float64)
    norms = np.sqrt(np.asarray(m.multiply(m).sum(axis=0)).ravel())
    norms[norms == 0.0] = 1.0
    out = sparse.csr_matrix(m @ sparse.diags(1.0 / norms))
    out.sort_indices()
    return out


def _orient(vectors: FloatArray) -> FloatArray:
    if vectors.size == 0:
        return vectors
    rows = np.argmax(np.abs(vectors), axis=0)
    signs = np.sign(vectors[rows, np.arange(vectors.shape[1])])
    signs[signs == 0.0] = 1.0
    oriented: FloatArray = vectors * signs
    return oriented


@dataclass(frozen=True, slots=True, eq=False)
class SemanticSpace:
    """A metadata space: headwords, basic words, normalised M and the basis Q."""

    headwords: tuple[str, ...]
    basic_words: tuple[str, ...]
    matrix: SparseRows
    basis: FloatArray
    eigenvalues: FloatArray
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        m, n = self.matrix.shape
        if m != len(self.headwords) or n != len(self.basic_words):
            raise ValueError("matrix shape does not match headwords × basic words")
        if self.basis.shape[0] != n or self.basis.shape[1] != self.eigenvalues.shape[0]:
            raise ValueError("basis shape does not match the basic words")
        if not self._index:
            self._index.update(zip(self.headwords, range(m), strict=True))

    @property
    def rank(self) -> int:
        """ν, the dimension of the metadata space."""
        return int(self.basis.shape[1])

    def index_of(self, headword: str) -> int | None:
        return self._index.get(headword)

    def row_size(self, index: int) -> int:
        """Number of basic words in the row (0: the headword has no meaning in the space)."""
        start, stop = self.matrix.span(index)
        return stop - start

    def has_meaning(self, headword: str) -> bool:
        index = self._index.get(headword)
        return index is not None and self.row_size(index) > 0

    def row(self, headword: str) -> FloatArray:
        """The headword's normalised row of M as a dense length-n vector."""
        index = self._require(headword)
        return self.matrix.dense_row(index)

    def map_index(self, index: int) -> FloatArray:
        """Row ``index`` of M mapped into the space (ν coordinates), from its sparse entries."""
        start, stop = self.matrix.span(index)
        cols = self.matrix.indices[start:stop]
        vals = self.matrix.data[start:stop]
        result: FloatArray = vals @ self.basis[cols]
        return result

    def map_headword(self, headword: str) -> FloatArray:
        return self.map_index(self._require(headword))

    def map_vector(self, features: FloatArray) -> FloatArray:
        """Any length-n feature vector (e.g. a composite item) mapped into the space."""
        return fourier(features, self.basis)

    def _require(self, headword: str) -> int:
        index = self._index.get(headword)
        if index is None:
            raise InputError(f"{headword!r} is not a headword of the space")
        return index


def build_space(
    rows: sparse.spmatrix | sparse.sparray | npt.ArrayLike,
    headwords: Sequence[str],
    basic_words: Sequence[str],
) -> SemanticSpace:
    """Normalise M's columns, eigendecompose MᵀM (1) and keep the basis of rank ν (3).

    ``rows`` is the raw data matrix (headwords × basic words; +1, −1, 0 or any weights).
    """
    from scipy import sparse  # building only: see streamer.meaning.rows

    matrix = normalise_columns(sparse.csr_matrix(rows, dtype=np.float64))
    if matrix.shape[1] == 0:
        raise DictionaryError("no basic words: the data matrix has no columns")
    gram = np.asarray((matrix.T @ matrix).toarray(), dtype=np.float64)
    eigenvalues, vectors = np.linalg.eigh(gram)
    order = np.argsort(eigenvalues)[::-1]
    eigenvalues, vectors = eigenvalues[order], vectors[:, order]
    largest = float(eigenvalues[0]) if eigenvalues.size else 0.0
    tolerance = largest * max(gram.shape) * np.finfo(np.float64).eps
    keep = eigenvalues > tolerance
    basis = np.ascontiguousarray(_orient(vectors[:, keep]))
    return SemanticSpace(
        headwords=tuple(headwords),
        basic_words=tuple(basic_words),
        matrix=SparseRows.of(matrix),
        basis=basis,
        eigenvalues=np.ascontiguousarray(eigenvalues[keep]),
    )


def fourier(features: FloatArray, basis: FloatArray) -> FloatArray:
    """ŵ_j = ⟨w, q_j⟩ for every basis vector q_j (the columns of ``basis``)."""
    result: FloatArray = np.asarray(features, dtype=np.float64) @ basis
    return result


def composite_item(features: npt.ArrayLike, k: float = 10.0, alpha: float = 18.0) -> FloatArray:
    """§2.3: one feature vector for an item described by several words.

    ``features`` is t × n (one row per word). Per feature the column sum is the stimulus
    strength; the sensation operator ``g`` (eq. 17) turns it into the feature value.
    """
    rows = np.atleast_2d(np.asarray(features, dtype=np.float64))
    return sensation(rows.sum(axis=0), k=k, alpha=alpha)


def semantic_centre(mapped: npt.ArrayLike, weights: npt.ArrayLike | None = None) -> FloatArray:
    """``G⁺ = Σᵢ wᵢ ûᵢ / ‖Σᵢ wᵢ ûᵢ‖_∞`` over the rows of ``mapped`` (ℓ × ν).

    Returns all zeros when the weighted sum is zero (e.g. "happy" with "not happy").
    """
    vectors = np.atleast_2d(np.asarray(mapped, dtype=np.float64))
    if vectors.shape[0] == 0:
        raise InputError("a context needs at least one word")
    w = np.ones(vectors.shape[0]) if weights is None else np.asarray(weights, dtype=np.float64)
    total = w @ vectors
    peak = float(np.max(np.abs(total)))
    if peak == 0.0:
        return np.zeros_like(total)
    result: FloatArray = total / peak
    return result


def select_subspace(
    centre: FloatArray, epsilon: float = DEFAULT_EPSILON_S
) -> npt.NDArray[np.bool_]:
    """Λ = { j : G⁺_j > ε_s } as a boolean mask over the axes."""
    return np.asarray(centre > epsilon)


def correlation(
    candidates: npt.ArrayLike,
    centre: FloatArray,
    subspace: npt.NDArray[np.bool_],
) -> FloatArray:
    """``η(x; s) = sqrt(Σ_{j∈Λ} (G⁺_j x̂_j)²) / ‖x̂‖`` for each row x̂ of ``candidates``.

    A candidate with ‖x̂‖ = 0 correlates 0 with everything.
    """
    x = np.atleast_2d(np.asarray(candidates, dtype=np.float64))
    weighted = x[:, subspace] * centre[subspace]
    numerator = np.sqrt(np.einsum("ij,ij->i", weighted, weighted))
    norms = np.linalg.norm(x, axis=1)
    out = np.zeros(x.shape[0])
    nonzero = norms > 0.0
    out[nonzero] = numerator[nonzero] / norms[nonzero]
    return out
