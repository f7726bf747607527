import itertools

import numpy as np
import pytest

from prsr import decide, exact_posterior, payoff_matrix, world_costs
from prsr.exceptions import InconsistentEvidenceError, InvalidInputError, TooLargeError
from prsr.inference.model import is_consistent
from prsr.inference.reference import filtered_posterior_marginals


def brute_force_marginals(P):
    """Independent pure-Python reference: all 2^m assignments, Eq. 8 weights, filter, Eq. 9."""
    P = np.asarray(P, dtype=float)
    n = len(P)
    pairs = list(itertools.permutations(range(n), 2))
    Z = 0.0
    M = np.zeros((n, n))
    for bits in itertools.product([0, 1], repeat=len(pairs)):
        W = np.zeros((n, n), dtype=bool)
        w = 1.0
        for (i, j), b in zip(pairs, bits):
            W[i, j] = b
            w *= P[i, j] if b else 1.0 - P[i, j]
        if w == 0.0 or not is_consistent(W):
            continue
        Z += w
        M += w * W
    return M / Z, np.log(Z)


def regimes(n, rng):
    near = rng.choice([0.02, 0.98], size=(n, n)) + rng.uniform(-0.015, 0.015, (n, n))
    hard = rng.uniform(0.1, 0.9, (n, n))
    hard[0, 1] = 1.0
    hard[1, 2] = 1.0
    hard[2, 0] = 0.0 if n > 3 else 1.0  # a cycle closure at n = 3 would be needed otherwise
    hard[n - 1, 0] = 0.0
    return {
        "uniform": rng.uniform(0.05, 0.95, (n, n)),
        "near_0_1": near,
        "dense_0.9": np.full((n, n), 0.9),
        "hard_evidence": hard,
    }


@pytest.mark.parametrize("n", [3, 4])
def test_marginals_against_pure_python_brute_force(n, rng):
    for name, P in regimes(n, rng).items():
        post = exact_posterior(P)
        ref, logz = brute_force_marginals(P)
        np.testing.assert_allclose(post.marginals, ref, atol=1e-12, err_msg=name)
        assert post.log_normalizer == pytest.approx(logz, abs=1e-10)


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_marginals_against_paper_filter(n, rng):
    for name, P in regimes(max(n, 3), rng).items():
        P = P[:n, :n]
        if name == "hard_evidence" and n < 3:
            continue
        post = exact_posterior(P)
        ref, logz = filtered_posterior_marginals(P)
        np.testing.assert_allclose(post.marginals, ref, atol=1e-12, err_msg=name)
        assert post.log_normalizer == pytest.approx(logz, abs=1e-9)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_expected_costs_equal_payoff_matrix(n, rng):
    P = rng.uniform(0.05, 0.95, (n, n))
    post = exact_posterior(P)
    pm = payoff_matrix(P)
    assert pm.probabilities.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(pm.probabilities @ pm.costs, post.expected_costs, atol=1e-10)
    np.testing.assert_allclose(pm.expected_costs, post.expected_costs, atol=1e-10)
    marg = np.tensordot(pm.probabilities, pm.worlds.astype(float), axes=1)
    np.testing.assert_allclose(marg, post.marginals, atol=1e-10)
    assert decide(P, method="exact").action == pm.action


def test_two_objects_are_independent():
    P = np.array([[0.0, 0.3], [0.8, 0.0]])
    np.testing.assert_allclose(exact_posterior(P).marginals, P)


def test_one_object():
    post = exact_posterior([[0.7]])
    assert post.marginals.shape == (1, 1) and post.expected_costs[0] == 0.0
    assert decide([[0.2]]).action == 0


def test_transitivity_raises_implied_edge():
    # A->B and B->C almost sure: A->C must follow although its prior is low
    P = np.full((3, 3), 0.01)
    P[0, 1] = P[1, 2] = 0.999
    post = exact_posterior(P)
    # dominant worlds: {AB, BC, AC} (weight ~ .999^2 * .01) against dropping AB or BC
    # (~ .999 * .001 * .99 each), so P(AC) ~ 0.00998 / (0.00998 + 0.00198) ~ 0.83
    assert post.marginals[0, 2] == pytest.approx(0.00998 / (0.00998 + 0.00198), abs=0.01)
    assert post.marginals[0, 2] > 50 * P[0, 2]


