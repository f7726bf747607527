import itertools

import numpy as np
import pytest

from prsr import Box
from prsr.decision.policies import (
    Choice,
    HeightDecisionMaker,
    IndependentDecisionMaker,
    OracleDecisionMaker,
    PayoffDecisionMaker,
    RandomDecisionMaker,
)
from prsr.exceptions import InvalidInputError
from prsr.metrics import random_expected_mse, true_costs

CARTON = (0.4, 0.4, 0.4)


def tower(n=3):
    """n cartons stacked on the floor; box k rests on box k - 1."""
    return [Box(CARTON, (0.0, 1.0, 0.2 + 0.4 * k)) for k in range(n)]


def tower_support(n=3):
    # Removing box i makes every box above it move.
    return np.triu(np.ones((n, n), bool), k=1)


def brute_force_expected_costs(P):
    """Eq. 13 by enumerating all 2^(n(n-1)) assignments and keeping the transitive ones."""
    n = len(P)
    pairs = [(i, j) for i in range(n) for j in range(n) if i != j]
    total = 0.0
    ec = np.zeros(n)
    for bits in itertools.product((0, 1), repeat=len(pairs)):
        S = np.zeros((n, n), bool)
        for (i, j), b in zip(pairs, bits):
            S[i, j] = b
        transitive = all(
            S[i, k] or not (S[i, j] and S[j, k])
            for i in range(n)
            for j in range(n)
            for k in range(n)
            if len({i, j, k}) == 3
        )
        if not transitive:
            continue
        w = np.prod([P[i][j] if S[i, j] else 1 - P[i][j] for i, j in pairs])
        total += w
        ec += w * S.sum(axis=1)
    return ec / total


# Found by search: the world model and the independent row sums disagree here.
DISAGREE_P = np.array([[0.0, 1.0, 0.1], [0.9, 0.0, 0.4], [0.8, 0.4, 0.0]])


def test_payoff_matches_brute_force_and_differs_from_independent():
    ec = brute_force_expected_costs(DISAGREE_P)
    payoff = PayoffDecisionMaker().choose_from_probabilities(DISAGREE_P)
    independent = IndependentDecisionMaker().choose_from_probabilities(DISAGREE_P)
    np.testing.assert_allclose(payoff.expected_costs, ec, atol=1e-10)
    assert payoff.index == int(np.argmin(ec)) == 1
    np.testing.assert_allclose(independent.expected_costs, DISAGREE_P.sum(axis=1))
    assert independent.index == 0
    np.testing.assert_array_equal(payoff.P, DISAGREE_P)


@pytest.mark.parametrize("maker", [PayoffDecisionMaker(), IndependentDecisionMaker()])
def test_probability_makers_pick_the_top_of_a_confident_tower(maker):
    S = tower_support(4)
    P = np.where(S, 0.9, 0.1)
    np.fill_diagonal(P, 0)
    choice = maker.choose_from_probabilities(P, tower(4))
    assert isinstance(choice, Choice)
    assert choice.index == 3


def test_probability_makers_check_set_size():
    with pytest.raises(InvalidInputError, match="3 objects but 2 boxes"):
        IndependentDecisionMaker().choose_from_probabilities(np.zeros((3, 3)), tower(2))


def test_payoff_rejects_unknown_method():
    with pytest.raises(InvalidInputError, match="method"):
        PayoffDecisionMaker(method="magic")


def test_height_picks_highest_centre_and_breaks_ties_low():
    boxes = tower(3)
    assert HeightDecisionMaker().choose(boxes[::-1], []).index == 0
    row = [Box(CARTON, (x, 1.0, 0.2)) for x in (-0.5, 0.0, 0.5)]
    assert HeightDecisionMaker().choose(row, []).index == 0
    tilted = [
        Box(CARTON, (0, 1, 0.2)),
        Box((0.6, 0.4, 0.4), (0.6, 1, 0.5), (0, np.sin(0.15), 0, np.cos(0.15))),
    ]
    assert HeightDecisionMaker().choose(tilted, np.zeros((0, 3))).index == 1


