"""The reinsertion's look-ahead proposal (docs/sampler.md, section 3) against a reference
written from the definition with Python sets: its normalisers, and the exact transition
matrix of the move on every world of n = 4, which must leave the posterior invariant."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from _brute import inserted_worlds

from prsr._synthetic import regime_matrix
from prsr.inference import _mcmc_kernels as K
from prsr.inference.mcmc import world_model_of

FLOOR = K.LOOKAHEAD_FLOOR


def _closure(objects, rel):
    """``objects`` and everything ``rel`` (a dict object -> set) reaches from them."""
    out = set(objects)
    for k in objects:
        out |= rel[k]
    return out


class Placement:
    """The sequential proposal of a block's placement, from the definition.

    ``W`` the world (bool matrix), ``block`` the set K.  Q's reach is W restricted to the
    objects outside K (transitive, so paths through K need not be followed)."""

    def __init__(self, W, block, p_on, p_off, joint, lookahead=True):
        n = W.shape[0]
        self.outside = [k for k in range(n) if k not in block]
        self.up = {k: {j for j in self.outside if W[k, j]} | {k} for k in self.outside}
        self.down = {k: {j for j in self.outside if W[j, k]} | {k} for k in self.outside}
        self.joint = joint
        self.lookahead = lookahead
        self.w = {}  # k -> weights of none, L, U, both
        self.a = {}
        self.b = {}
        for k in self.outside:
            to_on = math.prod(p_on[k, y] for y in block)
            to_off = math.prod(p_off[k, y] for y in block)
            fr_on = math.prod(p_on[y, k] for y in block)
            fr_off = math.prod(p_off[y, k] for y in block)
            self.w[k] = [to_off * fr_off, to_on * fr_off, to_off * fr_on, to_on * fr_on]
            self.a[k] = to_on / (to_on + to_off) if to_on + to_off > 0 else 0.5
            self.b[k] = fr_on / (fr_on + fr_off) if fr_on + fr_off > 0 else 0.5
        self.valid = []  # every placement, as {object: choice}
        for choices in itertools.product(range(4 if joint else 3), repeat=len(self.outside)):
            full = dict(zip(self.outside, choices))
            L = {k for k, c in full.items() if c & 1}
            U = {k for k, c in full.items() if c & 2}
            if all(self.down[k] <= L for k in L) and all(self.up[k] <= U for k in U):
                if all(u in self.up[low] for low in L for u in U) and (joint or not L & U):
                    self.valid.append(full)
        self._steps = {}
        self._completions = {}
        self._forced_sets = {}

    def _forced(self, decided):
        """(in L, in U) forced by the decided choices: the closures of L and of U."""
        in_L = _closure([k for k, c in decided.items() if c & 1], self.down)
        in_U = _closure([k for k, c in decided.items() if c & 2], self.up)
        return in_L, in_U

    def _completes(self, decided):
        """The partial assignment extends to a valid placement."""
        key = tuple(sorted(decided.items()))
        if key not in self._completions:
            self._completions[key] = any(all(pl[k] == c for k, c in key) for pl in self.valid)
        return self._completions[key]

    def step(self, decided, k, later):
        """[(w * g, g)] of object k's four choices; w * g = 0 where not allowed."""
        key = (tuple(sorted(decided.items())), k, frozenset(later))
        if key not in self._steps:
            self._steps[key] = self._step(decided, k, later)
        return self._steps[key]

    def _step(self, decided, k, later):
        before = self._forced(decided)
        out = []
        for c in range(4):
            trial = {**decided, k: c}
            if not self.w[k][c] > 0 or not self._completes(trial):
                out.append((0.0, 1.0))
                continue
            g = 1.0
            if self.lookahead:  # the guesses for the later objects the choice forces
                after = self._forced(trial)
                for guess, old, new in zip((self.a, self.b), before, after):
                    for d in (new - old) & later:
                        g *= max(guess[d], FLOOR)
            out.append((self.w[k][c] * g, g))
        return out

    def log_terms(self, order, L, U, divide_by_g=True):
        """log prod_k Z~_k / g_k(choice) along the placement (L, U) in ``order`` (without
        the division by g: a wrong ratio, for the test that the check can fail)."""
        decided, total = {}, 0.0
        for idx, k in enumerate(order):
            weights = self.step(decided, k, set(order[idx + 1 :]))
            c = (k in L) + 2 * (k in U)
            assert weights[c][0] > 0, "not a valid path"
            total += math.log(sum(wg for wg, _ in weights))
            total -= math.log(weights[c][1]) if divide_by_g else 0.0
            decided[k] = c
        return total

    def proposals(self, order, divide_by_g=True):
        """{(L, U): (proposal probability, log_terms)} along ``order``; key None: the
        probability of a dead end."""
        out = {}

        def walk(idx, decided, prob, terms):
            if idx == len(order):
                L = frozenset(k for k, c in decided.items() if c & 1)
                U = frozenset(k for k, c in decided.items() if c & 2)
                out[L, U] = (prob, terms)
                return
            k = order[idx]
            weights = self.step(decided, k, set(order[idx + 1 :]))
            z = sum(wg for wg, _ in weights)
            if not z > 0:  # a dead end (hard evidence): the move is rejected
                out[None] = (out.get(None, (0.0, 0.0))[0] + prob, 0.0)
            for c, (wg, g) in enumerate(weights):
                if wg > 0:
                    t = math.log(z) - (math.log(g) if divide_by_g else 0.0)
                    walk(idx + 1, {**decided, k: c}, prob * wg / z, terms + t)

        walk(0, {}, 1.0, 0.0)
        return out