def test_paper_fig2b_costs():
    # Fig. 2b: removal costs of A, B, C, D are 3, 2, 0, 1
    A, B, C, D = range(4)
    W = np.zeros((4, 4), dtype=bool)
    for i, j in [(A, B), (A, C), (A, D), (B, C), (B, D), (D, C)]:
        W[i, j] = True
    assert is_consistent(W)
    np.testing.assert_array_equal(world_costs(W), [3, 2, 0, 1])
    # Hard evidence that pins exactly this world: the posterior is a point mass on it
    P = W.astype(float)
    post = exact_posterior(P)
    np.testing.assert_array_equal(post.marginals, W.astype(float))
    np.testing.assert_array_equal(post.expected_costs, [3, 2, 0, 1])
    assert decide(P).action == C


@pytest.mark.parametrize("n", [3, 5, 7])
def test_invariants(n, rng):
    P = rng.uniform(0, 1, (n, n))
    post = exact_posterior(P)
    M = post.marginals
    assert np.all((M >= 0) & (M <= 1))
    assert np.all(np.diag(M) == 0)
    assert np.all((post.expected_costs >= 0) & (post.expected_costs <= n - 1))
    assert post.num_worlds == [1, 4, 29, 355, 6942, 209527, 9535241][n - 1]
    # transitivity of the posterior: P(i->k) >= P(i->j and j->k) >= P(i->j) + P(j->k) - 1
    for i, j, k in itertools.permutations(range(n), 3):
        assert M[i, k] >= M[i, j] + M[j, k] - 1 - 1e-9


def test_symmetric_objects_tie_to_lowest_index():
    P = np.full((4, 4), 0.5)
    d = decide(P)
    assert d.action == 0
    np.testing.assert_allclose(d.expected_costs, d.expected_costs[0])


def test_hard_evidence_agrees_with_limit(rng):
    P = rng.uniform(0.1, 0.9, (4, 4))
    P[0, 1] = 1.0
    P[2, 3] = 0.0
    soft = P.copy()
    soft[0, 1] = 1 - 1e-12
    soft[2, 3] = 1e-12
    np.testing.assert_allclose(
        exact_posterior(P).marginals, exact_posterior(soft).marginals, atol=1e-9
    )


@pytest.mark.parametrize(
    "P, match",
    [
        ([[0, 0.5, 0.1]], "square"),
        (np.zeros((2, 3)), "square"),
        ([["a", "b"], ["c", "d"]], "numeric"),
        ([[0, np.nan], [0.5, 0]], r"P\[0, 1\] = nan"),
        ([[0, 1.5], [0.5, 0]], r"\[0, 1\]"),
        ([[0, -0.1], [0.5, 0]], r"\[0, 1\]"),
        (np.zeros((0, 0)), "at least one"),
    ],
)
def test_bad_P(P, match):
    with pytest.raises(InvalidInputError, match=match):
        exact_posterior(P)
    with pytest.raises(InvalidInputError, match=match):
        decide(P)


def test_too_large_points_to_mcmc():
    with pytest.raises(TooLargeError, match="method='mcmc'"):
        exact_posterior(np.full((9, 9), 0.5))
    with pytest.raises(TooLargeError, match="n = 8"):
        decide(np.full((9, 9), 0.5), method="exact")


def test_contradictory_hard_evidence_names_the_triple():
    P = np.full((4, 4), 0.5)
    P[1, 2] = P[2, 3] = 1.0
    P[1, 3] = 0.0
    with pytest.raises(InconsistentEvidenceError, match=r"1 -> 2 -> 3.*P\[1, 3\] = 0.*triple"):
        exact_posterior(P)
    with pytest.raises(InconsistentEvidenceError):
        payoff_matrix(P)


def test_hard_evidence_long_chain_named():
    P = np.full((5, 5), 0.5)
    P[0, 1] = P[1, 2] = P[2, 3] = 1.0
    P[0, 3] = 0.0
    with pytest.raises(InconsistentEvidenceError, match="0 -> 1 -> 2 -> 3"):
        exact_posterior(P)


def test_mutual_support_hard_evidence_is_consistent():
    P = np.full((3, 3), 0.5)
    P[0, 1] = P[1, 0] = 1.0  # mutual support is legitimate (the paper allows both)
    post = exact_posterior(P)
    assert post.marginals[0, 1] == 1.0 and post.marginals[1, 0] == 1.0
    # 0 and 1 are equivalent: they relate identically to 2
    assert post.marginals[0, 2] == pytest.approx(post.marginals[1, 2])


