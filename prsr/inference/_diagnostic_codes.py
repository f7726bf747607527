"""The diagnostics of sampler draws held as small integer codes (:func:`summarize_codes`):
ranks, medians and variances from code counts, so the draws are never materialised as floats."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._diagnostic_kernels import chain_ess, is_degenerate, normal_quantile, rhat_from
from ._threads import run_threads


@njit(cache=True)
def _small_argsort(vals):
    """Stable insertion-sort argsort of a handful of values (numba's np.argsort alone
    takes over a second to compile)."""
    k = vals.size
    order = np.empty(k, dtype=np.int64)
    for t in range(k):
        order[t] = t
    for t in range(1, k):
        c = order[t]
        u = t - 1
        while u >= 0 and vals[order[u]] > vals[c]:
            order[u + 1] = order[u]
            u -= 1
        order[u + 1] = c
    return order


@njit(cache=True)
def _code_scores(vals, counts, size):
    """Normal score of each code's value among ``size`` pooled draws with these code counts."""
    k = vals.size
    scores = np.zeros(k)
    order = _small_argsort(vals)
    below = 0.0
    start = 0
    while start < k:
        stop = start + 1
        while stop < k and vals[order[stop]] == vals[order[start]]:
            stop += 1
        tied = 0.0
        for t in range(start, stop):
            tied += counts[order[t]]
        if tied > 0:
            score = normal_quantile((below + (tied + 1.0) / 2.0 - 0.375) / (size + 0.25))
            for t in range(start, stop):
                scores[order[t]] = score
        below += tied
        start = stop
    return scores


@njit(cache=True)
def _code_median(vals, counts, size):
    """numpy.median of ``size`` draws taking value vals[c] counts[c] times."""
    order = _small_argsort(vals)
    lo_pos = (size - 1) // 2
    hi_pos = size // 2
    lo = hi = np.nan
    seen = 0.0
    for t in range(vals.size):
        c = order[t]
        if counts[c] == 0:
            continue
        if np.isnan(lo) and seen + counts[c] > lo_pos:
            lo = vals[c]
        if seen + counts[c] > hi_pos:
            hi = vals[c]
            break
        seen += counts[c]
    return 0.5 * (lo + hi)


@njit(cache=True)
def _rhat_counts(chain_counts, score, n):
    """:func:`_rhat` of split chains given how often each chain takes each score."""
    m, k = chain_counts.shape
    means = np.empty(m)
    within = 0.0
    for i in range(m):
        s = 0.0
        first = np.nan
        moved = False
        for q in range(k):
            if chain_counts[i, q] > 0:
                s += chain_counts[i, q] * score[q]
                if np.isnan(first):
                    first = score[q]
                elif score[q] != first:
                    moved = True
        means[i] = s / n
        if not moved:  # a chain that never moved: exactly zero variance
            means[i] = first
            continue
        ss = 0.0
        for q in range(k):
            ss += chain_counts[i, q] * (score[q] - means[i]) ** 2
        within += ss / (n - 1)
    return rhat_from(means, within / m, n)


@njit(cache=True)
def _summarize_codes_one(col, vals, out, rhat_only):
    """As :func:`_summarize_one` for draws ``vals[col]`` given as small integer codes
    (ESS and MCSE left NaN when ``rhat_only``)."""
    c, d = col.shape
    k = vals.size
    counts = np.zeros(k)
    for i in range(c):
        for t in range(d):
            counts[col[i, t]] += 1.0
    total = float(c * d)
    first = -1.0
    constant = True
    mean = 0.0
    for q in range(k):
        if counts[q] > 0:
            mean += counts[q] * vals[q]
            if first == -1.0:
                first = vals[q]
            elif vals[q] != first:
                constant = False
    if is_degenerate(constant, c * d, d, out):
        return
    mean /= total
    ss = 0.0
    for q in range(k):
        ss += counts[q] * (vals[q] - mean) ** 2
    sd = math.sqrt(ss / (total - 1.0))
    half = d // 2
    m = 2 * c
    split = np.empty((m, half), dtype=np.int8)
    chain_counts = np.zeros((m, k))
    for i in range(c):
        for t in range(half):
            split[2 * i, t] = col[i, t]
            split[2 * i + 1, t] = col[i, d - half + t]
    for i in range(m):
        for t in range(half):
            chain_counts[i, split[i, t]] += 1.0
    split_counts = np.zeros(k)
    for i in range(m):
        for q in range(k):
            split_counts[q] += chain_counts[i, q]
    size = float(m * half)
    z_of = _code_scores(vals, split_counts, size)
    median = _code_median(vals, split_counts, size)  # of the split draws, as ArviZ
    folded = np.empty(k)
    for q in range(k):
        folded[q] = abs(vals[q] - median)
    zf_of = _code_scores(folded, split_counts, size)
    out[0] = max(_rhat_counts(chain_counts, z_of, half), _rhat_counts(chain_counts, zf_of, half))
    if rhat_only:
        out[1] = np.nan
        out[2] = np.nan
        return
    z = np.empty((m, half))
    raw = np.empty((m, half))
    for i in range(m):
        for t in range(half):
            q = split[i, t]
            z[i, t] = z_of[q]
            raw[i, t] = vals[q]
    out[1] = chain_ess(z)
    out[2] = sd / math.sqrt(chain_ess(raw))


@njit(cache=True, nogil=True)
def _summarize_code_columns(codes_t, table, rhat_only, out, start, stop):
    for q in range(start, stop):
        _summarize_codes_one(codes_t[q], table[q], out[q], rhat_only)


#: Columns per task of :func:`summarize_codes`: small enough to balance the threads
#: (slowly mixing edges cost far more than the rest), large enough to amortise a task.
_COLUMNS_PER_TASK = 64


def summarize_codes(codes, table, rhat_only: bool = False) -> np.ndarray:
    """Diagnostics from small integer codes: draw value = ``table[q, codes[c, d, q]]``.

    ``codes`` (C, D, V) int8, ``table`` (V, K) float64 -> (V, 3) [rhat, ess_bulk, mcse],
    the same numbers as :func:`summary` of the values.  Ranks, medians and
    variances come from code counts, so a sampler run's draws are never
    materialised as floats.  ``rhat_only`` skips the ESS and MCSE (NaN), the
    expensive part for slowly mixing quantities.
    """
    codes_t = np.ascontiguousarray(np.moveaxis(np.asarray(codes, dtype=np.int8), 2, 0))
    table = np.ascontiguousarray(table, dtype=np.float64)
    v = codes_t.shape[0]
    out = np.empty((v, 3))
    starts = range(0, v, _COLUMNS_PER_TASK)
    run_threads(
        lambda a: _summarize_code_columns(
            codes_t, table, bool(rhat_only), out, a, min(a + _COLUMNS_PER_TASK, v)
        ),
        starts,
    )
    return out
