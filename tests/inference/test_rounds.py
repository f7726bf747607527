"""The rounds of an adaptive run against exact inference: the 1.5x step (off by default) and
the rounds sized to R-hat once the work budget is spent (on by default)."""

from __future__ import annotations

import numpy as np
import pytest
from _brute import brute_marginals, inserted_worlds

from prsr._synthetic import REGIMES, hard_container_matrix, regime_matrix
from prsr.exceptions import ConvergenceWarning
from prsr.inference import _mcmc_summaries, _stopping, mcmc
from prsr.inference.mcmc import sample_posterior, sample_worlds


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


@pytest.mark.parametrize("regime", REGIMES)
def test_rounds_sized_to_r_hat_keep_the_marginals_within_0_02_of_exact(regime, monkeypatch):
    # The work budget spent at once, so that R-hat alone decides and sizes every round, and
    # a threshold of 1.002 for rounds long enough to hold the marginals to 0.02 (at 1.01 the
    # runs of n = 6 stop within one or two rounds, MCSE up to 0.02).
    n = 6
    P = regime_matrix(regime, n, 100 + n)
    exact = brute_marginals(P, inserted_worlds(n))
    monkeypatch.setattr(mcmc, "work_budget", lambda n: 1)
    monkeypatch.setattr(mcmc, "RHAT_THRESHOLD", 1.002)
    monkeypatch.setattr(_mcmc_summaries, "RHAT_THRESHOLD", 1.002)
    post = sample_posterior(P, num_samples=2000, random_state=n)
    d = post.diagnostics
    err = np.abs(post.marginals - exact)
    assert err.max() <= 0.02, f"max error {err.max():.4f}"
    assert np.all(err <= 5 * d["mcse"] + 1e-3)
    assert d["max_rhat"] <= 1.002
    # the kept draws are those of a fixed run at the final thinning, evenly spaced
    assert d["num_sweeps"] == 500 + d["num_samples"] * d["thin"]
    adaptive = sample_worlds(P, num_samples=2000, thin=None, random_state=n)
    fixed = sample_worlds(P, num_samples=d["num_samples"], thin=d["thin"], random_state=n)
    np.testing.assert_array_equal(adaptive, fixed)
    if regime in ("uniform", "confident", "hard"):  # grown by less than twice, more than once
        assert d["num_samples"] not in (1000, 2000) and d["rounds"] >= 2


def test_rounds_sized_to_r_hat_off_is_doubling(monkeypatch):
    # RHAT_SIZED False: the doubling rounds of before (hard 40-box P, matrix 2, seed 2:
    # 10,500 sweeps per chain sized, 16,500 doubled)
    P = hard_container_matrix(40, 120, random_state=2)
    sized = sample_posterior(P, num_samples=2000, random_state=2).diagnostics
    monkeypatch.setattr(_mcmc_summaries, "RHAT_SIZED", False)
    doubled = sample_posterior(P, num_samples=2000, random_state=2).diagnostics
    assert doubled["num_sweeps"] == 500 + 2000 * doubled["thin"]
    assert doubled["thin"] == 2 ** (doubled["rounds"] - 1)
    assert sized["num_sweeps"] < doubled["num_sweeps"]


