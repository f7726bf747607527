"""Stopping an adaptive run once its decision is settled (``settle=``): it stops only
where the best object is many standard errors ahead, and then picks the box that exact
inference and the full-length run pick."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from prsr._synthetic import regime_matrix, stacked_scene_matrix
from prsr.exceptions import ConvergenceWarning, InvalidInputError
from prsr.inference import SamplerOptions
from prsr.inference._settle import settled_margin
from prsr.inference.exact import exact_posterior
from prsr.inference.mcmc import _run, sample_posterior


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return fn(*args, **kwargs)


@pytest.mark.parametrize("regime", ["uniform", "sparse", "confident"])
def test_a_settled_run_chooses_the_exact_best_box(regime):
    settled = 0
    for k in range(4):
        P = regime_matrix(regime, 7, 40 + k)
        exact = exact_posterior(P)
        best = exact.best_two[0]
        post = _quiet(sample_posterior, P, random_state=k, settle=5.0)
        if post.diagnostics["settled"]:
            settled += 1
            assert post.best_two[0] == best, (regime, k, exact.expected_costs)
            # Stopped early, so the other edges may be coarse, never wrong by much.
            assert np.abs(post.marginals - exact.marginals).max() < 0.05
    assert settled >= 1  # the rule is exercised, not only skipped


def test_a_true_tie_never_settles():
    # Objects 0 and 1 are exchangeable (same rows and columns of P, up to the swap),
    # so their expected costs are equal: the margin is noise, never 5 MCSEs wide.
    rng = np.random.default_rng(5)
    n = 8
    P = rng.uniform(0.05, 0.4, (n, n))
    P[1, :], P[:, 1] = P[0, :], P[:, 0]
    P[0, 1] = P[1, 0] = 0.2
    np.fill_diagonal(P, 0.0)
    for seed in range(5):
        post = _quiet(sample_posterior, P, random_state=seed, settle=5.0)
        assert not post.diagnostics["settled"], seed
        plain = _quiet(sample_posterior, P, random_state=seed)
        np.testing.assert_array_equal(post.marginals, plain.marginals)  # same run


_RUN = dict(
    num_samples=None,
    num_warmup=500,
    num_chains=4,
    thin=None,
    target_mcse=0.005,
    max_sweeps=None,
    init="spread",
    kernel="full",
    progress=False,
)


def test_a_container_wall_settles_in_fewer_rounds_on_the_same_box():
    # 26 boxes, as a detected set of a 35-box container: the default run needs a
    # second round for MCSE 0.005 on every edge; the best box is settled after one in
    # most runs (seeds 0-3: three of four, as with the kernel before the local
    # reinsertions, whose odd one out was another seed), never later, on the same box.
    P, _ = stacked_scene_matrix(26, 1)
    settled, seeds = [], []
    for seed in range(4):
        plain = _quiet(sample_posterior, P, random_state=seed)
        fast = _quiet(sample_posterior, P, random_state=seed, settle=5.0)
        assert fast.diagnostics["rounds"] <= plain.diagnostics["rounds"]
        assert fast.best_two[0] == plain.best_two[0]
        assert fast.diagnostics["max_rhat"] <= 1.01
        if fast.diagnostics["settled"]:
            assert fast.diagnostics["rounds"] < plain.diagnostics["rounds"]
            settled.append(fast)
            seeds.append(seed)
    assert len(settled) >= 3
    run = _quiet(_run, P, random_state=seeds[0], settle=5.0, **_RUN)
    margin, mcse, ess = settled_margin(run.codes, run.model.p_on)
    assert run.settled and ess >= 400 and margin >= 5 * mcse
    # The margin is the one of the expected costs the decision reads.
    assert margin == pytest.approx(settled[0].margin, rel=1e-9)


def test_settle_off_is_the_default_run_bit_for_bit():
    P, _ = stacked_scene_matrix(20, 1)
    a = _quiet(sample_posterior, P, random_state=3)
    b = _quiet(sample_posterior, P, random_state=3, settle=None)
    np.testing.assert_array_equal(a.marginals, b.marginals)
    assert b.diagnostics["settled"] is False
    assert SamplerOptions().settle is None


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), True, "5"])
def test_bad_settle_is_refused(bad):
    with pytest.raises(InvalidInputError, match="settle must be None or a positive"):
        sample_posterior(np.full((3, 3), 0.3), settle=bad)
