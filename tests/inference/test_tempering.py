"""Parallel tempering (issue 14): the tempered chains against exact inference, the cold
chain of before, reproducibility and the argument's checks."""

from __future__ import annotations

import warnings

import numba
import numpy as np
import pytest
from test_mcmc import _check_against_exact, _exact

from prsr._synthetic import frustrated_matrix, regime_matrix, stacked_scene_matrix
from prsr.exceptions import ConvergenceWarning, InvalidInputError
from prsr.inference import _mcmc_kernels as K
from prsr.inference import _starts, _stopping, _tempering
from prsr.inference._tempering import (
    DEFAULT_BETA_MIN,
    check_tempering,
    rung_models,
    switch_on,
)
from prsr.inference.mcmc import _run, sample_posterior, sample_worlds, world_model_of
from prsr.inference.model import is_consistent
from prsr.inference.options import SamplerOptions

LADDERS = [2, (1.0, 0.6, 0.3)]


# ------------------------------------------------------------------ the ladder


def test_an_int_is_a_geometric_ladder_down_to_beta_min():
    betas = check_tempering(4)
    assert betas[0] == 1.0 and betas[-1] == pytest.approx(DEFAULT_BETA_MIN)
    np.testing.assert_allclose(betas[1:] / betas[:-1], DEFAULT_BETA_MIN ** (1 / 3))
    assert check_tempering(None) is None
    np.testing.assert_array_equal(check_tempering(1), [1.0])
    np.testing.assert_array_equal(check_tempering([1, 0.5]), [1.0, 0.5])


def test_rungs_scale_the_log_odds_and_keep_hard_evidence_hard():
    P = regime_matrix("hard", 6, 3)
    model = world_model_of(P)
    betas = np.array([1.0, 0.5, 0.2])
    p_on, p_off, log_odds, energy_lo = rung_models(model, betas)
    np.testing.assert_array_equal(p_on[0], model.p_on)
    np.testing.assert_array_equal(log_odds[0], model.log_odds)
    off = ~np.eye(6, dtype=bool)
    soft = off & (P > 0) & (P < 1)
    for r, beta in enumerate(betas):
        expected = 1.0 / (1.0 + np.exp(-beta * np.log(P[soft] / (1 - P[soft]))))
        np.testing.assert_allclose(p_on[r][soft], expected, rtol=1e-12)
        np.testing.assert_allclose(p_on[r] + p_off[r], np.where(off, 1.0, p_on[r] + p_off[r]))
        assert np.all(p_on[r][off & (P == 1)] == 1.0) and np.all(p_off[r][off & (P == 1)] == 0)
        assert np.all(p_on[r][off & (P == 0)] == 0.0) and np.all(p_off[r][off & (P == 0)] == 1)
    assert np.all(np.isfinite(energy_lo)) and np.all(energy_lo[~soft] == 0)


# ------------------------------------------------------------------ tempering off / one rung


def test_tempering_off_and_a_single_rung_are_the_chains_of_before_bit_for_bit():
    # one rung runs the tempered kernel with no swap: the same random draws, the same
    # moves in the same order as advance_chain, hence the same chains
    P = regime_matrix("uniform", 6, 4)
    base = sample_posterior(P, random_state=11)
    for tempering in (None, 1, [1.0]):
        post = sample_posterior(P, random_state=11, tempering=tempering)
        np.testing.assert_array_equal(post.marginals, base.marginals)
        np.testing.assert_array_equal(post.diagnostics["rhat"], base.diagnostics["rhat"])
        assert post.diagnostics["rounds"] == base.diagnostics["rounds"]
        assert post.diagnostics["acceptance"] == base.diagnostics["acceptance"]
    assert base.diagnostics["tempering"] is None and base.diagnostics["swap_acceptance"] == ()
    w0 = sample_worlds(P, num_samples=200, random_state=2)
    w1 = sample_worlds(P, num_samples=200, random_state=2, tempering=1)
    np.testing.assert_array_equal(w0, w1)
    tempered = sample_worlds(P, num_samples=200, random_state=2, tempering=2)
    assert not np.array_equal(w0, tempered)


# ------------------------------------------------------------------ against exact marginals


