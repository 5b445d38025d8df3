"""Every MMM equation against values computed by hand (worked out in the comments)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import sparse

from streamer.errors import ConfigError, InputError
from streamer.meaning.space import (
    build_space,
    composite_item,
    correlation,
    fourier,
    normalise_columns,
    select_subspace,
    semantic_centre,
    sensation,
)

R2 = math.sqrt(2.0)

# Example A: M = [[1, 1], [1, 0], [0, 1]] (headwords h0 h1 h2 × basic words b0 b1).
# Column norms are √2 and √2, so the normalised M is [[1/√2, 1/√2], [1/√2, 0], [0, 1/√2]].
# MᵀM = [[1/2 + 1/2, 1/2], [1/2, 1/2 + 1/2]] = [[1, 1/2], [1/2, 1]]:
#   eigenvalues 3/2 (eigenvector (1, 1)/√2) and 1/2 (eigenvector (1, −1)/√2).
# Sign rule: the largest-magnitude component is positive (ties: the first), so
#   q1 = (1/√2, 1/√2), q2 = (1/√2, −1/√2).
# Fourier mapping ŵ_j = ⟨w, q_j⟩:
#   h0 = (1/√2, 1/√2) -> (1/2 + 1/2, 1/2 − 1/2) = (1, 0)
#   h1 = (1/√2, 0)    -> (1/2, 1/2)
#   h2 = (0, 1/√2)    -> (1/2, −1/2)
EXAMPLE_A = [[1, 1], [1, 0], [0, 1]]


@pytest.fixture()
def space_a():
    return build_space(sparse.csr_matrix(np.array(EXAMPLE_A, dtype=float)),
                       ["h0", "h1", "h2"], ["b0", "b1"])


def test_columns_are_normalised_to_unit_two_norm() -> None:
    # M (4×3) = [[1,0,1],[1,1,0],[0,1,−1],[1,0,0]]; column norms √3, √2, √2.
    m = sparse.csr_matrix(np.array([[1, 0, 1], [1, 1, 0], [0, 1, -1], [1, 0, 0]], float))
    n = normalise_columns(m).toarray()
    s3 = 1 / math.sqrt(3)
    expected = [[s3, 0, 1 / R2], [s3, 1 / R2, 0], [0, 1 / R2, -1 / R2], [s3, 0, 0]]
    np.testing.assert_allclose(n, expected)


def test_zero_column_stays_zero() -> None:
    n = normalise_columns(sparse.csr_matrix(np.array([[2.0, 0.0], [0.0, 0.0]]))).toarray()
    np.testing.assert_allclose(n, [[1.0, 0.0], [0.0, 0.0]])


def test_eigendecomposition_and_basis(space_a) -> None:
    np.testing.assert_allclose(space_a.eigenvalues, [1.5, 0.5])
    np.testing.assert_allclose(space_a.basis, [[1 / R2, 1 / R2], [1 / R2, -1 / R2]])
    assert space_a.rank == 2


def test_rank_counts_only_nonzero_eigenvalues() -> None:
    # M = [[1,1,0],[0,0,1]]: columns already unit; MᵀM = [[1,1,0],[1,1,0],[0,0,1]],
    # eigenvalues 2 ((1,1,0)/√2), 1 ((0,0,1)) and 0 ((1,−1,0)/√2) -> ν = 2.
    space = build_space(np.array([[1, 1, 0], [0, 0, 1]], float), ["x", "y"], ["a", "b", "c"])
    assert space.rank == 2
    np.testing.assert_allclose(space.eigenvalues, [2.0, 1.0])
    np.testing.assert_allclose(space.basis, [[1 / R2, 0], [1 / R2, 0], [0, 1]], atol=1e-12)


def test_fourier_mapping_of_rows(space_a) -> None:
    np.testing.assert_allclose(space_a.map_headword("h0"), [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(space_a.map_headword("h1"), [0.5, 0.5])
    np.testing.assert_allclose(space_a.map_headword("h2"), [0.5, -0.5])
    np.testing.assert_allclose(fourier(np.array([1.0, 0.0]), space_a.basis), [1 / R2, 1 / R2])
    np.testing.assert_allclose(space_a.row("h1"), [1 / R2, 0.0])


def test_unknown_headword_is_an_input_error(space_a) -> None:
    with pytest.raises(InputError):
        space_a.map_headword("nope")


def test_semantic_centre_plain_weighted_and_zero() -> None:
    h1, h2 = [0.5, 0.5], [0.5, -0.5]
    # h1 + h2 = (1, 0); ‖·‖∞ = 1 -> G⁺ = (1, 0)
    np.testing.assert_allclose(semantic_centre([h1, h2]), [1.0, 0.0])
    # 2·h1 − h2 = (1 − 1/2, 1 + 1/2) = (1/2, 3/2); ‖·‖∞ = 3/2 -> G⁺ = (1/3, 1)
    np.testing.assert_allclose(semantic_centre([h1, h2], [2.0, -1.0]), [1 / 3, 1.0])
    # h2 alone: (1/2, −1/2) / (1/2) = (1, −1)
    np.testing.assert_allclose(semantic_centre([h2]), [1.0, -1.0])
    # h1 − h1 = 0 -> all zeros, not NaN
    np.testing.assert_allclose(semantic_centre([h1, h1], [1.0, -1.0]), [0.0, 0.0])
    with pytest.raises(InputError):
        semantic_centre(np.zeros((0, 2)))


def test_subspace_selection() -> None:
    assert select_subspace(np.array([1.0, -1.0]), 0.0).tolist() == [True, False]
    assert select_subspace(np.array([1 / 3, 1.0]), 0.5).tolist() == [False, True]
    # strictly greater than ε_s
    assert select_subspace(np.array([0.5, 0.6]), 0.5).tolist() == [False, True]


def test_correlation_hand_computed() -> None:
    candidates = np.array([[1.0, 0.0], [0.5, 0.5]])  # ĥ0, ĥ1 of example A
    centre = np.array([1 / 3, 1.0])
    # Λ = {axis 1}: η(ĥ0) = sqrt((1·0)²)/1 = 0; η(ĥ1) = sqrt((1·1/2)²)/‖(1/2,1/2)‖ = (1/2)/(1/√2)
    eta = correlation(candidates, centre, np.array([False, True]))
    np.testing.assert_allclose(eta, [0.0, 1 / R2], atol=1e-12)
    # Λ = both axes: η(ĥ1) = sqrt((1/3·1/2)² + (1·1/2)²)/(1/√2) = sqrt(1/36 + 1/4)·√2
    #             = (√10/6)·√2 = √20/6 ≈ 0.745356; η(ĥ0) = sqrt((1/3)²)/1 = 1/3
    eta = correlation(candidates, centre, np.array([True, True]))
    np.testing.assert_allclose(eta, [1 / 3, math.sqrt(20) / 6])
    # a zero candidate correlates 0, never NaN
    assert correlation(np.zeros((1, 2)), centre, np.array([True, True])).tolist() == [0.0]


def test_correlation_is_sign_blind_as_published() -> None:
    centre = np.array([1.0, 0.5])
    both = np.array([True, True])
    up = correlation(np.array([[0.3, 0.4]]), centre, both)
    down = correlation(np.array([[-0.3, -0.4]]), centre, both)
    # sqrt((1·0.3)² + (0.5·0.4)²)/0.5 = sqrt(0.09 + 0.04)/0.5 = sqrt(0.13)/0.5
    np.testing.assert_allclose(up, [math.sqrt(0.13) / 0.5])
    np.testing.assert_allclose(down, up)


def test_sensation_operator_eq17() -> None:
    # k·log_α x + 1: x = 18 (k 10, α 18) -> 10·1 + 1 = 11; x = 1 -> 1; x ≤ 0 -> 0;
    # x = 1/18 -> 10·(−1) + 1 = −9, clamped to 0 by the shared implementation.
    # k = 2, α = 10: x = 100 -> 2·2 + 1 = 5; x = 10^(-1/4) -> 2·(−1/4) + 1 = 1/2;
    # x = 10^(-1/2) = α^(−1/k) is the threshold -> 0.
    np.testing.assert_allclose(
        sensation([100.0, 10**-0.25, 10**-0.5], k=2.0, alpha=10.0), [5.0, 0.5, 0.0], atol=1e-12
    )
    with pytest.raises(ConfigError):
        sensation([1.0], k=10.0, alpha=1.0)


def test_composite_item_sums_stimuli_then_applies_g() -> None:
    # rows (1,0,2) + (3,0,−4) = (4, 0, −2); k = 1, α = 2: g = (log₂4 + 1, 0, 0) = (3, 0, 0)
    np.testing.assert_allclose(
        composite_item([[1, 0, 2], [3, 0, -4]], k=1.0, alpha=2.0), [3.0, 0.0, 0.0]
    )


def test_space_end_to_end_on_example_a(space_a) -> None:
    # context {h1, h2}: G⁺ = (1, 0) (above); ε_s = 0 -> Λ = {axis 0};
    # candidate h0: ĥ0 = (1, 0) -> η = sqrt((1·1)²)/1 = 1;
    # candidate h2: ĥ2 = (1/2, −1/2) -> η = (1·1/2)/(1/√2) = 1/√2.
    mapped = np.stack([space_a.map_headword("h1"), space_a.map_headword("h2")])
    centre = semantic_centre(mapped)
    subspace = select_subspace(centre, 0.0)
    candidates = np.stack([space_a.map_headword("h0"), space_a.map_headword("h2")])
    np.testing.assert_allclose(correlation(candidates, centre, subspace), [1.0, 1 / R2])


def test_empty_data_matrix_is_a_dictionary_error() -> None:
    from streamer.errors import DictionaryError

    with pytest.raises(DictionaryError):
        build_space(np.zeros((3, 0)), ["a", "b", "c"], [])
    # all-zero rows: rank 0, an empty basis, no crash
    space = build_space(np.zeros((2, 2)), ["a", "b"], ["x", "y"])
    assert space.rank == 0
