import math

import numpy as np
import pytest
from scipy.stats import entropy as scipy_entropy

from prsr.exceptions import InvalidInputError
from prsr.metrics import (
    average_entropy,
    balanced_error_rate,
    correct_selection_rate,
    mse_cost,
    random_expected_mse,
    success_rate,
    true_costs,
)

# Four boxes after the paper's Fig. 2b: A carries B, C, D; B carries C, D; D carries C.
FIG2B = np.array(
    [
        [0, 1, 1, 1],
        [0, 0, 1, 1],
        [0, 0, 0, 0],
        [0, 0, 1, 0],
    ],
    dtype=bool,
)


def test_true_costs_match_paper_fig2b():
    # The paper: "the costs of removing A, B, C and D are 3, 2, 0 and 1".
    assert true_costs(FIG2B).tolist() == [3, 2, 0, 1]


def test_true_costs_ignore_diagonal_and_accept_ints():
    S = FIG2B.astype(int)
    np.fill_diagonal(S, 1)
    assert true_costs(S).tolist() == [3, 2, 0, 1]


@pytest.mark.parametrize(
    "bad", [np.zeros((2, 3)), np.zeros(3), np.full((2, 2), 0.5), np.zeros((0, 0))]
)
def test_true_costs_reject_bad_support(bad):
    with pytest.raises(InvalidInputError, match="support"):
        true_costs(bad)


def test_mse_cost_hand_example_and_loop():
    dmc = [3, 0, 1, 2, 0]
    mpc = [0, 0, 1, 0, 0]
    assert mse_cost(dmc, mpc) == pytest.approx((9 + 0 + 0 + 4 + 0) / 5)
    rng = np.random.default_rng(0)
    mpc = rng.integers(0, 3, size=50)
    dmc = mpc + rng.integers(0, 4, size=50)
    loop = sum((a - b) ** 2 for a, b in zip(dmc, mpc)) / len(dmc)
    assert mse_cost(dmc, mpc) == pytest.approx(loop)


def test_mse_cost_rejects_bad_input():
    with pytest.raises(InvalidInputError, match="one value per set"):
        mse_cost([1, 2], [0])
    with pytest.raises(InvalidInputError, match="empty"):
        mse_cost([], [])
    with pytest.raises(InvalidInputError, match="swap"):
        mse_cost([0, 1], [1, 0])


def test_correct_selection_rate_counts_ties_as_correct():
    # set 0: chose a minimum-cost box; set 1: not; set 2: min cost shared, chose one.
    assert correct_selection_rate([0, 2, 1], [0, 0, 1]) == pytest.approx(2 / 3)


def test_random_expected_mse_hand_example():
    # Fig. 2b costs (3, 2, 0, 1): (9 + 4 + 0 + 1) / 4 = 3.5.
    assert random_expected_mse(FIG2B) == pytest.approx(3.5)
    # No support at all: every choice is optimal.
    assert random_expected_mse(np.zeros((5, 5), bool)) == 0.0


def test_average_entropy_hand_values():
    assert average_entropy(np.full((3, 3), 0.5)) == pytest.approx(math.log(2))
    assert average_entropy(FIG2B.astype(float)) == 0.0
    h = -(0.25 * math.log(0.25) + 0.75 * math.log(0.75))
    assert average_entropy(np.full((4, 4), 0.25)) == pytest.approx(h)


def test_average_entropy_against_scipy(rng):
    P = rng.uniform(0, 1, size=(5, 5))
    off = ~np.eye(5, dtype=bool)
    reference = np.mean([scipy_entropy([p, 1 - p]) for p in P[off]])
    assert average_entropy(P) == pytest.approx(reference, rel=1e-12)


def test_average_entropy_needs_two_objects():
    with pytest.raises(InvalidInputError, match="n >= 2"):
        average_entropy([[0.0]])


def _loop_confusion(P, S):
    n = len(P)
    tp = fn = tn = fp = 0
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            pred = P[i][j] > 0.5
            if S[i][j]:
                tp += pred
                fn += not pred
            else:
                fp += pred
                tn += not pred
    return tp, fn, tn, fp


def test_ber_and_success_rate_against_loop(rng):
    for _ in range(20):
        P = rng.uniform(0, 1, size=(5, 5))
        S = rng.uniform(size=(5, 5)) < 0.3
        np.fill_diagonal(S, False)
        tp, fn, tn, fp = _loop_confusion(P, S)
        rates = []
        if tp + fn:
            rates.append(fn / (tp + fn))
        if tn + fp:
            rates.append(fp / (tn + fp))
        assert balanced_error_rate(P, S) == pytest.approx(np.mean(rates))
        assert success_rate(P, S) == pytest.approx((tp + tn) / 20)


def test_ber_hand_example():
    # SUPP pairs (0,1) right and (2,3) missed; not-SUPP pairs: (1,0) false alarm, 9 right.
    P = np.zeros((4, 4))
    P[0, 1] = 0.8
    P[2, 3] = 0.3
    P[1, 0] = 0.7
    S = np.zeros((4, 4), bool)
    S[0, 1] = S[2, 3] = True
    assert balanced_error_rate(P, S) == pytest.approx(0.5 * (1 / 2 + 1 / 10))
    assert success_rate(P, S) == pytest.approx(10 / 12)


def test_ber_with_one_class_only_is_that_class_error_rate():
    S = np.zeros((3, 3), bool)
    P = np.zeros((3, 3))
    P[0, 1] = 0.9  # one false alarm among 6 not-SUPP pairs
    assert balanced_error_rate(P, S) == pytest.approx(1 / 6)


def test_threshold_is_strict():
    # P = 0.5 exactly is predicted not-SUPP, as SupportClassifier.predict (argmax) does.
    P = np.full((2, 2), 0.5)
    S = np.zeros((2, 2), bool)
    assert success_rate(P, S) == 1.0


def test_confusion_rejects_mismatched_shapes():
    with pytest.raises(InvalidInputError, match="same set"):
        balanced_error_rate(np.zeros((3, 3)), np.zeros((4, 4), bool))
    with pytest.raises(InvalidInputError, match="threshold"):
        success_rate(np.zeros((3, 3)), np.zeros((3, 3), bool), threshold=2)
