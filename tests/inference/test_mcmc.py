"""The constrained sampler against brute force: moves, irreducibility, marginals, errors."""

from __future__ import annotations

import warnings

import numba
import numpy as np
import pytest
from _brute import (
    brute_marginals,
    brute_mass,
    decode,
    encode,
    inserted_worlds,
    is_transitive,
    move_graph,
    reachable_from,
    reversed_inside,
    smallest_module,
    support_codes,
)
from scipy.sparse.csgraph import connected_components

from prsr._synthetic import (
    REGIMES,
    frustrated_matrix,
    hard_container_matrix,
    regime_matrix,
    stacked_scene_matrix,
)
from prsr.exceptions import (
    ConvergenceWarning,
    InconsistentEvidenceError,
    InvalidInputError,
    TooLargeError,
)
from prsr.inference import _mcmc_kernels as K
from prsr.inference.exact import exact_posterior
from prsr.inference.mcmc import (
    rejection_posterior,
    sample_posterior,
    sample_worlds,
    spread_starts,
    world_model_of,
)
from prsr.inference.reference import filtered_worlds

ALL_MOVES = {"flip", "merge", "class", "node"}
A000798 = [1, 4, 29, 355, 6942, 209527]


def _exact(P):
    return brute_marginals(P, inserted_worlds(P.shape[0]))


# ------------------------------------------------------------------ reference worlds


@pytest.mark.parametrize("n", range(1, 7))
def test_reference_enumeration_counts_preorders(n):
    assert len(inserted_worlds(n)) == A000798[n - 1]
    assert len(set(encode(inserted_worlds(n)))) == A000798[n - 1]


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_reference_enumeration_matches_filtering_all_assignments(n):
    # two independent constructions: insertion (tests/_brute) and the paper's filter of all
    # 2^(n(n-1)) assignments (prsr.inference.reference, the one filter)
    assert set(encode(inserted_worlds(n))) == set(encode(filtered_worlds(n)))


# ------------------------------------------------------------------ irreducibility


def _components(n, codes, moves):
    graph = move_graph(n, codes, moves)
    count, _ = connected_components(graph, directed=True, connection="strong")
    return graph, count


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_full_move_set_is_irreducible_on_all_worlds(n):
    codes = encode(inserted_worlds(n))
    graph, count = _components(n, codes, ALL_MOVES)
    empty = int(np.flatnonzero(codes == 0)[0])
    assert len(reachable_from(graph, empty)) == len(codes)
    assert count == 1  # and the empty world is reachable from every world


@pytest.mark.parametrize("n", [3, 4, 5])
def test_split_merge_and_reinsertions_alone_are_irreducible(n):
    # The moves of the proof in docs/sampler.md: no single-edge flips needed.
    _, count = _components(n, encode(inserted_worlds(n)), {"merge", "class", "node"})
    assert count == 1


def test_single_edge_moves_miss_thirteen_worlds_at_n4():
    codes = encode(inserted_worlds(4))
    graph, _ = _components(4, codes, {"flip"})
    empty = int(np.flatnonzero(codes == 0)[0])
    assert len(codes) - len(reachable_from(graph, empty)) == 13
    unreached = set(range(len(codes))) - set(reachable_from(graph, empty).tolist())
    for idx in unreached:  # exactly the worlds with a class of three or more objects
        W = decode(int(codes[idx]), 4)
        assert max((W[x] & W[:, x]).sum() + 1 for x in range(4)) >= 3


def _pinned_class_example():
    # Objects 0 and 1 certainly support each other, 2 certainly supports neither:
    # "0, 1 below 2" and "0, 1 unrelated to 2" differ by a block that no flip or
    # split/merge can move, only the class reinsertion.
    P = np.full((3, 3), 0.5)
    P[0, 1] = P[1, 0] = 1.0
    P[2, 0] = P[2, 1] = 0.0
    np.fill_diagonal(P, 0)
    return P


