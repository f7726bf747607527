"""The diagnostics of sampler draws held as small integer codes (:func:`summarize_codes`):
ranks, medians, chain means and variances from code counts; for the ESS the deviations
from the chain means are looked up by code, a block of edges at a time, and their
lagged sums taken by matrix products (:mod:`prsr.inference._ess`).  All in numpy, so
that a fresh process compiles nothing for them."""

from __future__ import annotations

import numpy as np
from scipy.special import ndtri

from ._ess import centered_ess, split_halves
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


def _chain_means(chain_counts: np.ndarray, score: np.ndarray, n: int):
    """Means of split chains taking value score[v, k] chain_counts[v, m, k] times, (V, M),
    and whether each chain moved; the mean of a chain that never moved is exactly its
    value (so its deviations are exactly 0)."""
    s = score[:, None, :]
    present = chain_counts > 0
    top = np.where(present, s, -np.inf).max(axis=2)
    moved = top != np.where(present, s, np.inf).min(axis=2)
    return np.where(moved, (chain_counts * s).sum(axis=2) / n, top), moved


def _rhat_counts(chain_counts: np.ndarray, score: np.ndarray, n: int) -> np.ndarray:
    """Split R-hat given how often each split chain takes each code, (V, M, K) -> (V,)."""
    m = chain_counts.shape[1]
    means, moved = _chain_means(chain_counts, score, n)
    ss = (chain_counts * (score[:, None, :] - means[..., None]) ** 2).sum(axis=2)
    within = np.where(moved, ss / (n - 1), 0.0).sum(axis=1) / m
    between = n * ((means - means.mean(axis=1, keepdims=True)) ** 2).sum(axis=1) / (m - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        rhat = np.sqrt((between / within + n - 1.0) / n)
    return np.where(within == 0.0, np.where(between == 0.0, 1.0, np.inf), rhat)


def _counts_along(x: np.ndarray, axis: int, k: int) -> list:
    """How often codes 1..k-1 occur along ``axis`` of ``x``.  The sampler's three codes
    by two integer sums instead of two comparisons: the sum of the codes counts code 1
    once and code 2 twice, that of ``x >> 1`` code 2 alone."""
    if k == 3:
        total = x.sum(axis=axis, dtype=np.int32)
        twos = (x >> 1).sum(axis=axis, dtype=np.int32)
        return [total - 2 * twos, twos]
    return [np.count_nonzero(x == q, axis=axis) for q in range(1, k)]


def _code_counts(split: np.ndarray, k: int) -> np.ndarray:
    """How often each chain of ``split`` (V, M, N) takes each of the codes 0..k-1, (V, M, K)."""
    out = np.empty((*split.shape[:2], k))
    out[..., 1:] = np.stack(_counts_along(split, 2, k), axis=-1)
    out[..., 0] = split.shape[2] - out[..., 1:].sum(axis=2)
    return out


def _split_counts(codes: np.ndarray, moving: np.ndarray, k: int) -> np.ndarray:
    """:func:`_code_counts` of the split chains of the edges ``moving``, read from the
    (C, D, V) codes as they lie (no edge-major copy): the same counts, (V', 2C, K)."""
    c, d, _ = codes.shape
    half = d // 2
    out = np.empty((moving.size, 2 * c, k))
    for part, rows in enumerate((slice(0, half), slice(d - half, d))):
        counts = _counts_along(codes[:, rows], 1, k)
        for q in range(1, k):  # split chain 2 c + part is the part-th half of chain c
            out[:, part::2, q] = counts[q - 1][:, moving].T
    out[..., 0] = half - out[..., 1:].sum(axis=2)
    return out


def _coded_ess(split, chain_counts, score, rows, n):
    """ESS of the draws score[e, split[e, m, t]] of the edges ``rows``: the deviations
    from the chain means are looked up per chain, so one pass makes them."""
    m, k = split.shape[1], score.shape[1]
    means = _chain_means(chain_counts[rows], score[rows], n)[0]
    dev = score[rows][:, None, :] - means[..., None]  # (E, M, K)
    flat = split[rows] + (k * np.arange(rows.size * m)).reshape(rows.size, m, 1)
    return centered_ess(np.take(dev.ravel(), flat), means)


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
    # One code in every draw: constant.  Only the other edges are read edge-major.
    moving = np.flatnonzero(codes.min(axis=(0, 1)) != codes.max(axis=(0, 1)))
    out[:] = (1.0, float(c * d), 0.0)
    out[moving] = np.nan
    if moving.size == 0:
        return out
    half = d // 2
    m = 2 * c
    if rhat_only:  # counts are all R-hat needs: no edge-major copy of the draws
        split = None
        chain_counts = _split_counts(codes, moving, k)
        middle = codes[:, half, moving] if d % 2 else None
    else:
        edge_major = np.moveaxis(codes, 2, 0)[moving]  # (V', C, D), contiguous
        split = split_halves(edge_major)  # (V', M, half)
        chain_counts = _code_counts(split, k)
        middle = edge_major[..., half].T if d % 2 else None
    counts = chain_counts.sum(axis=1)
    if d % 2:  # the middle draws, dropped by the split
        counts += np.stack([(middle == q).sum(axis=0) for q in range(k)], 1)
    vals = table[moving]
    present = counts > 0
    top = np.where(present, vals, -np.inf).max(axis=1)
    constant = top == np.where(present, vals, np.inf).min(axis=1)  # codes of equal values
    out[moving[constant]] = (1.0, float(c * d), 0.0)
    keep = np.flatnonzero(~constant) if d >= 4 else np.zeros(0, dtype=np.int64)
    if keep.size == 0:
        return out
    live = moving[keep]
    vals = vals[keep]
    cnt = counts[keep]
    if split is not None and keep.size < moving.size:
        split = split[keep]
    chain_counts = chain_counts[keep]
    total = float(c * d)
    mean = (cnt * vals).sum(axis=1) / total
    sd = np.sqrt((cnt * (vals - mean[:, None]) ** 2).sum(axis=1) / (total - 1.0))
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
    # draws are affine images of each other and share their autocorrelations, so ESS.
    present = split_counts > 0
    lo_val = np.where(present, vals, np.inf).min(axis=1)
    hi_val = np.where(present, vals, -np.inf).max(axis=1)
    two = (present.sum(axis=1) == 2) & (lo_val != hi_val)
    ess = np.empty(live.size)
    ess_raw = np.empty(live.size)
    blocks = [
        (group[a : a + _ESS_EDGES], raw)
        for raw in (False, True)
        for group in [np.flatnonzero(two != raw)]
        for a in range(0, group.size, _ESS_EDGES)
    ]

    def block_ess(block):  # numpy's products and scipy.fft release the GIL: threads
        rows, raw = block
        ess[rows] = _coded_ess(split, chain_counts, z_of, rows, half)
        ess_raw[rows] = _coded_ess(split, chain_counts, vals, rows, half) if raw else ess[rows]

    run_threads(block_ess, blocks)
    out[live, 1] = ess
    out[live, 2] = sd / np.sqrt(ess_raw)
    return out