def _transitions(P, lookahead=True, divide_by_g=True, pick=None):
    """Exact transition matrix of one reinsertion proposal (x drawn with probability
    proportional to ``pick``, default uniform; the class and the object variant with
    probability 1/2 each) over every world of n = P.shape[0]."""
    model = world_model_of(P)
    n = P.shape[0]
    worlds = inserted_worlds(n)
    index = {W.tobytes(): i for i, W in enumerate(worlds)}
    T = np.zeros((len(worlds), len(worlds)))
    for i, W in enumerate(worlds):
        if (W & model.impossible).any() or (~W & model.certain).any():
            continue  # outside the support: no row
        for x in range(n):
            for whole_class in (True, False):
                mates = {y for y in range(n) if W[x, y] and W[y, x]}
                block = {x} | (mates if whole_class else set())
                share = (1.0 / n if pick is None else pick[x] / np.sum(pick)) / 2
                if whole_class and len(block) == 1:
                    T[i, i] += share
                    continue
                walk = Placement(W, block, model.p_on, model.p_off, not whole_class, lookahead)
                L_old = frozenset(k for k in walk.outside if W[k, x])
                U_old = frozenset(k for k in walk.outside if W[x, k])
                orders = list(itertools.permutations(walk.outside))
                for order in orders:
                    paths = walk.proposals(order, divide_by_g)
                    old = paths[L_old, U_old][1]  # the current placement is a valid path
                    dead = paths.pop(None, (0.0, 0.0))[0]
                    T[i, i] += share / len(orders) * dead
                    for (L, U), (q, new) in paths.items():
                        alpha = min(1.0, math.exp(new - old))
                        V = W.copy()
                        for y in block:
                            for k in walk.outside:
                                V[k, y] = k in L
                                V[y, k] = k in U
                        j = index[V.tobytes()]
                        p = share / len(orders) * q
                        T[i, j] += p * alpha
                        T[i, i] += p * (1 - alpha)
    return worlds, T


def _pi(P, worlds):
    off = ~np.eye(P.shape[0], dtype=bool)
    w = np.where(worlds, P, 1.0 - P)[:, off].prod(axis=1)
    return w / w.sum()


def _check_reversible(P, T, worlds):
    pi = _pi(P, worlds)
    support = pi > 0
    assert np.allclose(T.sum(axis=1)[support], 1.0, atol=1e-12)
    flow = pi[:, None] * T
    return np.abs(flow - flow.T).max(), np.abs(pi @ T - pi).max()