def test_hard_evidence_needs_the_class_reinsertion():
    P = _pinned_class_example()
    codes = support_codes(P, inserted_worlds(3))
    assert len(codes) == 2
    assert _components(3, codes, {"flip", "merge"})[1] == 2
    assert _components(3, codes, {"flip", "merge", "class"})[1] == 1
    assert _components(3, codes, ALL_MOVES)[1] == 1


@pytest.mark.parametrize("n", [3, 4, 5])
@pytest.mark.parametrize("seed", range(6))
def test_irreducible_on_supports_restricted_by_hard_evidence(n, seed):
    P = regime_matrix("hard", n, seed)
    codes = support_codes(P, inserted_worlds(n))
    assert len(codes) >= 1
    assert _components(n, codes, {"merge", "class", "node"})[1] == 1
    assert _components(n, codes, ALL_MOVES)[1] == 1


def test_kernel_moves_stay_inside_their_definitions():
    # Every transition the numba moves make from every world at n = 4 is a move
    # of the brute-force definition, and together they reach every world.
    n = 4
    P = np.full((n, n), 0.5)
    np.fill_diagonal(P, 0)
    model = world_model_of(P)
    codes = encode(inserted_worlds(n))
    index = {int(c): k for k, c in enumerate(codes)}
    allowed = {
        "gibbs": move_graph(n, codes, {"flip"}),
        "split_merge": move_graph(n, codes, {"merge"}),
        "class": move_graph(n, codes, {"class"}),
        "node": move_graph(n, codes, {"node"}),
    }
    seen = {name: set() for name in allowed}
    state = np.array([7, 11, 13, 17], dtype=np.uint64)
    counts = np.zeros(K.NUM_COUNTERS, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    members = np.empty(n, dtype=np.int64)
    full = np.uint64((1 << n) - 1)
    for src, code in enumerate(codes):
        W = decode(int(code), n)
        for name in allowed:
            for _ in range(40):
                succ, pred = K.masks_from_world(W)
                if name == "gibbs":
                    K.gibbs_sweep(succ, pred, model.p_on, n, state, counts)
                elif name == "split_merge":
                    K.split_merge(succ, pred, model.log_odds, n, full, state, counts)
                else:
                    K.reinsert(succ, pred, model.p_on, model.p_off, n, full, state, counts, order,
                               members, name == "class", np.empty(2 * n),
                               K.pick_weights(model.P), K.near_masks(model.P),
                               K._AMONG_ALL)  # fmt: skip
                new = K.worlds_from_masks(succ[None], n)[0]
                assert is_transitive(new)
                dst = index[int(encode(new[None])[0])]
                if dst != src:
                    seen[name].add((src, dst))
    for name, graph in allowed.items():
        for src, dst in seen[name] if name != "gibbs" else []:
            assert graph[src, dst], f"{name} made a move outside its definition"
        assert seen[name], f"{name} never moved"
    from scipy.sparse import coo_matrix

    pairs = np.array(sorted(set().union(*seen.values())))
    observed = coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(codes),) * 2
    )
    assert connected_components(observed, directed=True, connection="strong")[0] == 1


def test_reverse_probability_follows_the_warm_up_acceptance():
    counts = np.zeros((4, K.NUM_COUNTERS), dtype=np.int64)
    assert K.reverse_probability(counts, 0.25) == 1.0  # no evidence: every sweep
    counts[:, K.REVERSE_TRIED] = 250
    assert K.reverse_probability(counts, 0.25) == 0.25  # never accepted
    counts[0, K.REVERSE_ACCEPTED] = 10  # 10 of 1000: the threshold
    assert K.REVERSE_USEFUL == 0.01 and K.reverse_probability(counts, 0.25) == 1.0
    counts[0, K.REVERSE_ACCEPTED] = 9
    assert K.reverse_probability(counts, 0.25) == 0.25
    assert K.REVERSE_PROBABILITY == 1.0  # the default keeps the reversal on every sweep
    assert K.reverse_probability(counts) == 1.0