def test_oracle_picks_minimum_true_cost():
    boxes = tower(4)
    S = tower_support(4)
    assert OracleDecisionMaker(S).choose(boxes, []).index == 3
    # A per-call support overrides; ties (two uncovered boxes) go to the lower index.
    S2 = np.zeros((4, 4), bool)
    S2[0, 1] = S2[2, 1] = True
    choice = OracleDecisionMaker(S).choose(boxes, [], support=S2)
    assert choice.index == 1
    np.testing.assert_array_equal(choice.expected_costs, true_costs(S2))


def test_oracle_needs_matching_ground_truth():
    with pytest.raises(InvalidInputError, match="ground truth"):
        OracleDecisionMaker().choose(tower(3), [])
    with pytest.raises(InvalidInputError, match="4 boxes but 3"):
        OracleDecisionMaker(tower_support(4)).choose(tower(3), [])


def test_random_is_reproducible_and_uniform():
    boxes = tower(5)
    a = [RandomDecisionMaker(random_state=7).choose(boxes, []).index for _ in range(3)]
    b = [RandomDecisionMaker(random_state=7).choose(boxes, []).index for _ in range(3)]
    assert a == b
    dm = RandomDecisionMaker(random_state=1)
    picks = np.array([dm.choose(boxes, []).index for _ in range(5000)])
    counts = np.bincount(picks, minlength=5)
    # Each count ~ Binomial(5000, 0.2): sd 28; 5 sd bound.
    assert np.all(np.abs(counts - 1000) < 5 * 28.3)
    assert (
        dm.choose(boxes, [], random_state=3).index == RandomDecisionMaker(3).choose(boxes, []).index
    )


def test_random_monte_carlo_mse_converges_to_closed_form():
    rng = np.random.default_rng(2)
    sets = []
    for _ in range(40):
        S = rng.uniform(size=(5, 5)) < 0.25
        np.fill_diagonal(S, False)
        sets.append(S)
    closed = np.mean([random_expected_mse(S) for S in sets])
    dm = RandomDecisionMaker(random_state=11)
    boxes = tower(5)
    sq = []
    for _ in range(500):
        for S in sets:
            c = true_costs(S)
            sq.append((c[dm.choose(boxes, []).index] - c.min()) ** 2)
    sq = np.asarray(sq, float)
    # Monte Carlo standard error of the mean of 20000 draws.
    se = sq.std(ddof=1) / np.sqrt(sq.size)
    assert abs(sq.mean() - closed) < 4 * se
    assert closed > 0.1  # the sets are not trivial


@pytest.mark.parametrize(
    "maker",
    [HeightDecisionMaker(), RandomDecisionMaker(0), OracleDecisionMaker(tower_support(3))],
)
def test_makers_reject_bad_input(maker):
    with pytest.raises(InvalidInputError, match="empty"):
        maker.choose([], [])
    with pytest.raises(InvalidInputError, match=r"boxes\[1\]"):
        maker.choose([tower(1)[0], "box"], [])
    with pytest.raises(InvalidInputError, match="single Box"):
        maker.choose(tower(1)[0], [])
    with pytest.raises(InvalidInputError, match=r"\(N, 3\)"):
        maker.choose(tower(3), np.zeros((4, 2)))
    with pytest.raises(InvalidInputError, match="finite"):
        maker.choose(tower(3), [[0, 0, np.nan]])


class _TopDown:
    """Stand-in classifier: P(SUPP(X, Y)) = 0.9 when X's bottom is lower than Y's, else 0.1."""

    classes_ = np.array([False, True])

    def predict_proba(self, F):
        p = np.where(F[:, 3] < -0.1, 0.9, 0.1)  # feature 3: zmin(X) - zmin(Y)
        return np.column_stack([1 - p, p])


@pytest.mark.parametrize("maker_cls", [PayoffDecisionMaker, IndependentDecisionMaker])
def test_choose_estimates_P_with_the_classifier(maker_cls):
    from prsr.classifier import support_probabilities

    boxes = tower(3)[::-1]  # top box first
    points = np.random.default_rng(0).uniform(0, 1, size=(50, 3))
    maker = maker_cls(_TopDown())
    choice = maker.choose(boxes, points)
    P = support_probabilities(boxes, points, _TopDown())
    np.testing.assert_array_equal(choice.P, P)
    assert choice.index == maker.choose_from_probabilities(P).index == 0