@pytest.mark.parametrize("tempering", LADDERS)
@pytest.mark.parametrize("case", ["stacked", "uniform", "hard", "confident"])
def test_tempered_marginals_match_exact(case, tempering):
    if case == "stacked":
        P = stacked_scene_matrix(7, 1)[0]
    else:
        P = regime_matrix(case, 6, 200)
    post = sample_posterior(P, random_state=5, tempering=tempering)
    _check_against_exact(P, post, _exact(P) if P.shape[0] <= 6 else _exact_big(P))
    rates = post.diagnostics["swap_acceptance"]
    assert len(rates) == len(check_tempering(tempering)) - 1
    assert all(0.0 < r <= 1.0 for r in rates)


def _exact_big(P):
    from prsr.inference.exact import exact_posterior

    return exact_posterior(P).marginals


@pytest.mark.parametrize("eps", [0.01, 0.1])
@pytest.mark.parametrize("n", [6, 7])
def test_tempered_frustrated_posteriors_match_exact(n, eps):
    P = frustrated_matrix(n, eps)
    exact = _exact(P) if n <= 6 else _exact_big(P)
    for seed in range(3):
        post = sample_posterior(P, random_state=seed, tempering=3)  # any warning fails
        _check_against_exact(P, post, exact)


def test_tempering_alone_crosses_the_frustrated_modes():
    # Without the module reversal, and with every chain started from the empty world, the
    # cold chains settle in one of the two frustrated modes and agree (marginal 0.99 for
    # 0.495, R-hat below 1.01); only the mode check sees it.  Between the modes lie worlds about
    # ((1 - eps) / eps)^3 less likely; the rung at beta 0.3 pays about a third of those
    # nats, and the exchanges carry its crossings down to the cold rung.
    P = frustrated_matrix(6, 0.01)
    exact = _exact(P)
    options = dict(kernel="gibbs+split-merge+class+node", init="empty", random_state=1)
    with pytest.warns(ConvergenceWarning, match="missed a mode"):
        cold = sample_posterior(P, **options)
    assert cold.diagnostics["max_rhat"] <= 1.01
    assert np.abs(cold.marginals - exact).max() > 0.4  # the failure tempering removes
    hot = sample_posterior(P, tempering=(1.0, 0.6, 0.3), **options)
    _check_against_exact(P, hot, exact)


def test_every_tempered_world_respects_hard_evidence():
    P = regime_matrix("hard", 7, 9)
    worlds = sample_worlds(P, num_samples=300, random_state=3, tempering=(1.0, 0.5, 0.2))
    flat = worlds.reshape(-1, 7, 7)
    assert np.all(flat[:, P == 1]) and not np.any(flat[:, (P == 0) & ~np.eye(7, dtype=bool)])
    for W in flat[::50]:
        assert np.array_equal(W, W | (W.astype(int) @ W.astype(int) > 0) & ~np.eye(7, dtype=bool))


# ------------------------------------------------------------------ tempering="auto"


@pytest.mark.parametrize("regime", ["sparse", "uniform"])
def test_auto_leaves_runs_whose_first_round_has_r_hat_below_the_threshold_alone(regime):
    # uniform: three rounds, for the MCSE target, not for R-hat
    P = regime_matrix(regime, 6, 1)
    base = sample_posterior(P, random_state=11)
    auto = sample_posterior(P, random_state=11, tempering="auto")
    np.testing.assert_array_equal(auto.marginals, base.marginals)
    assert auto.diagnostics["rounds"] == base.diagnostics["rounds"]
    assert auto.diagnostics["tempering"] is None


def test_auto_tempers_chains_that_disagree_after_the_first_round(monkeypatch):
    # Without the module reversal, the spread starts put the chains in both frustrated
    # modes and they do not cross: R-hat is large after the first round, the rule
    # switches the ladder on (here one down to 0.3: AUTO_LADDER was chosen for the hard
    # 40-box P, and the reversal move is what crosses these modes by default), and the
    # tempered run matches exact inference.
    monkeypatch.setattr(_tempering, "AUTO_LADDER", (1.0, 0.6, 0.3))
    P = frustrated_matrix(6, 0.01)
    options = dict(kernel="gibbs+split-merge+class+node", random_state=2)
    with pytest.warns(ConvergenceWarning, match="R-hat"):
        cold = sample_posterior(P, max_sweeps=8500, **options)  # one round only
    assert cold.diagnostics["max_rhat"] > 1.1
    post = sample_posterior(P, tempering="auto", **options)
    assert post.diagnostics["tempering"] == (1.0, 0.6, 0.3)
    _check_against_exact(P, post, _exact(P))