@pytest.mark.parametrize(
    ("name", "expected"),
    [("stacked", 0.25), ("hard", 0.25), ("frustrated", 1.0)],
)
def test_warm_up_keeps_the_reversal_where_it_is_accepted(name, expected):
    # A stacked wall and the hard 40-box P (almost) never accept a reversal, which costs
    # a tenth of a sweep there; the frustrated posterior, whose modes it swaps, accepts
    # many.
    P = {
        "stacked": lambda: stacked_scene_matrix(40, 0)[0],
        "frustrated": lambda: frustrated_matrix(7, 0.01),
        "hard": lambda: hard_container_matrix(40, random_state=0),
    }[name]()
    model = world_model_of(P)
    n = model.n
    counts = np.zeros((4, K.NUM_COUNTERS), dtype=np.int64)
    for c, start in enumerate(spread_starts(model, 4, np.random.default_rng(0))[0]):
        succ = start.copy()
        pred = K.masks_from_world(K.worlds_from_masks(succ[None], n)[0])[1]
        state = np.array([11, 13, 17, 19 + c], dtype=np.uint64)
        K.advance_chain(succ, pred, model.p_on, model.p_off, model.log_odds, state, counts[c],
                        500, 1, -(-n // 4), K.MOVES_FULL, 1.0, False, 0,
                        np.zeros((0, n, n), np.int8), np.zeros((0, n), np.uint64),
                        None, K.pick_weights(P), K.near_masks(P))  # fmt: skip
    assert K.reverse_probability(counts, 0.25) == expected


def _reversal_targets(W):
    """Brute-force module reversal: {world code: number of ordered pairs (u, v) proposing it}."""
    n = W.shape[0]
    out = {}
    for u in range(n):
        for v in range(n):
            if u != v:
                new = reversed_inside(W, smallest_module(W, u, v))
                code = int(encode(new[None])[0])
                out[code] = out.get(code, 0) + 1
    return out


def test_module_reversal_is_a_symmetric_proposal_and_matches_the_kernel():
    # By the definition (smallest module by enumerating subsets): every reversal is
    # transitive and proposed from W' back to W by as many pairs as from W to W', so
    # the Metropolis ratio pi(W') / pi(W) gives detailed balance.  The numba move
    # makes only those transitions, and accepts a move between equal-weight worlds.
    n = 4
    P = np.full((n, n), 0.5)
    np.fill_diagonal(P, 0)
    model = world_model_of(P)
    codes = encode(inserted_worlds(n))
    targets = {int(c): _reversal_targets(decode(int(c), n)) for c in codes}
    for src, out in targets.items():
        for dst, count in out.items():
            assert dst in targets, "a reversal left the consistent worlds"
            assert targets[dst].get(src, 0) == count
    state = np.array([3, 5, 7, 9], dtype=np.uint64)
    counts = np.zeros(K.NUM_COUNTERS, dtype=np.int64)
    full = np.uint64((1 << n) - 1)
    moved = 0
    for code in codes:
        W = decode(int(code), n)
        for _ in range(30):
            succ, pred = K.masks_from_world(W)
            K.reverse_module(succ, pred, model.log_odds, n, full, state, counts)
            new = int(encode(K.worlds_from_masks(succ[None], n))[0])
            assert new == int(code) or new in targets[int(code)]
            moved += new != int(code)
    assert moved > 0
    assert counts[K.REVERSE_ACCEPTED] == counts[K.REVERSE_CHANGED]  # all weights equal


def test_module_reversal_swaps_the_frustrated_modes_in_one_step():
    P = frustrated_matrix(6, 0.01)
    model = world_model_of(P)
    A = np.zeros((6, 6), dtype=bool)
    A[:3, 3:] = True  # the first group supports the second
    succ, pred = K.masks_from_world(A)
    tried = [0, 0]
    for seed in range(40):
        succ, pred = K.masks_from_world(A)
        state = np.random.default_rng(seed).integers(1, 2**63, 4, dtype=np.uint64)
        K.reverse_module(succ, pred, model.log_odds, 6, np.uint64(63), state,
                         np.zeros(K.NUM_COUNTERS, dtype=np.int64))  # fmt: skip
        W = K.worlds_from_masks(succ[None], 6)[0]
        # Any pair across the groups has the whole set as its smallest module: W -> W^T.
        assert np.array_equal(W, A) or np.array_equal(W, A.T)
        tried[np.array_equal(W, A.T)] += 1
    assert tried[1] >= 10  # 18 of the 36 ordered pairs cross the groups, accepted w.p. 1


# ------------------------------------------------------------------ against exact marginals


def _check_against_exact(P, post, exact):
    n = P.shape[0]
    err = np.abs(post.marginals - exact)
    mcse = post.diagnostics["mcse"]
    # States of total probability ~1e-4 can stay unvisited in a run of ~1e4 effective
    # draws; they move a marginal by at most their mass, which the MCSE (estimated from
    # the visited states, 0 for an edge whose draws never varied) cannot see.  This
    # allowance is 20x below the 0.02 requirement; every larger error must be < 5 MCSE.
    resolution = 1e-3
    assert err.max() <= 0.02, f"max error {err.max():.4f}"
    worst = np.unravel_index(np.argmax(err - 5 * mcse), err.shape)
    assert np.all(err <= 5 * mcse + resolution), (
        f"edge {worst}: error {err[worst]:.5f} > 5 MCSE = {5 * mcse[worst]:.5f}"
    )
    assert post.diagnostics["max_rhat"] <= 1.01
    assert np.all(np.diag(post.marginals) == 0)
    assert np.all((post.marginals >= 0) & (post.marginals <= 1))
    assert np.all((post.expected_costs >= 0) & (post.expected_costs <= n - 1))


@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_defaults_match_exact_marginals(n, regime):
    P = regime_matrix(regime, n, 100 + n)
    post = sample_posterior(P, random_state=n)
    _check_against_exact(P, post, _exact(P))
    assert post.method == "mcmc"
    assert post.num_worlds == 4 * 8000  # the small-n default


@pytest.mark.slow
@pytest.mark.parametrize("regime", REGIMES)
def test_defaults_match_exact_marginals_n7(regime):
    P = regime_matrix(regime, 7, 107)
    post = sample_posterior(P, random_state=7)
    _check_against_exact(P, post, exact_posterior(P).marginals)  # 9.5 M worlds: numba


@pytest.mark.parametrize(
    ("kernel", "regime"),
    [
        ("split-merge+class+node", "uniform"),
        ("split-merge+class+node", "hard"),
        ("gibbs+node", "uniform"),
        ("gibbs+split-merge", "dense"),
        ("split-merge+class+node+reverse", "confident"),
        ("gibbs+split-merge+reverse", "dense"),
        ("split-merge+class+node+lookahead", "uniform"),
        ("split-merge+class+node+lookahead", "hard"),
        ("gibbs+node+lookahead", "confident"),
    ],
)
def test_each_metropolis_move_leaves_the_posterior_invariant(kernel, regime):
    # Kernels built from a subset of the moves that is still irreducible: if a
    # move's acceptance ratio were wrong, these would converge elsewhere.
    P = regime_matrix(regime, 4, 3)
    post = sample_posterior(P, kernel=kernel, num_samples=4000, thin=4, random_state=0)
    _check_against_exact(P, post, _exact(P))


def test_single_edge_ablation_fails_the_dense_case():
    P = regime_matrix("dense", 5)
    exact = _exact(P)
    # Flagged by the mode check: every chain misses the single class, which the
    # full world (a reference) is and single-edge moves never reach.
    with pytest.warns(ConvergenceWarning, match="missed a mode"):
        ablation = sample_posterior(P, kernel="single-edge", random_state=0)
    assert np.abs(ablation.marginals - exact).max() > 0.1
    # From the empty world alone it never builds a class of three objects.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        lone = sample_posterior(P, kernel="single-edge", init="empty", num_chains=1, thin=1,
                                random_state=0)  # fmt: skip
    worlds = sample_worlds(P, kernel="single-edge", init="empty", num_chains=1, random_state=0)
    sizes = (worlds & np.swapaxes(worlds, -1, -2)).sum(axis=-1) + 1
    assert sizes.max() <= 2
    assert np.abs(lone.marginals - exact).max() > 0.1
    full = sample_posterior(P, random_state=0)
    _check_against_exact(P, full, exact)


