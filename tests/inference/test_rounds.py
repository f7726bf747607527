"""The rounds of an adaptive run: the 1.5x step (off by default) against exact inference."""

from __future__ import annotations

import numpy as np
import pytest
from _brute import brute_marginals, inserted_worlds

from prsr._synthetic import REGIMES, regime_matrix
from prsr.inference import _mcmc_summaries
from prsr.inference.mcmc import sample_posterior


@pytest.mark.parametrize("regime", REGIMES)
def test_the_one_and_a_half_step_keeps_the_marginals_within_0_02_of_exact(regime, monkeypatch):
    n = 6
    P = regime_matrix(regime, n, 100 + n)
    exact = brute_marginals(P, inserted_worlds(n))
    default = sample_posterior(P, num_samples=2000, random_state=n)
    monkeypatch.setattr(_mcmc_summaries, "GROWTH_STEP", 1.5)
    post = sample_posterior(P, num_samples=2000, random_state=n)
    err = np.abs(post.marginals - exact)
    assert err.max() <= 0.02, f"max error {err.max():.4f}"
    assert np.all(err <= 5 * post.diagnostics["mcse"] + 1e-3)
    assert post.diagnostics["max_rhat"] <= 1.01
    # the runs share the chains: never longer than the doubling run; where a round stopped
    # after 1.5x its length, 3/4 of the draws are kept, at the doubled thinning
    d, g = post.diagnostics, default.diagnostics
    assert d["num_sweeps"] <= g["num_sweeps"]
    assert d["num_samples"] in (2000, 1500)
    assert d["num_sweeps"] == 500 + d["num_samples"] * d["thin"]
    if d["num_sweeps"] == g["num_sweeps"]:
        np.testing.assert_array_equal(post.marginals, default.marginals)


def test_some_runs_stop_after_a_one_and_a_half_step(monkeypatch):
    # Uniform at n = 6: after one round the MCSE is close enough; confident: after several
    # (2000 draws per chain: the doubling runs take 4500 and 32500 sweeps).
    monkeypatch.setattr(_mcmc_summaries, "GROWTH_STEP", 1.5)
    for regime, seed, sweeps in (("uniform", 0, 3500), ("confident", 1, 24500)):
        P = regime_matrix(regime, 6, 106)
        d = sample_posterior(P, num_samples=2000, random_state=seed).diagnostics
        assert (d["num_sweeps"], d["num_samples"]) == (sweeps, 1500)