def test_auto_rule_needs_a_poor_r_hat_room_and_something_to_temper():
    model = world_model_of(regime_matrix("uniform", 5, 0))
    assert switch_on(model, np.array([1.0, 1.021]), True)
    assert not switch_on(model, np.array([1.0, 1.02]), True)  # AUTO_RHAT
    assert not switch_on(model, np.array([1.0, 1.03]), False)
    assert switch_on(model, np.array([1.0, 1.011]), True, threshold=1.01)
    flat = np.full((5, 5), 0.5)
    hard = np.where(np.eye(5, dtype=bool), 0.0, np.triu(np.ones((5, 5)), 1))
    for P in (flat, hard):  # every log-odds 0, or every one infinite
        assert not switch_on(world_model_of(P), np.array([2.0]), True)


# ------------------------------------------------------------------ counters, seeds


def test_counters_are_those_of_rung_0_and_swaps_are_counted_per_pair():
    P = regime_matrix("uniform", 6, 1)
    kwargs = dict(num_samples=400, num_warmup=100, num_chains=2, thin=1, target_mcse=0.005,
                  max_sweeps=None, random_state=0, init="spread", kernel="full",
                  progress=False)  # fmt: skip
    run = _run(P, tempering=4, **kwargs)
    sweeps = 500
    moves = 2  # ceil(6 / 4)
    # one rung's proposals: round 0 of a sweep re-places the object among all, round 1
    # among its near objects (K.LOCAL_EVERY > 2)
    assert np.all(run.counts[:, K.NODE_TRIED] == sweeps)
    assert np.all(run.counts[:, K.LOCAL_TRIED] == sweeps * (moves - 1))
    swaps = run.rungs.swaps
    assert swaps.shape == (2, 3, 2)
    # even sweeps try pairs (0, 1), (2, 3); odd sweeps (1, 2)
    np.testing.assert_array_equal(swaps[:, :, 0], [[250, 250, 250], [250, 250, 250]])
    assert np.all(swaps[:, :, 1] <= swaps[:, :, 0]) and np.all(swaps[:, :, 1] > 0)
    two = _run(P, tempering=2, **kwargs)
    np.testing.assert_array_equal(two.rungs.swaps[:, 0, 0], [sweeps, sweeps])


def test_same_seed_same_tempered_result_whatever_the_thread_count():
    P = regime_matrix("sparse", 8, 0)
    a = sample_posterior(P, num_samples=500, thin=2, random_state=42, tempering=3)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        b = sample_posterior(P, num_samples=500, thin=2, random_state=42, tempering=3)
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(a.marginals, b.marginals)
    assert a.diagnostics["swap_acceptance"] == b.diagnostics["swap_acceptance"]
    c = sample_posterior(P, num_samples=500, thin=2, random_state=43, tempering=3)
    assert not np.array_equal(a.marginals, c.marginals)


def test_decide_and_sampler_options_take_tempering():
    from prsr.decision import decide

    P = regime_matrix("uniform", 6, 2)
    d = decide(P, method="mcmc", random_state=0, num_samples=500, thin=1, tempering=2)
    assert d.diagnostics["tempering"] == (1.0, 0.5)
    assert SamplerOptions(tempering=3).keywords()["tempering"] == 3


# ------------------------------------------------------------------ bad arguments


@pytest.mark.parametrize(
    ("tempering", "match"),
    [
        (0, r"tempering as an int is the number of rungs.*>= 1; got 0\. Use"),
        (-2, "got -2"),
        (True, "tempering must be None, 'auto', an int >= 1"),
        ([0.5, 0.3], r"starting at 1; got \[0\.5, 0\.3\]\. Use e\.g\. tempering="),
        ([1.0, 1.0], "strictly decreasing"),
        ([1.0, 0.5, 0.0], "in \\(0, 1\\]"),
        ([1.0, -0.5], "strictly decreasing"),
        ([1.0, float("nan")], "strictly decreasing"),
        ([], "strictly decreasing"),
        ([[1.0, 0.5]], "strictly decreasing"),
        ("hot", "got 'hot'"),
        (2.5, "got 2.5"),
        (10**30, r"at most 64 \(each rung costs a run of its own\); got 10{30}"),
        (list(np.linspace(1.0, 0.1, 65)), "sequence of at most 64 betas"),
    ],
)
def test_bad_tempering(tempering, match):
    with pytest.raises(InvalidInputError, match=match):
        sample_posterior(regime_matrix("uniform", 4, 0), tempering=tempering)