@pytest.mark.parametrize(("regime", "n"), [("uniform", 4), ("hard", 4), ("confident", 3)])
def test_lookahead_reinsertion_is_reversible_on_every_world(regime, n):
    # The exact transition matrix of one reinsertion proposal (both variants, every
    # object, every order) over every world (355 at n = 4): detailed balance with pi.
    P = regime_matrix(regime, n, 11)
    worlds, T = _transitions(P)
    balance, invariance = _check_reversible(P, T, worlds)
    assert balance < 1e-12 and invariance < 1e-12
    assert (np.diag(T) < 1 - 1e-9).sum() > len(worlds) // 2  # the move does move


def test_reinsertion_with_weighted_picks_is_reversible_on_every_world():
    # The objects drawn with unequal probabilities (the kernel's pick_weights): the
    # reverse move picks the same object, or a member of the same class, with the same
    # probability, so detailed balance holds for any fixed weights.
    P = regime_matrix("hard", 4, 11)
    worlds, T = _transitions(P, pick=np.array([1.0, 0.05, 0.4, 0.01]))
    balance, invariance = _check_reversible(P, T, worlds)
    assert balance < 1e-12 and invariance < 1e-12
    assert (np.diag(T) < 1 - 1e-9).sum() > len(worlds) // 4


def test_the_reversibility_check_can_fail():
    # The same check catches a wrong ratio: the normalisers without the division by g.
    P = regime_matrix("uniform", 3, 11)
    worlds, T = _transitions(P, divide_by_g=False)
    balance, invariance = _check_reversible(P, T, worlds)
    assert balance > 1e-4 and invariance > 1e-4


def _positive_worlds(model, n):
    worlds = inserted_worlds(n)
    worlds = worlds[~(worlds & model.impossible).any(axis=(1, 2))]
    return worlds[~(~worlds & model.certain).any(axis=(1, 2))]


@pytest.mark.parametrize("lookahead", [True, False])
@pytest.mark.parametrize("regime", ["uniform", "confident", "hard"])
def test_fused_placement_walk_equals_two_separate_walks(regime, lookahead):
    # The kernel walks the proposed and the replayed placement in one loop; each product
    # of Z~_k / g_k must equal that of the reference's own walk, and the proposed
    # placement must be a valid path.
    n = 5
    P = regime_matrix(regime, n, 2)
    model = world_model_of(P)
    rng = np.random.default_rng(0)
    worlds = _positive_worlds(model, n)
    full = (1 << n) - 1
    state = np.array([3, 5, 7, 9], dtype=np.uint64)
    fac = np.empty(2 * n)
    for code in rng.choice(len(worlds), size=min(300, len(worlds)), replace=False):
        W = worlds[code]
        succ, pred = K.masks_from_world(W)
        x = int(rng.integers(n))
        whole_class = bool(rng.integers(2))
        block = (int(succ[x]) & int(pred[x])) | (1 << x) if whole_class else 1 << x
        outside = full & ~block
        members = np.array([k for k in range(n) if block >> k & 1], dtype=np.int64)
        order = rng.permutation([k for k in range(n) if outside >> k & 1]).astype(np.int64)
        L_old, U_old = int(pred[x]) & outside, int(succ[x]) & outside
        log_new, log_old, L, U, ok = K._placement_paths(
            succ, pred, model.p_on, model.p_off, members, len(members), np.uint64(outside),
            order, len(order), state, not whole_class, np.uint64(L_old), np.uint64(U_old),
            fac if lookahead else None, 0,
        )  # fmt: skip
        walk = Placement(W, set(members.tolist()), model.p_on, model.p_off, not whole_class,
                         lookahead)  # fmt: skip
        as_set = lambda mask: frozenset(k for k in range(n) if int(mask) >> k & 1)  # noqa: E731
        ref_old = walk.log_terms(list(order), as_set(L_old), as_set(U_old))
        if not ok:  # a dead end of the proposal: only with hard evidence
            assert regime == "hard"
            continue
        ref_new = walk.log_terms(list(order), as_set(L), as_set(U))
        assert log_new == pytest.approx(ref_new, abs=1e-9)
        assert log_old == pytest.approx(ref_old, abs=1e-9)