@pytest.mark.parametrize("regime", REGIMES)
def test_every_sampled_world_is_consistent_and_respects_evidence(regime):
    P = regime_matrix(regime, 6, 5)
    worlds = sample_worlds(P, num_samples=300, random_state=1)
    assert worlds.shape == (4, 300, 6, 6)
    flat = worlds.reshape(-1, 6, 6)
    for W in flat[::7]:
        assert is_transitive(W)
    R = flat | np.eye(6, dtype=bool)
    two_step = np.einsum("kij,kjl->kil", R.astype(int), R.astype(int)) > 0
    assert np.all(R[two_step])  # all of them, vectorised
    off = ~np.eye(6, dtype=bool)
    assert not np.any(flat & (P == 0) & off)
    assert np.all(flat | ~((P == 1) & off))


def test_sampled_worlds_are_the_draws_behind_the_estimate():
    P = regime_matrix("uniform", 5, 2)
    worlds = sample_worlds(P, num_samples=2000, random_state=3)
    post = sample_posterior(P, num_samples=2000, thin=1, random_state=3)
    # Rao-Blackwellised and plain averages of the same draws agree within MC error.
    plain = worlds.mean(axis=(0, 1))
    assert np.abs(plain - post.marginals).max() < 0.03


# ------------------------------------------------------------------ reproducibility


