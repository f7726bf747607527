"""What a planner needs from the sampler's draws: P(best), P(cost 0), MCSEs (private).

The sampler keeps, per chain and draw, the successor mask of the world and the
Rao-Blackwell code of every edge (:mod:`prsr.mcmc`).  From them:

- the *cost* of object j in a kept world is the number of objects it supports
  (a popcount of its successor mask); ``prob_best[j]`` is the fraction of kept
  worlds in which that cost is the minimum over all objects (ties count for every
  tied object) and ``prob_zero_cost[j]`` the fraction in which it is 0;
- the Rao-Blackwellised cost of j in a draw is the sum over y of the conditional
  probability of SUPP(j, y) given the rest of that world; its mean over the draws
  is the expected cost (the row sum of the sampler's marginals), and its MCSE
  (:func:`mcse_columns`, the estimator of :func:`prsr.diagnostics.summary`) is the
  expected cost's;
- the margin's MCSE is that of the per-draw difference of the Rao-Blackwellised
  costs of the runner-up and the best object, so their correlation counts.
"""

from __future__ import annotations

import numpy as np

from ._ess import split_ess, split_halves
from .posterior import best_two

# Draws per block when turning int8 codes into float costs (bounds the memory).
_BLOCK = 512


def mcse_columns(x):
    """MCSE of the mean of every column of (C, D, V) draws, as :func:`prsr.diagnostics.summary`.

    The same estimator (standard deviation over the square root of the ESS of the
    raw split chains) without the R-hat and the rank-normalised bulk ESS, which
    the decision quantities do not need.  Constant columns have MCSE 0; fewer
    than 4 draws per chain give NaN.  numpy only (:mod:`prsr.inference._ess`), so
    nothing is compiled for it.
    """
    return mcse_ess_columns(x)[0]


def mcse_ess_columns(x):
    """MCSE (as :func:`mcse_columns`) and raw split-chain ESS of every column of (C, D, V).

    Constant columns: MCSE 0 and ESS ``C * D``; fewer than 4 draws per chain: NaN
    for the columns that vary.
    """
    x = np.asarray(x, dtype=np.float64)
    c, d, v = x.shape
    out = np.zeros(v)
    ess = np.full(v, float(c * d))
    if v == 0:
        return out, ess
    varies = x.min(axis=(0, 1)) != x.max(axis=(0, 1))
    if d < 4:
        out[varies] = ess[varies] = np.nan
        return out, ess
    cols = np.flatnonzero(varies)
    if cols.size:
        xt = np.ascontiguousarray(np.moveaxis(x[:, :, cols], 2, 0))  # (Q, C, D)
        sd = np.sqrt(xt.reshape(cols.size, -1).var(axis=1) * (c * d) / (c * d - 1.0))
        ess[cols] = split_ess(split_halves(xt))
        out[cols] = sd / np.sqrt(ess[cols])
    return out, ess


def rb_costs(codes: np.ndarray, p_on: np.ndarray) -> np.ndarray:
    """Rao-Blackwellised cost of every object in every draw, shape (C, D, n)."""
    C, D, n, _ = codes.shape
    out = np.empty((C, D, n))
    for c in range(C):
        for lo in range(0, D, _BLOCK):
            block = codes[c, lo : lo + _BLOCK]
            # einsum casts the free-edge mask to float in buffered chunks
            out[c, lo : lo + _BLOCK] = np.count_nonzero(block == 2, axis=2) + np.einsum(
                "dij,ij->di", block == 1, p_on
            )
    return out


def sampled_cost_summaries(
    codes: np.ndarray, succ: np.ndarray, p_on: np.ndarray, expected_costs=None
) -> dict:
    """Per-object decision quantities from the kept draws of the sampler.

    Parameters
    ----------
    codes : ndarray of shape (C, D, n, n), int8
        Rao-Blackwell code of every edge in every kept draw: 0 forced off, 1 free
        (its conditional probability is ``p_on[i, j]``), 2 forced on.  The diagonal
        is never free.
    succ : ndarray of shape (C, D, n), uint64
        Successor masks of the kept worlds: bit y of ``succ[c, d, j]`` set when
        object j supports object y.
    p_on : ndarray of shape (n, n)
        Conditional probability of a free edge.
    expected_costs : array_like of shape (n,), optional
        The expected costs the decision is taken from (the row sums of the
        sampler's marginals), so that the margin's MCSE is that of the same two
        objects; default the mean Rao-Blackwellised costs (equal up to rounding).

    Returns
    -------
    dict
        Keyword arguments of :class:`prsr.Posterior`: ``prob_best``,
        ``prob_zero_cost``, ``expected_cost_mcse`` (n,) and ``margin_mcse``
        (float, None when n = 1), plus ``"diagnostics"`` entries
        ``prob_best_mcse`` and ``prob_zero_cost_mcse`` (n,).

    Examples
    --------
    One chain, two draws of two objects: in the first 0 supports 1, in the second
    nothing is supported; both edges forced (codes 0 and 2).

    >>> codes = np.array([[[[0, 2], [0, 0]], [[0, 0], [0, 0]]]], dtype=np.int8)
    >>> succ = np.array([[[2, 0], [0, 0]]], dtype=np.uint64)
    >>> s = sampled_cost_summaries(codes, succ, np.zeros((2, 2)))
    >>> s["prob_best"].tolist(), s["prob_zero_cost"].tolist()
    ([0.5, 1.0], [0.5, 1.0])
    """
    n = succ.shape[2]
    cost = np.bitwise_count(succ).astype(np.int64)
    best = (cost == cost.min(axis=2, keepdims=True)).astype(np.float64)
    zero = (cost == 0).astype(np.float64)
    rb = rb_costs(codes, p_on)
    first, second = best_two(rb.mean(axis=(0, 1)) if expected_costs is None else expected_costs)
    columns = [rb, best, zero]
    if second is not None:
        columns.append((rb[:, :, second] - rb[:, :, first])[:, :, None])
    mcse = mcse_columns(np.ascontiguousarray(np.concatenate(columns, axis=2)))
    return {
        "prob_best": best.mean(axis=(0, 1)),
        "prob_zero_cost": zero.mean(axis=(0, 1)),
        "expected_cost_mcse": mcse[:n],
        "margin_mcse": None if second is None else float(mcse[3 * n]),
        "diagnostics": {
            "prob_best_mcse": mcse[n : 2 * n],
            "prob_zero_cost_mcse": mcse[2 * n : 3 * n],
        },
    }