@pytest.mark.parametrize("regime", ["uniform", "hard"])
def test_kernel_proposes_the_placements_of_the_reference(regime):
    # The numba walk draws each placement with the reference's probability: 20000
    # proposals from a few worlds, blocks and orders of n = 5.
    n = 5
    P = regime_matrix(regime, n, 4)
    model = world_model_of(P)
    rng = np.random.default_rng(1)
    worlds = _positive_worlds(model, n)
    state = np.array([11, 13, 17, 19], dtype=np.uint64)
    fac = np.empty(2 * n)
    full = (1 << n) - 1
    for code in rng.choice(len(worlds), size=4, replace=False):
        W = worlds[code]
        succ, pred = K.masks_from_world(W)
        x = int(rng.integers(n))
        outside = full & ~(1 << x)
        order = rng.permutation([k for k in range(n) if k != x]).astype(np.int64)
        members = np.array([x], dtype=np.int64)
        counts = {}
        draws = 20000
        for _ in range(draws):
            _, _, L, U, ok = K._placement_paths(
                succ, pred, model.p_on, model.p_off, members, 1, np.uint64(outside), order,
                n - 1, state, True, pred[x] & np.uint64(outside), succ[x] & np.uint64(outside),
                fac, 0,
            )  # fmt: skip
            key = (int(L), int(U)) if ok else None
            counts[key] = counts.get(key, 0) + 1
        walk = Placement(W, {x}, model.p_on, model.p_off, True)
        expected = {}
        for key, (q, _) in walk.proposals(list(order)).items():
            mask = None if key is None else tuple(sum(1 << k for k in s) for s in key)
            expected[mask] = q
        assert set(counts) <= set(expected)
        for key, q in expected.items():
            assert abs(counts.get(key, 0) / draws - q) < 5 * math.sqrt(q * (1 - q) / draws) + 1e-3


def test_the_full_kernel_looks_ahead_on_hard_posteriors_only():
    # The rule of K.lookahead_pays: the hard 40-box P (most pairs at 0.001-0.03, 143-171
    # transitivity conflicts) yes; a stacked wall, all-0.5, the frustrated family no.
    from prsr._synthetic import frustrated_matrix, hard_container_matrix, stacked_scene_matrix

    assert K.lookahead_pays(hard_container_matrix(40, random_state=0))
    assert not K.lookahead_pays(stacked_scene_matrix(40, 0)[0])
    assert not K.lookahead_pays(np.full((64, 64), 0.5))
    assert not K.lookahead_pays(frustrated_matrix(7, 0.01))
    from prsr.inference._mcmc_options import _move_set

    assert _move_set("full", hard_container_matrix(40, random_state=1)) & K.MOVE_LOOKAHEAD
    assert not _move_set("full", stacked_scene_matrix(40, 1)[0]) & K.MOVE_LOOKAHEAD
    assert _move_set("gibbs+node+lookahead") == K.MOVE_GIBBS | K.MOVE_NODE | K.MOVE_LOOKAHEAD


def _hard_like(n, seed):
    """Most pairs at U(0.001, 0.03), a cycle of likely supports 0 -> 1 -> ... -> 0 (n
    transitivity conflicts) and one doubtful pair: the rule turns the look-ahead on."""
    rng = np.random.default_rng(seed)
    P = rng.uniform(0.001, 0.03, (n, n))
    for i in range(n):
        P[i, (i + 1) % n] = rng.uniform(0.85, 0.99)
    P[0, n // 2] = rng.uniform(0.3, 0.7)
    np.fill_diagonal(P, 0.0)
    return P


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_defaults_with_the_lookahead_match_exact_marginals(seed):
    # The default kernel with the look-ahead on (a hard-like P at n = 6) against the exact
    # marginals of all 209527 worlds: within 0.02 and 5 MCSE, R-hat <= 1.01.
    from _brute import brute_marginals

    from prsr.inference.mcmc import sample_posterior

    P = _hard_like(6, seed)
    assert K.lookahead_pays(P)
    exact = brute_marginals(P, inserted_worlds(6))
    post = sample_posterior(P, random_state=seed)
    err = np.abs(post.marginals - exact)
    assert err.max() <= 0.02
    assert np.all(err <= 5 * post.diagnostics["mcse"] + 1e-3)
    assert post.diagnostics["max_rhat"] <= 1.01
    assert post.diagnostics["acceptance"]["node_reinsert"] > 0.1  # the move is exercised