def test_same_seed_same_result_whatever_the_thread_count():
    P = regime_matrix("sparse", 8, 0)
    a = sample_posterior(P, num_samples=500, thin=2, random_state=42)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        b = sample_posterior(P, num_samples=500, thin=2, random_state=42)
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(a.marginals, b.marginals)
    np.testing.assert_array_equal(a.diagnostics["rhat"], b.diagnostics["rhat"])
    c = sample_posterior(P, num_samples=500, thin=2, random_state=43)
    assert not np.array_equal(a.marginals, c.marginals)
    w1 = sample_worlds(P, num_samples=50, random_state=np.random.default_rng(5))
    w2 = sample_worlds(P, num_samples=50, random_state=np.random.default_rng(5))
    np.testing.assert_array_equal(w1, w2)


# ------------------------------------------------------------------ diagnostics and inits


def test_diagnostics_dict_and_acceptance_rates():
    P = regime_matrix("uniform", 5, 1)
    d = sample_posterior(P, num_samples=2000, thin=1, random_state=0).diagnostics
    for key in ("rhat", "ess", "mcse"):
        assert d[key].shape == (5, 5)
        assert np.all(np.isfinite(d[key]))
    assert d["max_rhat"] == d["rhat"][~np.eye(5, dtype=bool)].max()
    assert d["num_chains"] == 4 and d["num_samples"] == 2000 and d["thin"] == 1
    assert d["num_sweeps"] == 500 + 2000
    for name in ("gibbs_flip", "merge", "split", "class_reinsert", "node_reinsert"):
        assert 0.0 < d["acceptance"][name] <= 1.0
    assert d["seconds"] > 0


def test_warning_says_what_to_increase():
    P = regime_matrix("confident", 6, 0)
    with pytest.warns(ConvergenceWarning, match="num_samples"):
        sample_posterior(P, num_samples=20, num_warmup=0, thin=1, random_state=0)


