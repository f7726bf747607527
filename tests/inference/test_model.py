import numpy as np
import pytest

from prsr.exceptions import InvalidInputError
from prsr.inference.model import (
    check_hard_evidence,
    edge_log_factors,
    is_consistent,
    log_weight,
    transitive_closure,
    world_costs,
)


def test_log_weight_is_sum_of_edge_terms(rng):
    P = rng.uniform(0.05, 0.95, (4, 4))
    W = np.zeros((4, 4), dtype=bool)
    W[0, 1] = W[0, 2] = W[1, 2] = True
    expected = sum(
        np.log(P[i, j]) if W[i, j] else np.log(1 - P[i, j])
        for i in range(4)
        for j in range(4)
        if i != j
    )
    assert log_weight(P, W) == pytest.approx(expected)


def test_log_weight_of_inconsistent_and_impossible_worlds():
    P = np.full((3, 3), 0.5)
    W = np.zeros((3, 3), dtype=bool)
    W[0, 1] = W[1, 2] = True
    assert log_weight(P, W) == -np.inf
    P[0, 1] = 0.0
    assert log_weight(P, transitive_closure(W)) == -np.inf


def test_closure_is_consistent_and_minimal(rng):
    for _ in range(20):
        W = rng.random((6, 6)) < 0.2
        C = transitive_closure(W)
        assert is_consistent(C)
        assert np.all(C[W & ~np.eye(6, dtype=bool)])
        if is_consistent(W):
            np.testing.assert_array_equal(C, W & ~np.eye(6, dtype=bool))


def test_world_costs_count_supported_objects():
    W = np.array([[0, 1, 1], [1, 0, 1], [0, 0, 0]], dtype=bool)
    np.testing.assert_array_equal(world_costs(W), [2, 2, 0])


def test_edge_log_factors_hard_entries():
    on, off = edge_log_factors([[0, 1.0], [0.0, 0]])
    assert on[0, 1] == 0.0 and off[0, 1] == -np.inf
    assert on[1, 0] == -np.inf and off[1, 0] == 0.0


def test_bad_worlds():
    with pytest.raises(InvalidInputError, match="square"):
        is_consistent(np.zeros((2, 3)))
    with pytest.raises(InvalidInputError, match="0/1"):
        is_consistent([[0, 2], [0, 0]])
    with pytest.raises(InvalidInputError, match="same shape"):
        log_weight(np.full((3, 3), 0.5), np.zeros((2, 2)))


def test_check_hard_evidence_accepts_soft():
    check_hard_evidence(np.full((4, 4), 0.5))
