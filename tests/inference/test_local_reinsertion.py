"""Local single-object reinsertions (``MOVE_LOCAL``): object x re-places only the objects
of ``near[x]`` and keeps its relation to the others.  Checked against brute force at
n = 4: the move keeps the exact posterior (whatever the near sets), it changes only
x's edges with near objects, and where everything is near the chains are the plain
kernel's, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from _brute import inserted_worlds
from scipy import stats

from prsr.inference import _mcmc_kernels as K
from prsr.inference._starts import world_model_of
from prsr.inference.exact import exact_posterior
from prsr.inference.mcmc import sample_posterior


def _world_weights(model, worlds):
    W = worlds.astype(bool)
    off = ~np.eye(model.n, dtype=bool)
    with np.errstate(divide="ignore"):
        log_on, log_off = np.log(model.p_on), np.log(model.p_off)
    terms = np.where(W, log_on, log_off)[:, off].sum(axis=1)
    w = np.exp(terms - terms.max())
    return w / w.sum()


def _sparse_P(n, seed):
    """Most pairs unlikely, a few likely or doubtful: near sets are proper subsets."""
    rng = np.random.default_rng(seed)
    P = rng.uniform(0.005, 0.04, (n, n))
    chosen = rng.choice(np.flatnonzero(~np.eye(n, dtype=bool)), size=n, replace=False)
    P.flat[chosen] = rng.uniform(0.3, 0.95, n)
    np.fill_diagonal(P, 0.0)
    return P


def _one_move_from_the_posterior(P, near, draws, seed):
    """Worlds drawn from the exact posterior, each after one local node reinsertion:
    (index of each world after the move, index before, worlds, their probabilities)."""
    n = P.shape[0]
    model = world_model_of(P)
    worlds = inserted_worlds(n)
    prob = _world_weights(model, worlds)
    masks = [K.masks_from_world(W) for W in worlds]
    index = {masks[k][0].tobytes(): k for k in range(len(worlds))}
    rng = np.random.default_rng(seed)
    start = rng.choice(len(worlds), size=draws, p=prob)
    state = rng.integers(1, 2**63, size=4, dtype=np.uint64)
    counts = np.zeros(K.NUM_COUNTERS, dtype=np.int64)
    order, members = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    full, pick = np.uint64((1 << n) - 1), K.pick_weights(model.P)
    after = np.empty(draws, dtype=np.int64)
    for d, k in enumerate(start):
        succ, pred = masks[k][0].copy(), masks[k][1].copy()
        K.reinsert(succ, pred, model.p_on, model.p_off, n, full, state, counts, order, members,
                   K._NODE, np.empty(2 * n), pick, near, np.bool_(True))  # fmt: skip
        after[d] = index[succ.tobytes()]
    return after, start, worlds, prob


def _chi_square_p(observed_idx, prob):
    counts = np.bincount(observed_idx, minlength=prob.size)
    expected = prob * observed_idx.size
    big = expected >= 5
    obs = np.append(counts[big], counts[~big].sum())
    exp = np.append(expected[big], expected[~big].sum())
    keep = exp > 0
    return stats.chisquare(obs[keep], exp[keep]).pvalue


@pytest.mark.parametrize(
    ("p_kind", "near_kind"), [("sparse", "near_masks"), ("sparse", "random"), ("even", "random")]
)
def test_a_local_reinsertion_keeps_the_exact_posterior(p_kind, near_kind):
    # Stationarity itself, without any irreducibility: worlds drawn from the exact
    # posterior (n = 4, 355 worlds) stay distributed so after one move.  "even": P in
    # [0.2, 0.8], worlds with many edges, most of them kept by a local move.
    n = 4
    if p_kind == "sparse":
        P = _sparse_P(n, 3)
    else:
        P = np.random.default_rng(3).uniform(0.2, 0.8, (n, n))
        np.fill_diagonal(P, 0.0)
    if near_kind == "near_masks":
        near = K.near_masks(P)
        full = (1 << n) - 1
        assert any(int(m) != full & ~(1 << k) for k, m in enumerate(near))  # proper subsets
    else:
        near = np.random.default_rng(5).integers(0, 1 << n, size=n).astype(np.uint64)
    after, start, _, prob = _one_move_from_the_posterior(P, near, 40_000, 0)
    assert (after != start).mean() > 0.05  # the move does move
    assert _chi_square_p(after, prob) > 1e-3


def test_the_chi_square_check_sees_a_wrong_distribution():
    # The same check on draws from the prior-free (uniform) distribution fails: it has
    # the power to see a move that does not keep the posterior.
    n = 4
    P = _sparse_P(n, 3)
    _, _, worlds, prob = _one_move_from_the_posterior(P, np.zeros(n, np.uint64), 10, 0)
    uniform = np.random.default_rng(1).integers(0, len(worlds), size=40_000)
    assert _chi_square_p(uniform, prob) < 1e-6


def test_a_local_reinsertion_changes_only_edges_with_near_objects():
    n = 4
    P = _sparse_P(n, 7)
    near = np.random.default_rng(2).integers(0, 1 << n, size=n).astype(np.uint64)
    after, start, worlds, _ = _one_move_from_the_posterior(P, near, 5_000, 1)
    moved = 0
    for a, b in zip(start, after, strict=True):
        changed = np.argwhere(worlds[a] != worlds[b])
        if not changed.size:
            continue
        moved += 1
        objects = {int(x) for x in range(n) if all(x in pair for pair in changed)}
        assert any(
            all((int(near[x]) >> int(j if i == x else i)) & 1 for i, j in changed) for x in objects
        ), (worlds[a], worlds[b])
    assert moved > 100


def test_near_objects_are_the_likely_pairs_and_two_likely_steps():
    n = 8
    P = np.random.default_rng(4).uniform(0.0, 0.04, (n, n))  # none near by itself
    P[0, 1] = P[1, 2] = P[5, 6] = 0.9  # a likely path 0 -> 1 -> 2, and 5 -> 6 alone
    P[3, 4] = 0.3  # near, but not a likely step
    P[4, 7] = 0.3  # 3 -> 4 -> 7 is no path of likely steps
    np.fill_diagonal(P, 0.0)
    near = [{k for k in range(n) if int(m) >> k & 1} for m in K.near_masks(P)]
    assert near == [{1, 2}, {0, 2}, {0, 1}, {4}, {3, 7}, {6}, {5}, {4}]


def test_where_every_pair_is_near_the_chains_are_the_plain_kernels():
    # n = 6 at all-0.5: near is everyone, so the local rounds re-place x among all
    # objects with the same random draws as the kernel without them.
    P = np.full((6, 6), 0.5)
    np.fill_diagonal(P, 0.0)
    assert all(int(m) == 63 & ~(1 << k) for k, m in enumerate(K.near_masks(P)))
    options = dict(num_samples=300, thin=2, random_state=3)
    local = sample_posterior(P, kernel="gibbs+split-merge+class+node+reverse+local", **options)
    plain = sample_posterior(P, kernel="gibbs+split-merge+class+node+reverse", **options)
    np.testing.assert_array_equal(local.marginals, plain.marginals)


def test_the_sampler_with_local_reinsertions_matches_exact_inference():
    # n = 6 on a sparse P whose near sets are proper subsets; node reinsertions only
    # (every sweep's round 0 among all objects, the other round local).
    P = _sparse_P(6, 11)
    near = K.near_masks(P)
    assert sum(bin(int(m)).count("1") for m in near) < 6 * 5
    post = sample_posterior(P, kernel="gibbs+node+local", num_samples=8000, thin=2,
                            random_state=2)  # fmt: skip
    exact = exact_posterior(P).marginals
    assert np.abs(post.marginals - exact).max() < 0.02


def test_local_and_full_reinsertions_are_counted_apart():
    n = 6
    P = _sparse_P(n, 1)
    model = world_model_of(P)
    full, pick, near = np.uint64((1 << n) - 1), K.pick_weights(model.P), K.near_masks(P)
    order, members = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    state = np.random.default_rng(0).integers(1, 2**63, size=4, dtype=np.uint64)
    succ, pred = (m.copy() for m in K.masks_from_world(np.zeros((n, n), dtype=bool)))
    counts = np.zeros(K.NUM_COUNTERS, dtype=np.int64)
    for local, tries in ((True, 30), (False, 20)):
        for _ in range(tries):
            K.reinsert(succ, pred, model.p_on, model.p_off, n, full, state, counts, order,
                       members, K._NODE, np.empty(2 * n), pick, near, np.bool_(local))  # fmt: skip
    assert counts[K.LOCAL_TRIED] == 30 and counts[K.NODE_TRIED] == 20
    assert 0 < counts[K.LOCAL_ACCEPTED] <= 30 and 0 < counts[K.NODE_ACCEPTED] <= 20
    assert counts[K.LOCAL_MOVED] <= counts[K.LOCAL_ACCEPTED]
    # the sampler reports both rates; both kinds run in the default kernel
    rates = sample_posterior(P, num_samples=200, random_state=0).diagnostics["acceptance"]
    assert 0 < rates["local_reinsert"] <= 1 and 0 < rates["node_reinsert"] <= 1
    assert 0 <= rates["local_reinsert_moved"] <= rates["local_reinsert"]
