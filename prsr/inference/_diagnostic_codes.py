"""The diagnostics of sampler draws held as small integer codes (:func:`summarize_codes`):
ranks, medians and variances from code counts, the ESS by one FFT per block of edges,
all in numpy, so that a fresh process compiles nothing for them."""

from __future__ import annotations

import numpy as np
from scipy.special import ndtri

from ._ess import split_ess, split_halves
from ._threads import run_threads

# Edges per block of the ESS: bounds the float draws materialised at once.
_ESS_EDGES = 64


def _code_scores(vals: np.ndarray, counts: np.ndarray, size: int) -> np.ndarray:
    """Normal score of each code's value among ``size`` pooled draws with these code
    counts (ties share their average rank), shape (V, K)."""
    less = vals[:, None, :] < vals[:, :, None]  # [v, a, b]: value b below value a
    tied = vals[:, None, :] == vals[:, :, None]
    below = (less * counts[:, None, :]).sum(axis=2)
    same = (tied * counts[:, None, :]).sum(axis=2)
    return ndtri((below + (same + 1.0) / 2.0 - 0.375) / (size + 0.25))


def _code_median(vals: np.ndarray, counts: np.ndarray, size: int) -> np.ndarray:
    """numpy.median of ``size`` draws taking value vals[v, k] counts[v, k] times, (V,)."""
    order = np.argsort(vals, axis=1, kind="stable")
    sv = np.take_along_axis(vals, order, axis=1)
    cum = np.cumsum(np.take_along_axis(counts, order, axis=1), axis=1)
    rows = np.arange(len(vals))
    lo = sv[rows, (cum > (size - 1) // 2).argmax(axis=1)]
    hi = sv[rows, (cum > size // 2).argmax(axis=1)]
    return 0.5 * (lo + hi)


def _rhat_counts(chain_counts: np.ndarray, score: np.ndarray, n: int) -> np.ndarray:
    """Split R-hat given how often each split chain takes each code, (V, M, K) -> (V,)."""
    m = chain_counts.shape[1]
    s = score[:, None, :]
    present = chain_counts > 0
    top = np.where(present, s, -np.inf).max(axis=2)
    bottom = np.where(present, s, np.inf).min(axis=2)
    moved = top != bottom
    # A chain that never moved: its mean is its value, its variance exactly zero.
    means = np.where(moved, (chain_counts * s).sum(axis=2) / n, top)
    ss = (chain_counts * (s - means[..., None]) ** 2).sum(axis=2)
    within = np.where(moved, ss / (n - 1), 0.0).sum(axis=1) / m
    between = n * ((means - means.mean(axis=1, keepdims=True)) ** 2).sum(axis=1) / (m - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        rhat = np.sqrt((between / within + n - 1.0) / n)
    return np.where(within == 0.0, np.where(between == 0.0, 1.0, np.inf), rhat)


def summarize_codes(codes, table, rhat_only: bool = False) -> np.ndarray:
    """Diagnostics from small integer codes: draw value = ``table[q, codes[c, d, q]]``.

    ``codes`` (C, D, V) int8, ``table`` (V, K) float64 -> (V, 3) [rhat, ess_bulk, mcse],
    the same numbers as :func:`summary` of the values.  Ranks, medians and
    variances come from code counts, so a sampler run's draws are never
    materialised as floats but for the ESS, a block of edges at a time.
    ``rhat_only`` skips the ESS and MCSE (NaN), the expensive part.
    """
    codes = np.asarray(codes, dtype=np.int8)
    table = np.ascontiguousarray(table, dtype=np.float64)
    c, d, v = codes.shape
    k = table.shape[1]
    out = np.full((v, 3), np.nan)
    counts = np.stack([(codes == q).sum(axis=(0, 1)) for q in range(k)], axis=1).astype(float)
    present = counts > 0
    constant = np.where(present, table, -np.inf).max(axis=1) == np.where(
        present, table, np.inf
    ).min(axis=1)
    out[constant] = (1.0, float(c * d), 0.0)
    live = np.flatnonzero(~constant) if d >= 4 else np.zeros(0, dtype=np.int64)
    if live.size == 0:
        return out
    vals = table[live]
    total = float(c * d)
    cnt = counts[live]
    mean = (cnt * vals).sum(axis=1) / total
    sd = np.sqrt((cnt * (vals - mean[:, None]) ** 2).sum(axis=1) / (total - 1.0))
    half = d // 2
    m = 2 * c
    # Edge-major, contiguous: every block below reads whole chains.
    split = split_halves(np.ascontiguousarray(np.moveaxis(codes, 2, 0))[live])  # (V, M, half)
    chain_counts = np.stack([(split == q).sum(axis=2) for q in range(k)], axis=2).astype(float)
    split_counts = chain_counts.sum(axis=1)
    size = m * half
    z_of = _code_scores(vals, split_counts, size)
    median = _code_median(vals, split_counts, size)  # of the split draws, as ArviZ
    zf_of = _code_scores(np.abs(vals - median[:, None]), split_counts, size)
    out[live, 0] = np.maximum(
        _rhat_counts(chain_counts, z_of, half), _rhat_counts(chain_counts, zf_of, half)
    )
    if rhat_only:
        return out
    # Two codes of distinct values on the split draws: the normal scores and the raw
    # draws are affine images of the codes, and share their autocorrelations, so ESS.
    present = split_counts > 0
    lo_val = np.where(present, vals, np.inf).min(axis=1)
    hi_val = np.where(present, vals, -np.inf).max(axis=1)
    two = (present.sum(axis=1) == 2) & (lo_val != hi_val)
    ess = np.empty(live.size)
    ess_raw = np.empty(live.size)

    def block_ess(a):  # numpy and scipy.fft release the GIL: blocks run on threads
        b = min(a + _ESS_EDGES, live.size)
        block = split[a:b]  # (E, M, half) codes
        x = block.astype(np.float64)
        other = np.flatnonzero(~two[a:b])
        if other.size:
            # value of code q of edge e: table row e, flat index k e + q
            flat = block[other] + (k * np.arange(other.size))[:, None, None]
            x[other] = np.take(z_of[a + other].ravel(), flat)
        ess[a:b] = ess_raw[a:b] = split_ess(x)
        if other.size:
            ess_raw[a + other] = split_ess(np.take(vals[a + other].ravel(), flat))

    run_threads(block_ess, range(0, live.size, _ESS_EDGES))
    out[live, 1] = ess
    out[live, 2] = sd / np.sqrt(ess_raw)
    return out
