"""P(best), P(cost 0) and the Monte Carlo errors from the sampler's draws, against exact."""

from __future__ import annotations

import numpy as np
import pytest
from _brute import inserted_worlds

from prsr._synthetic import REGIMES, regime_matrix
from prsr.inference._cost_draws import sampled_cost_summaries
from prsr.inference.exact import exact_posterior
from prsr.inference.mcmc import sample_posterior


@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("n", [3, 5, 6])
def test_sampled_decision_quantities_match_exact(n, regime):
    P = regime_matrix(regime, n, 200 + n)
    exact = exact_posterior(P)
    post = sample_posterior(P, random_state=n)
    d = post.diagnostics
    checks = {
        "prob_best": (post.prob_best, exact.prob_best, d["prob_best_mcse"]),
        "prob_zero_cost": (post.prob_zero_cost, exact.prob_zero_cost, d["prob_zero_cost_mcse"]),
        "expected_costs": (post.expected_costs, exact.expected_costs, post.expected_cost_mcse),
        "margin": (
            np.array([post.margin]),
            np.array(
                [exact.expected_costs[post.best_two[1]] - exact.expected_costs[post.best_two[0]]]
            ),
            np.array([post.margin_mcse]),
        ),
    }
    for name, (got, want, mcse) in checks.items():
        err = np.abs(got - want)
        # within 5 MCSE, plus the 1e-3 allowance of the marginal tests for states of
        # total mass ~1e-4 that a run may never visit (their MCSE estimate is 0)
        assert np.all(err <= 5 * mcse + 1e-3), f"{name}: error {err} vs 5 MCSE {5 * mcse}"
        assert np.all(mcse >= 0) and np.all(mcse < 0.05), f"{name}: MCSE {mcse}"
    assert np.all(post.prob_zero_cost <= post.prob_best)
    assert post.prob_best.sum() >= 1.0 - 1e-12


def test_summaries_equal_direct_counts_over_the_worlds():
    # Synthetic draws: the kept worlds of a 4-object problem, each given forced codes,
    # so the Rao-Blackwellised costs are the worlds' own costs.
    rng = np.random.default_rng(0)
    worlds = inserted_worlds(4)
    pick = worlds[rng.integers(len(worlds), size=(2, 50))]  # (C, D, n, n)
    codes = np.where(pick, 2, 0).astype(np.int8)
    succ = (pick.astype(np.uint64) << np.arange(4, dtype=np.uint64)).sum(axis=3)
    s = sampled_cost_summaries(codes, succ.astype(np.uint64), np.full((4, 4), 0.5))
    cost = pick.sum(axis=3)
    np.testing.assert_array_equal(
        s["prob_best"], (cost == cost.min(axis=2, keepdims=True)).mean(axis=(0, 1))
    )
    np.testing.assert_array_equal(s["prob_zero_cost"], (cost == 0).mean(axis=(0, 1)))
    assert s["expected_cost_mcse"].shape == (4,) and s["margin_mcse"] >= 0


def test_mcse_columns_is_the_diagnostics_estimator():
    from prsr.inference._cost_draws import mcse_columns
    from prsr.inference.diagnostics import summary

    rng = np.random.default_rng(1)
    ar = np.zeros((4, 500, 3))
    for t in range(1, 500):  # autocorrelated chains, a binary and a constant column
        ar[:, t, 0] = 0.9 * ar[:, t - 1, 0] + rng.normal(size=4)
    ar[:, :, 1] = rng.random((4, 500)) < 0.3
    ar[:, :, 2] = 2.0
    np.testing.assert_allclose(mcse_columns(ar), summary(ar)["mcse"], rtol=1e-12)
    assert mcse_columns(ar)[2] == 0.0
    assert np.isnan(mcse_columns(ar[:, :3])[0])