def test_converged_run_does_not_warn():
    P = regime_matrix("sparse", 5, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sample_posterior(P, random_state=0)


def _local_mode(W, P, pos=None):
    """No single legal edge flip raises the weight (brute force); with ``pos``, no flip
    that removes an edge or adds one pointing forward in that order."""
    n = W.shape[0]
    for i in range(n):
        for j in range(n):
            if pos is not None and not W[i, j] and pos[i] > pos[j]:
                continue
            if i != j and (P[i, j] > 0.5) != W[i, j]:
                V = W.copy()
                V[i, j] = not V[i, j]
                if is_transitive(V):
                    return False
    return True


@pytest.mark.parametrize("regime", ["uniform", "confident", "dense"])
def test_spread_starts_are_opposite_local_modes(regime):
    P = regime_matrix(regime, 6, 0)
    starts, refs = spread_starts(world_model_of(P), 4, np.random.default_rng(0))
    W = K.worlds_from_masks(starts, 6)
    # Chains 0 and 1 start from one order and its reverse; each start is a local mode
    # among the worlds whose edges point forward in its order, and they share no edge.
    off = ~np.eye(6, dtype=bool)
    lo = np.zeros((6, 6))
    lo[off] = np.log(P[off] / (1 - P[off]))
    score = np.argsort(-(lo.sum(axis=1) - lo.sum(axis=0)), kind="stable")
    pos = np.empty(6, dtype=int)
    pos[score] = np.arange(6)
    forward = pos[:, None] < pos[None, :]
    assert np.all(forward[W[0]]) and np.all(~forward[W[1]])
    for c in range(4):
        assert is_transitive(W[c])
    assert _local_mode(W[0], P, pos) and _local_mode(W[1], P, 5 - pos)
    assert not np.any(W[0] & W[1]) and not np.any(W[2] & W[3])
    assert W[0].any() and W[1].any()
    # The references: the starts, and unrestricted local modes climbed from them.
    R = K.worlds_from_masks(refs, 6)
    assert np.array_equal(refs[:4], starts) and len(refs) >= 14
    assert not R[-2].any() and R[-1][off].all()  # the empty and the full world
    for V in R[4:-2]:
        assert is_transitive(V) and _local_mode(V, P)


def test_spread_starts_cover_both_frustrated_modes():
    P = frustrated_matrix(7, 0.05)
    starts, _ = spread_starts(world_model_of(P), 4, np.random.default_rng(0))
    W = K.worlds_from_masks(starts, 7)
    A = np.zeros((7, 7), dtype=bool)
    A[:3, 3:] = True
    assert {int(np.array_equal(W[0], A)), int(np.array_equal(W[1], A.T))} == {1}


OLD_FULL = "gibbs+split-merge+class+node"  # the full kernel before the module reversal


def test_chains_that_never_cross_are_flagged():
    # Without the reversal the chains stay in the modes they start in, and the
    # spread starts put them in both: R-hat sees it.
    P = frustrated_matrix(6, 0.01)
    with pytest.warns(ConvergenceWarning, match="R-hat"):
        sample_posterior(P, kernel=OLD_FULL, num_samples=2000, thin=1, random_state=1)


def test_mode_check_flags_a_mode_no_chain_visits():
    # Every chain starts in the same mode and cannot leave it: the chains agree (R-hat 1),
    # but the reverse mode, found from the reversed box order, weighs as much as the
    # most visited world and was never seen.
    P = frustrated_matrix(6, 0.01)
    A = np.zeros((6, 6), dtype=bool)
    A[:3, 3:] = True
    with pytest.warns(ConvergenceWarning, match="missed a mode") as caught:
        post = sample_posterior(P, kernel=OLD_FULL, init=A, random_state=1)
    assert not any("R-hat" in str(w.message) for w in caught)
    assert post.diagnostics["max_rhat"] <= 1.01
    assert abs(post.marginals[0, 3] - 0.495) > 0.4  # the failure the check exists for
    check = post.diagnostics["mode_check"]
    assert check["missed"] >= 1 and check["observed"].min() == 0


def _frustrated_case(n, eps, seeds, exact):
    P = frustrated_matrix(n, eps)
    for seed in seeds:
        post = sample_posterior(P, random_state=seed)  # any warning fails the test
        assert np.abs(post.marginals - exact).max() <= 0.02, (n, eps, seed)
        assert post.diagnostics["max_rhat"] <= 1.01


@pytest.mark.parametrize("eps", [0.01, 0.03, 0.1])
def test_frustrated_posteriors_n6(eps):
    # Issue 14: two groups that each want to support the other; the modes are
    # nine edges apart and equally likely.  Ten seeds, none may fail.
    P = frustrated_matrix(6, eps)
    _frustrated_case(6, eps, range(10), _exact(P))


@pytest.mark.slow
@pytest.mark.parametrize("n", [7, 8])
@pytest.mark.parametrize("eps", [0.01, 0.03, 0.1])
def test_frustrated_posteriors_n7_n8(n, eps):
    P = frustrated_matrix(n, eps)
    _frustrated_case(n, eps, range(10), exact_posterior(P).marginals)


@pytest.mark.parametrize("init", ["empty", "full", "random"])
def test_named_inits_respect_hard_evidence(init):
    P = regime_matrix("hard", 6, 2)
    worlds = sample_worlds(P, num_samples=5, num_warmup=0, init=init, random_state=0)
    off = ~np.eye(6, dtype=bool)
    assert not np.any(worlds & (P == 0) & off)
    assert np.all(worlds | ~((P == 1) & off))


def test_explicit_init_worlds():
    P = regime_matrix("uniform", 4, 0)
    chain = np.zeros((4, 4), dtype=bool)
    chain[0, 1] = chain[1, 2] = chain[0, 2] = True
    post = sample_posterior(P, init=chain, num_samples=2000, thin=2, random_state=0)
    assert np.abs(post.marginals - _exact(P)).max() < 0.03
    stacked = np.stack([chain, np.zeros((4, 4), bool)])
    worlds = sample_worlds(P, init=stacked, num_chains=2, num_samples=1, num_warmup=0)
    assert worlds.shape == (2, 1, 4, 4)


def test_small_n_edge_cases():
    post = sample_posterior([[0.0]], random_state=0)
    assert post.marginals.shape == (1, 1) and post.marginals[0, 0] == 0
    P = [[0, 0.7], [0.2, 0]]
    post = sample_posterior(P, random_state=0)
    np.testing.assert_allclose(post.marginals, [[0, 0.7], [0.2, 0]])  # Rao-Blackwell exact
    hard = [[0, 1.0], [0.0, 0]]
    np.testing.assert_array_equal(sample_posterior(hard, random_state=0).marginals, hard)


@pytest.mark.slow
def test_whole_container_converges():
    P, _ = stacked_scene_matrix(40, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        post = sample_posterior(P, random_state=0)
    assert post.diagnostics["max_rhat"] <= 1.01
    assert post.n == 40


# ------------------------------------------------------------------ rejection baseline


@pytest.mark.parametrize("regime", ["uniform", "sparse", "hard"])
def test_rejection_sampler_matches_exact(regime):
    P = regime_matrix(regime, 4, 9)
    post = rejection_posterior(P, num_samples=20_000, random_state=0)
    exact = _exact(P)
    mcse = post.diagnostics["mcse"]
    assert np.all(np.abs(post.marginals - exact) <= 5 * mcse + 1e-12)
    rate, mass = post.diagnostics["acceptance_rate"], brute_mass(P, inserted_worlds(4))
    proposed = post.diagnostics["num_proposed"]
    assert abs(rate - mass) <= 5 * np.sqrt(mass * (1 - mass) / proposed) + 1e-12
    assert post.method == "rejection" and post.num_worlds >= 20_000


def test_rejection_sampler_refuses_hopeless_runs():
    P = regime_matrix("dense", 12)
    with pytest.raises(TooLargeError, match="sample_posterior"):
        rejection_posterior(P, num_samples=1000, random_state=0)


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"num_samples": 0}, "num_samples must be an integer >= 1; got 0"),
        ({"num_samples": 2.5}, "num_samples"),
        ({"num_chains": 0}, "num_chains must be an integer >= 1; got 0"),
        ({"num_warmup": -1}, "num_warmup"),
        ({"thin": 0}, "thin"),
        ({"target_mcse": 0}, "target_mcse must be a positive number"),
        ({"max_sweeps": 0}, "max_sweeps"),
        ({"init": "middle"}, "init must be one of"),
        ({"init": np.zeros((3, 3))}, r"init as an array must have shape"),
        ({"kernel": "fast"}, "kernel must be one of"),
        ({"random_state": -1}, "random_state"),
        # numba's OverflowError before: the kernels count sweeps in int64
        ({"num_warmup": 10**30}, r"num_warmup \+ num_samples x thin must be below 2\*\*62"),
        ({"thin": 2**61, "num_samples": 4}, r"below 2\*\*62 sweeps per chain; got 500 \+ 4 x"),
    ],
)
def test_bad_sampler_settings(kwargs, match):
    P = regime_matrix("uniform", 4, 0)
    with pytest.raises(InvalidInputError, match=match):
        sample_posterior(P, **kwargs)


