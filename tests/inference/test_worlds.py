import itertools

import numpy as np
import pytest

from prsr import consistent_worlds, count_consistent_worlds, is_consistent
from prsr.exceptions import InvalidInputError, TooLargeError
from prsr.inference.reference import filtered_worlds

A000798 = [1, 4, 29, 355, 6942, 209527, 9535241, 642779354]


def _brute_force_worlds(n):
    """Independent reference in pure Python: every assignment, checked triple by triple."""
    pairs = list(itertools.permutations(range(n), 2))
    found = set()
    for bits in itertools.product([0, 1], repeat=len(pairs)):
        rel = {p for p, b in zip(pairs, bits) if b}
        if all((i, k) in rel for (i, j) in rel for (jj, k) in rel if jj == j and k != i):
            found.add(frozenset(rel))
    return found


def _as_set(worlds):
    return {frozenset(map(tuple, np.argwhere(w))) for w in worlds}


@pytest.mark.parametrize("n", range(1, 8))
def test_counts_match_oeis_a000798(n):
    assert count_consistent_worlds(n) == A000798[n - 1]


@pytest.mark.slow
def test_count_n8():
    assert count_consistent_worlds(8) == A000798[7]


def test_paper_table_one():
    # q' and q'/q of the paper's Table I
    # (n, q', q'/q in %, half a unit of the last printed digit)
    rows = [
        (3, 29, 45.3, 0.05),
        (4, 355, 8.67, 0.005),
        (5, 6942, 0.66, 0.005),
        (6, 209527, 0.02, 0.005),
    ]
    for n, q_prime, ratio, half_unit in rows:
        assert count_consistent_worlds(n) == q_prime
        assert abs(100 * q_prime / 2 ** (n * (n - 1)) - ratio) <= half_unit


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_enumeration_equals_pure_python_brute_force(n):
    assert _as_set(consistent_worlds(n)) == _brute_force_worlds(n)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_enumeration_equals_paper_filter(n):
    ours = consistent_worlds(n)
    ref = filtered_worlds(n)
    assert len(ours) == len(ref) == A000798[n - 1]
    assert _as_set(ours) == _as_set(ref)


@pytest.mark.parametrize("n", [3, 5, 6])
def test_worlds_are_distinct_consistent_and_irreflexive(n):
    W = consistent_worlds(n)
    assert not W[:, np.arange(n), np.arange(n)].any()
    flat = np.packbits(W.reshape(len(W), -1), axis=1)
    assert len(np.unique(flat, axis=0)) == len(W)
    # transitivity over distinct triples, vectorised over all worlds
    R = W.copy()
    R[:, np.arange(n), np.arange(n)] = True
    two = np.einsum("wij,wjk->wik", R.astype(np.int32), R.astype(np.int32)) > 0
    assert np.all(R | ~two)
    assert all(is_consistent(w) for w in W[:: max(1, len(W) // 50)])


def test_bad_n():
    with pytest.raises(InvalidInputError, match="n must be an integer >= 1"):
        count_consistent_worlds(0)
    with pytest.raises(InvalidInputError, match=r"n must be an integer >= 1; got \[3\]"):
        count_consistent_worlds([3])  # was the cache's TypeError: unhashable type
    with pytest.raises(InvalidInputError):
        consistent_worlds(2.5)
    with pytest.raises(TooLargeError, match="n = 9"):
        count_consistent_worlds(9)
    with pytest.raises(TooLargeError, match="exact_posterior"):
        consistent_worlds(8)
    with pytest.raises(TooLargeError, match="consistent_worlds"):
        filtered_worlds(6)
