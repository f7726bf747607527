"""The chains' starting worlds, and the model checked for the bit-set kernels.

See ``docs/sampler.md`` for the spread starts and why pairs of chains start from an order and its
reverse."""

from __future__ import annotations

import os

import numpy as np

from .._validation import check_positive_int
from ..exceptions import InvalidInputError, TooLargeError
from . import _mcmc_kernels as K
from ._mcmc_options import INITS
from .model import WorldModel, as_world_model, is_consistent, transitive_closure


def too_large_for_sampler(n: int) -> TooLargeError:
    """The error of a set of n objects too large for the bit-set kernels."""
    return TooLargeError(
        f"the sampler's bit-set kernels hold at most {K.MAX_N} objects; got P of shape "
        f"{(n, n)}. Split the scene into independent groups of at most {K.MAX_N} objects."
    )


#: The kept draws may take at most this fraction of the machine's memory: the
#: convergence diagnostics hold several float copies of them.
DRAWS_MEMORY_FRACTION = 1 / 8


def check_draws(num_samples, num_chains, n: int) -> tuple[int, int]:
    """``num_samples`` and ``num_chains`` as ints >= 1, refused before any work when
    their kept draws (``num_chains x num_samples x n x (n + 8)`` bytes) would take more
    than :data:`DRAWS_MEMORY_FRACTION` of this machine's memory."""
    num_samples = check_positive_int(num_samples, "num_samples", 1)
    num_chains = check_positive_int(num_chains, "num_chains", 1)
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):  # not on this platform: not checked
        return num_samples, num_chains
    per_draw = num_chains * n * (n + 8)
    most = int(DRAWS_MEMORY_FRACTION * memory // per_draw)
    if num_samples > most:
        raise TooLargeError(
            f"num_samples={num_samples} keeps {num_samples * per_draw / 1e9:.3g} GB of draws "
            f"({num_chains} chains of {n} objects), more than 1/{round(1 / DRAWS_MEMORY_FRACTION)}"
            f" of this machine's {memory / 1e9:.3g} GB, which the convergence diagnostics need "
            f"several times over. Ask for at most {most} (the adaptive run lengthens its "
            "rounds by thinning, not by keeping more draws)."
        )
    return num_samples, num_chains


def world_model_of(P) -> WorldModel:
    """``P`` as a :class:`WorldModel` the bit-set kernels can hold (n <= 64)."""
    return as_world_model(P, max_n=K.MAX_N, too_large=too_large_for_sampler)


def _greedy_world(model: WorldModel, pairs: np.ndarray, take: np.ndarray) -> np.ndarray:
    """Close the certain edges, then add each chosen pair with its closure unless that
    closure contains an impossible edge.  Always consistent and compatible with P."""
    n = model.n
    R = transitive_closure(model.certain)
    np.fill_diagonal(R, True)  # reflexive form: adding i -> j adds down(i) x up(j)
    for (i, j), t in zip(pairs, take):
        if not t or R[i, j]:
            continue
        new = np.outer(R[:, i], R[j, :])
        if not (new & model.impossible).any():
            R |= new
    np.fill_diagonal(R, False)
    if n and not is_consistent(R):  # pragma: no cover - guards the construction itself
        raise RuntimeError("internal error: greedy initial world is not transitive")
    return R


def _all_pairs(n: int) -> np.ndarray:
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    return np.stack([i, j], axis=1)


def _finite_log_odds(model: WorldModel) -> np.ndarray:
    """Log-odds with the hard edges at 0: every world of the support has the same hard
    edges, so a world's log-weight is, up to one constant, the sum over its edges."""
    return np.where(np.isfinite(model.log_odds), model.log_odds, 0.0)


def log_weight(model: WorldModel, succ: np.ndarray) -> np.ndarray:
    """Unnormalised log-posterior of worlds given as (..., n) successor masks, up to a constant."""
    n = model.n
    bits = (succ[..., None] >> np.arange(n, dtype=np.uint64)) & np.uint64(1)
    return np.einsum("...ij,ij->...", bits.astype(np.float64), _finite_log_odds(model))


def _order_mode(model: WorldModel, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local modes reached from a box order, as successor masks.

    The greedy world whose new edges point forward in ``order``
    (:func:`prsr._mcmc_kernels.order_world`), climbed by single-edge flips that
    keep every new edge forward (the start), and then by any flip (a local mode).
    """
    n = model.n
    pos = np.empty(n, dtype=np.int64)
    pos[order] = np.arange(n)
    lo = model.log_odds
    i, j = np.nonzero((pos[:, None] < pos[None, :]) & (lo > 0) & ~model.certain)
    best = np.argsort(-lo[i, j], kind="stable")
    succ, pred = K.masks_from_world(transitive_closure(model.certain))
    K.order_world(succ, pred, lo, n, pos, i[best], j[best])
    K.climb(succ, pred, lo, n, pos, True)
    start = succ.copy()
    K.climb(succ, pred, lo, n, pos, False)
    return start, succ


def _score_order(model: WorldModel) -> np.ndarray:
    """Boxes by how much more they are expected to support than to be supported (bottom first)."""
    lo = _finite_log_odds(model)
    return np.argsort(-(lo.sum(axis=1) - lo.sum(axis=0)), kind="stable")


#: Local modes from this many box orders (each with its reverse) serve as reference
#: worlds of the mode check, besides the chains' own starts.
NUM_REFERENCE_ORDERS = 4


def spread_starts(model: WorldModel, num_chains: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """Successor masks of the chains' starts and of the reference modes, (C, n) and (R, n).

    Chains come in pairs started from an order and its reverse: the score order
    first, then random orders.  Outside the closure of the certain edges, every
    edge of the start of an order points forward in it, so the two starts of a
    pair share none of those edges (docs/sampler.md).  The references are the
    starts, the local modes climbed from them without that restriction, the
    empty and the full world (as in ``init="empty"`` and ``"full"``).
    """
    n = model.n
    orders = [_score_order(model)]
    pairs = max(-(-num_chains // 2), NUM_REFERENCE_ORDERS)
    orders += [rng.permutation(n) for _ in range(pairs - 1)]
    starts, modes = [], []
    for order in orders:
        for o in (order, order[::-1]):
            start, mode = _order_mode(model, np.ascontiguousarray(o))
            starts.append(start)
            modes.append(mode)
    starts = np.stack(starts)[:num_chains]
    extremes = [transitive_closure(model.certain), _greedy_world(model, _all_pairs(n),
                np.ones(n * (n - 1), dtype=bool))]  # fmt: skip
    return starts, np.concatenate([starts, np.stack(modes), _masks(np.stack(extremes))])


def initial_worlds(init, model: WorldModel, num_chains: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """The chains' starting worlds (C, n, n) and the reference worlds of the mode check."""
    n = model.n
    pairs = _all_pairs(n)
    empty = transitive_closure(model.certain)
    if isinstance(init, str) and init == "spread":
        starts, refs = spread_starts(model, num_chains, rng)
        return K.worlds_from_masks(starts, n), refs
    if isinstance(init, str):
        if init not in INITS:
            raise InvalidInputError(
                f"init must be one of {INITS} or an array of worlds; got {init!r}."
            )
        full = _greedy_world(model, pairs, np.ones(len(pairs), dtype=bool))

        def random_world():
            density = rng.uniform()
            order = rng.permutation(len(pairs))
            return _greedy_world(model, pairs[order], rng.uniform(size=len(pairs)) < density)

        worlds = []
        for _ in range(num_chains):
            if init == "empty":
                worlds.append(empty)
            elif init == "full":
                worlds.append(full)
            else:
                worlds.append(random_world())
        worlds = np.stack(worlds) if worlds else np.zeros((0, n, n), dtype=bool)
        return worlds, _references(model, worlds, rng)
    W = np.asarray(init)
    if W.dtype == object or not (np.issubdtype(W.dtype, np.number) or W.dtype == bool):
        raise InvalidInputError(
            f"init must be one of {INITS} or a boolean array of worlds; got dtype {W.dtype}."
        )
    if W.shape == (n, n):
        W = np.broadcast_to(W, (num_chains, n, n))
    if W.shape != (num_chains, n, n):
        raise InvalidInputError(
            f"init as an array must have shape (n, n) = ({n}, {n}) or (num_chains, n, n) = "
            f"({num_chains}, {n}, {n}); got {W.shape}."
        )
    if not np.all((W == 0) | (W == 1)):
        raise InvalidInputError("init worlds must hold only 0/1 (False/True) entries.")
    W = W.astype(bool).copy()
    for c in range(num_chains):
        np.fill_diagonal(W[c], False)
        if not is_consistent(W[c]):
            raise InvalidInputError(
                f"init world {c} is not transitive (not a consistent world); pass "
                "prsr.transitive_closure(world) or init='spread'."
            )
        bad = (W[c] & model.impossible) | (~W[c] & model.certain)
        if bad.any():
            i, j = (int(v) for v in np.argwhere(bad)[0])
            raise InvalidInputError(
                f"init world {c} contradicts the hard evidence: it has SUPP({i}, {j}) = "
                f"{bool(W[c][i, j])} but P[{i}, {j}] = {model.P[i, j]}."
            )
    return W, _references(model, W, rng)


def _references(model: WorldModel, worlds: np.ndarray, rng) -> np.ndarray:
    """The chains' starts and the local modes of the spread starts: the mode check's worlds."""
    return np.concatenate([_masks(worlds), spread_starts(model, 0, rng)[1]])


def _masks(worlds: np.ndarray) -> np.ndarray:
    n = worlds.shape[-1]
    out = np.zeros((len(worlds), n), dtype=np.uint64)
    for c, W in enumerate(worlds):
        out[c] = K.masks_from_world(np.ascontiguousarray(W))[0]
    return out
