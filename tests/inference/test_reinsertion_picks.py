"""The reinsertions' weighted choice of object (``_mcmc_kernels.pick_weights``)."""

import numpy as np
import pytest
from numba import njit

from prsr._synthetic import hard_container_matrix, regime_matrix
from prsr.inference import _mcmc_kernels as K
from prsr.inference.exact import exact_posterior
from prsr.mcmc import sample_posterior


def test_pick_weights_favour_the_objects_with_many_uncertain_pairs():
    P = np.full((4, 4), 0.01)
    P[0, 1], P[1, 0], P[0, 2] = 0.9, 0.3, 0.6  # d = 3, 2, 1, 0
    w = K.pick_weights(P)
    expected = (1.0 + np.array([3, 2, 1, 0])) ** K.PICK_POWER
    np.testing.assert_allclose(w, np.maximum(expected / expected.max(), K.PICK_FLOOR))
    assert w[0] == 1.0 and w[3] == K.PICK_FLOOR == 0.1  # 1 / 64, raised to the floor
    P[0, 0] = 0.9  # the diagonal is not a pair
    np.testing.assert_array_equal(K.pick_weights(P), w)


@njit
def _draws(state, pick, size):
    out = np.empty(size, dtype=np.int64)
    for k in range(size):
        out[k] = K._draw_object(state, pick.size, pick)
    return out


@njit
def _uniform_draws(state, n, size):
    out = np.empty(size, dtype=np.int64)
    for k in range(size):
        out[k] = K._below(state, n)
    return out


def test_weights_of_one_draw_as_the_uniform_pick_did():
    # every weight 1: no extra random number, the same objects as the uniform draw
    draws = _draws(np.array([5, 7, 11, 13], dtype=np.uint64), np.ones(6), 2000)
    uniform = _uniform_draws(np.array([5, 7, 11, 13], dtype=np.uint64), 6, 2000)
    np.testing.assert_array_equal(draws, uniform)
    other = _draws(np.array([5, 7, 11, 13], dtype=np.uint64), np.full(6, 0.999), 2000)
    assert not np.array_equal(other, uniform)  # a weight below 1 does draw more


def test_draws_follow_the_pick_weights():
    pick = np.array([1.0, 0.5, 0.1, 1.0, 0.0001])
    draws = _draws(np.array([5, 7, 11, 13], dtype=np.uint64), pick, 40_000)
    share = np.bincount(draws, minlength=5) / draws.size
    expected = pick / pick.sum()
    assert np.all(np.abs(share - expected) < 5 * np.sqrt(expected * (1 - expected) / draws.size))


@pytest.mark.parametrize("P", [np.full((12, 12), 0.5), regime_matrix("dense", 9, 0)])
def test_equal_pairs_give_every_object_weight_one(P, monkeypatch):
    # Every object with as many uncertain pairs: every weight is 1, so the kernel draws no
    # extra random number (test_weights_of_one_draw_as_the_uniform_pick_did) and the chains
    # are those of uniform picks.  The sampler does read the weights: weights just below 1
    # (one more draw per pick) give other chains (their moves' acceptance rates differ; the
    # dense P's marginals are all 0 or 1 either way).
    assert np.all(K.pick_weights(P) == 1.0)
    base = sample_posterior(P, num_samples=300, random_state=3)
    monkeypatch.setattr(K, "pick_weights", lambda P: np.full(P.shape[0], 0.999))
    other = sample_posterior(P, num_samples=300, random_state=3)
    assert base.diagnostics["acceptance"] != other.diagnostics["acceptance"]


def test_skewed_picks_match_exact_marginals():
    # Two objects with every relation uncertain (12 pairs each), five with only their
    # pairs with those two (4 each): weights 1 against (5 / 13) ** 3 = 0.057, raised to
    # the floor 0.1, so the sampler reinserts each of the five 10x less often.
    rng = np.random.default_rng(5)
    P = rng.uniform(0.001, 0.03, (7, 7))
    P[:2, :] = rng.uniform(0.2, 0.95, (2, 7))
    P[:, :2] = rng.uniform(0.2, 0.95, (7, 2))
    np.fill_diagonal(P, 0.0)
    w = K.pick_weights(P)
    np.testing.assert_allclose(w, [1, 1] + [K.PICK_FLOOR] * 5)
    post = sample_posterior(P, random_state=1)
    exact = exact_posterior(P).marginals
    err = np.abs(post.marginals - exact)
    assert err.max() <= 0.02, err.max()
    assert np.all(err <= 5 * post.diagnostics["mcse"] + 1e-3)
    assert post.diagnostics["max_rhat"] <= 1.01


def test_hard_container_weights_are_not_uniform():
    # the case the weights are for (issue 14's hard 40-box P): 2 to 10 uncertain pairs
    w = K.pick_weights(hard_container_matrix(40, 120, random_state=2))
    assert w.max() == 1.0 and w.min() == K.PICK_FLOOR and len(np.unique(w)) > 4