def test_a_ladder_whose_rungs_never_exchange_warns_and_a_connected_one_does_not():
    """Issue 14 item 3: what the flatter rungs see must reach the cold chain."""
    P = np.full((10, 10), 0.001)  # the cold chain sits at the empty world
    np.fill_diagonal(P, 0.0)
    with pytest.warns(ConvergenceWarning, match="the tempered rungs never exchanged: no swap "
                      "between beta 1 and 0.001"):  # fmt: skip
        far = sample_posterior(P, random_state=0, tempering=(1.0, 0.001), num_samples=200)
    assert far.diagnostics["swap_acceptance"] == (0.0,)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        near = sample_posterior(P, random_state=0, tempering=(1.0, 0.9), num_samples=200)
    assert near.diagnostics["swap_acceptance"][0] > 0.5


def test_hot_rungs_worlds_are_recorded_at_the_kept_draws_through_the_rounds(monkeypatch):
    # The mode check reads the hot rungs' worlds at the kept draws.  An adaptive run keeps
    # every other draw at each doubling; the hot draws must follow (no unwritten slot:
    # every world of this P holds its certain edges), and the last one is the rung's world.
    # 16 draws keep the rounds short; the stop for R-hat within their noise would end the
    # run before the rounds this test follows.
    monkeypatch.setattr(_stopping, "too_few_draws", lambda *args: False)
    P = regime_matrix("hard", 7, 9)
    kwargs = dict(num_samples=16, num_warmup=50, num_chains=3, thin=None, target_mcse=0.005,
                  max_sweeps=None, random_state=2, init="spread", kernel="full",
                  progress=False)  # fmt: skip
    run = _run(P, tempering=(1.0, 0.6, 0.3), **kwargs)
    assert run.rounds >= 3 and run.thin >= 4
    hot = run.rungs.hot
    assert hot.shape == (3, 2, 16, 7)
    worlds = K.worlds_from_masks(hot.reshape(-1, 7), 7)
    assert np.all(worlds[:, P == 1]) and not np.any(worlds[:, (P == 0) & ~np.eye(7, dtype=bool)])
    assert all(is_consistent(W) for W in worlds)
    np.testing.assert_array_equal(hot[:, :, -1], run.rungs.succ)
    np.testing.assert_array_equal(run.rungs.filled, [16, 16, 16])


def test_mass_the_hot_rungs_hold_and_the_cold_chain_misses_warns(monkeypatch):
    """Issue 14 item 3: the tempered chains see mass the cold chain never visits."""
    # Without the module reversal, every chain started in one frustrated mode, and the box
    # orders' local modes taken out of the mode check, only the hot rung (beta 0.1) reaches
    # the other mode: its swaps are accepted (0.05 %), but in 1100 sweeps none carries the
    # other mode down.  R-hat passes and the marginal is 0.99 for 0.495.
    monkeypatch.setattr(_starts, "_references", lambda model, worlds, rng: _starts._masks(worlds))
    P = frustrated_matrix(6, 0.01)
    A = np.zeros((6, 6), dtype=bool)
    A[:3, 3:] = True
    options = dict(kernel="gibbs+split-merge+class+node", init=A, tempering=(1.0, 0.1),
                   num_samples=1000, thin=1, num_warmup=100)  # fmt: skip
    with pytest.warns(ConvergenceWarning, match="the tempered rungs found mass the cold chain "
                      "missed") as caught:  # fmt: skip
        post = sample_posterior(P, random_state=3, **options)
    assert len(caught) == 1  # neither R-hat nor the (emptied) box-order check saw it
    d = post.diagnostics
    assert d["max_rhat"] <= 1.01 and 0 < d["swap_acceptance"][0] < 0.01
    assert abs(post.marginals[0, 3] - 0.495) > 0.4
    check = d["mode_check"]
    assert check["missed"] == 0 and check["hot_missed"] >= 1
    assert check["hot_observed"] * 20 <= check["hot_expected"]
    # The adaptive run with 1000 draws stops as early (R-hat passes): the check alone warns.
    with pytest.warns(ConvergenceWarning, match="the tempered rungs found mass"):
        short = sample_posterior(P, random_state=3, **{**options, "thin": None, "num_warmup": 500})
    assert short.diagnostics["num_sweeps"] == 1500
    # With the default draws the run goes on until the exchanges bring the mode down.
    options = {k: options[k] for k in ("kernel", "init", "tempering")}
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        long = sample_posterior(P, random_state=3, **options)
    assert long.diagnostics["mode_check"]["hot_missed"] == 0
    assert abs(long.marginals[0, 3] - 0.495) < 0.05