def test_a_round_past_max_sweeps_is_cut_to_the_sweeps_left(monkeypatch):
    # R-hat never passes (threshold 1.0001), the budget is spent at once: sized rounds
    # until max_sweeps.  Set between the ends of rounds 2 and 3 of the uncapped run, the
    # cap cuts round 3 to the sweeps left; the run warns, its draws evenly spaced.
    P = regime_matrix("confident", 6, 106)
    monkeypatch.setattr(mcmc, "work_budget", lambda n: 1)
    monkeypatch.setattr(mcmc, "RHAT_THRESHOLD", 1.0001)
    monkeypatch.setattr(_mcmc_summaries, "RHAT_THRESHOLD", 1.0001)
    ends = []  # sweeps per chain at the end of each round of the uncapped run
    plan = mcmc.plan_round

    def spy(stats, target, filled, num_samples, chains, thin, sweeps, *rest):
        ends.append(sweeps)
        return plan(stats, target, filled, num_samples, chains, thin, sweeps, *rest)

    monkeypatch.setattr(mcmc, "plan_round", spy)
    options = dict(num_samples=2000, random_state=3)
    with pytest.warns(ConvergenceWarning):
        sample_posterior(P, max_sweeps=10**6, **options)
    monkeypatch.setattr(mcmc, "plan_round", plan)
    cap = ends[1] + 3 * (ends[2] - ends[1]) // 4
    with pytest.warns(ConvergenceWarning, match="has not converged"):
        d = sample_posterior(P, max_sweeps=cap, **options).diagnostics
    assert d["rounds"] == 3
    assert cap - d["thin"] < d["num_sweeps"] <= cap
    assert d["num_sweeps"] == 500 + d["num_samples"] * d["thin"]
    fixed = sample_worlds(P, num_samples=d["num_samples"], thin=d["thin"], random_state=3)
    np.testing.assert_array_equal(sample_worlds(P, thin=None, max_sweeps=cap, **options), fixed)
    # a cap that leaves less than half of round 3: the run stops after round 2
    with pytest.warns(ConvergenceWarning):
        d = sample_posterior(P, max_sweeps=ends[1] + (ends[2] - ends[1]) // 3, **options)
    assert d.diagnostics["num_sweeps"] == ends[1]


def test_rhat_noise_matches_the_largest_rhat_of_independent_draws():
    # The reference: split R-hat over 12 edges of independent draws, simulated.  Its median
    # is what rhat_noise(passing=0.5) predicts, and 99 % of the runs stay within the band.
    rng = np.random.default_rng(0)
    n, chains, draws = 4, 4, 40
    table = np.tile([0.0, 0.3, 1.0], (n * n, 1))
    off = ~np.eye(n, dtype=bool).ravel()
    largest = np.array([
        _mcmc_summaries._stats(
            rng.choice(3, size=(chains, draws, n, n), p=[0.3, 0.4, 0.3]).astype(np.int8),
            table, rhat_only=True,
        )[off, 0].max()
        for _ in range(300)
    ])  # fmt: skip
    typical = _stopping.rhat_noise(draws, chains, 12, passing=0.5)
    low = _stopping.rhat_noise(draws, chains, 12, passing=0.1)
    band = _stopping.rhat_noise(draws, chains, 12)
    assert 0.4 <= np.mean(largest <= typical) <= 0.6
    assert 0.05 <= np.mean(largest <= low) <= 0.15
    assert np.mean(largest <= band) >= 0.97
    assert low > _mcmc_summaries.RHAT_THRESHOLD  # 40 draws pass 1.01 less than 1 time in 10


def test_a_run_of_few_draws_stops_at_the_noise_of_rhat_and_says_so():
    # 20 draws per chain: split R-hat <= 1.01 fails on some edge of independent draws most
    # of the time.  The run used to thin on until max_sweeps (3.9 million sweeps, 19 s);
    # it stops once R-hat is within that noise, warns so, and is still near exact.
    P = regime_matrix("uniform", 4, 104)
    exact = brute_marginals(P, inserted_worlds(4))
    with pytest.warns(ConvergenceWarning, match=r"too few draws .* num_samples \(now 20\)"):
        post = sample_posterior(P, num_samples=20, random_state=0)
    assert post.diagnostics["num_sweeps"] < 10_000
    assert np.abs(post.marginals - exact).max() <= 0.15
    # the default draws pass R-hat: unchanged, no warning
    default = sample_posterior(P, random_state=0)
    assert default.diagnostics["max_rhat"] <= 1.01


def test_a_run_whose_rhat_is_beyond_the_noise_of_its_draws_goes_on():
    stats = np.tile([[1.001, 70.0, 0.01]], (12, 1))  # 4 objects
    stats[0] = (1.5, 5.0, 0.2)
    assert not _stopping.adaptive_done(stats, 20, 4, 0.005, True, 1.01)  # far past the noise
    stats[0, 0] = 1.06
    assert _stopping.adaptive_done(stats, 20, 4, 0.005, True, 1.01)  # within it
    # 100 draws: a rerun passes more than 1 time in 10, so the run goes on (rerolls)
    stats[0, 0] = 1.02
    assert not _stopping.adaptive_done(stats, 100, 4, 0.005, True, 1.01)