def test_decide_rejects_unknown_method_and_options():
    with pytest.raises(InvalidInputError, match="method must be one of"):
        decide(np.full((3, 3), 0.5), method="gibbs")
    with pytest.raises(InvalidInputError, match="sampler options"):
        decide(np.full((3, 3), 0.5), method="exact", num_samples=10)


def test_payoff_too_large():
    with pytest.raises(TooLargeError, match="n = 7"):
        payoff_matrix(np.full((8, 8), 0.5))


def test_auto_ignores_valid_sampler_options_when_exact_and_rejects_unknown(rng):
    P = rng.uniform(0.05, 0.95, (4, 4))
    d = decide(P, method="auto", num_samples=100)
    assert d.method == "exact"
    np.testing.assert_array_equal(d.expected_costs, exact_posterior(P).expected_costs)
    with pytest.raises(InvalidInputError, match="unknown sampler options"):
        decide(P, method="auto", num_sample=100)


def brute_force_cost_probabilities(P):
    """P(cost of j is the minimum over all objects) and P(cost of j is 0), by brute force.

    Loops over all 2^m assignments, keeps the transitive ones (Eq. 8-9 weights); the
    cost of j in a world is the number of objects it supports; ties count for every
    tied object.
    """
    P = np.asarray(P, dtype=float)
    n = len(P)
    pairs = list(itertools.permutations(range(n), 2))
    Z = 0.0
    best = np.zeros(n)
    zero = np.zeros(n)
    for bits in itertools.product([0, 1], repeat=len(pairs)):
        W = np.zeros((n, n), dtype=bool)
        w = 1.0
        for (i, j), b in zip(pairs, bits):
            W[i, j] = b
            w *= P[i, j] if b else 1.0 - P[i, j]
        if w == 0.0 or not is_consistent(W):
            continue
        cost = W.sum(axis=1)
        Z += w
        best += w * (cost == cost.min())
        zero += w * (cost == 0)
    return best / Z, zero / Z


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_prob_best_and_zero_cost_against_brute_force(n, rng):
    for name, P in regimes(max(n, 3), rng).items():
        P = P[:n, :n]
        if name == "hard_evidence" and n < 3:
            continue
        post = exact_posterior(P)
        best, zero = brute_force_cost_probabilities(P)
        np.testing.assert_allclose(post.prob_best, best, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(post.prob_zero_cost, zero, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("n", [5, 6])
def test_prob_best_and_zero_cost_against_enumerated_worlds(n, rng):
    from _brute import inserted_worlds

    worlds = inserted_worlds(n)  # every preorder, built independently of prsr
    off = ~np.eye(n, dtype=bool)
    for name, P in regimes(n, rng).items():
        post = exact_posterior(P)
        w = np.where(worlds, P, 1.0 - P)[:, off].prod(axis=1)
        w /= w.sum()
        cost = worlds.sum(axis=2)
        best = w @ (cost == cost.min(axis=1, keepdims=True))
        zero = w @ (cost == 0)
        np.testing.assert_allclose(post.prob_best, best, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(post.prob_zero_cost, zero, atol=1e-12, err_msg=name)
        # a world always has a best object; a cost-0 object is always best
        assert post.prob_best.sum() >= 1.0 - 1e-12
        assert np.all(post.prob_zero_cost <= post.prob_best + 1e-12)
        assert post.expected_cost_mcse is None and post.margin_mcse is None


def test_prob_best_counts_ties_for_every_tied_object():
    # Nothing supports anything: every object has cost 0 in the only world.
    post = exact_posterior(np.zeros((3, 3)))
    np.testing.assert_array_equal(post.prob_best, [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(post.prob_zero_cost, [1.0, 1.0, 1.0])
    # Fig. 2b's world (costs 3, 2, 0, 1): only C is best.
    W = np.zeros((4, 4))
    for i, j in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (3, 2)]:
        W[i, j] = 1.0
    post = exact_posterior(W)
    np.testing.assert_array_equal(post.prob_best, [0.0, 0.0, 1.0, 0.0])
    assert post.margin == 1.0 and post.best_two == (2, 3)