def test_bad_init_worlds():
    P = regime_matrix("uniform", 3, 0)
    broken = np.zeros((3, 3), dtype=bool)
    broken[0, 1] = broken[1, 2] = True  # 0 -> 1 -> 2 without 0 -> 2
    with pytest.raises(InvalidInputError, match="not transitive"):
        sample_posterior(P, init=broken)
    P[0, 1] = 0.0
    with pytest.raises(InvalidInputError, match="contradicts the hard evidence"):
        sample_posterior(P, init=np.ones((3, 3), dtype=bool))


@pytest.mark.parametrize(
    ("P", "error", "match"),
    [
        ([[0, np.nan], [0.5, 0]], InvalidInputError, "finite"),
        ([[0, 1.5], [0.5, 0]], InvalidInputError, r"\[0, 1\]"),
        (np.zeros((2, 3)), InvalidInputError, "square"),
        (None, InvalidInputError, r"square \(n, n\) array of probabilities; got None\.$"),
        (
            [[0, 1, 0], [0, 0, 1], [0.5, 0.5, 0]],
            InconsistentEvidenceError,
            "no consistent world",
        ),
        (np.full((65, 65), 0.1), TooLargeError, "at most 64 objects"),
    ],
)
def test_bad_probability_matrices(P, error, match):
    with pytest.raises(error, match=match):
        sample_posterior(P)
    with pytest.raises(error, match=match):
        rejection_posterior(P)


def test_progress_bar_does_not_crash(capsys):
    # A tqdm bar without a total has no truth value; the sampler used to test it with
    # ``if bar`` and crash whenever progress was on.
    P = np.full((9, 9), 0.3)
    post = sample_posterior(P, progress=True, random_state=0)
    assert post.marginals.shape == (9, 9)
    assert "mcmc sweeps per chain" in capsys.readouterr().err


def test_draws_that_cannot_fit_in_memory_are_refused_before_any_sweep(monkeypatch):
    """num_samples=10**9 at n = 40 asked for 6.7 TB of draws: numpy failed, or the machine
    swapped, after the starts and the warm-up were built."""
    import prsr.inference._starts as S
    import prsr.inference.mcmc as M

    called = []
    monkeypatch.setattr(M, "initial_worlds", lambda *a: called.append(a))
    P = stacked_scene_matrix(40, 1)[0]
    with pytest.raises(TooLargeError, match=r"num_samples=1000000000 keeps .* GB of draws"):
        sample_posterior(P, num_samples=10**9, random_state=0)
    assert not called
    assert S.check_draws(4000, 4, 40) == (4000, 4)  # the default fits anywhere
