"""Numba kernels of the diagnostics on float draws: ranks, normal scores, split R-hat,
autocovariance and Geyer's ESS, one column at a time (see :mod:`prsr.inference.diagnostics`)."""

from __future__ import annotations

import math

import llvmlite.binding as llvm
import llvmlite.ir as ir
import numpy as np
from numba import njit, objmode, prange, types
from numba.core import cgutils
from numba.extending import get_cython_function_address, intrinsic

_MAX_FEW = 8  # up to this many distinct values, ranks are found by counting


# scipy.special.ndtri inside the kernels: numba cannot call scipy.special, but it can call
# scipy's Cython export by name.  The address is registered as a symbol of the JIT, so the
# compiled kernels refer to it by name and stay cacheable (a ctypes pointer would be a
# "dynamic global" that numba refuses to cache).
llvm.add_symbol(
    "prsr_scipy_special_ndtri",
    get_cython_function_address("scipy.special.cython_special", "ndtri"),
)


@intrinsic
def _scipy_ndtri(typingctx, p):
    sig = types.float64(types.float64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "prsr_scipy_special_ndtri")
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True)
def normal_quantile(p):
    """Inverse standard normal CDF: ``scipy.special.ndtri``, called from numba."""
    return _scipy_ndtri(p)


@njit(cache=True)
def _few_values(x):
    """Distinct values of the flat ``x``, if at most _MAX_FEW: (ok, index, sorted values)."""
    size = x.size
    vals = np.empty(_MAX_FEW)
    nv = 0
    for k in range(size):
        v = x[k]
        seen = False
        for q in range(nv):
            if vals[q] == v:
                seen = True
                break
        if not seen:
            if nv == _MAX_FEW:
                return False, np.empty(0, dtype=np.int64), vals[:0]
            vals[nv] = v
            nv += 1
    vals = np.sort(vals[:nv])
    idx = np.empty(size, dtype=np.int64)
    for k in range(size):
        for q in range(nv):
            if vals[q] == x[k]:
                idx[k] = q
                break
    return True, idx, vals


@njit(cache=True)
def _average_ranks(x):
    """1-based ranks of the flat array ``x``, ties sharing their average rank."""
    size = x.size
    ranks = np.empty(size)
    order = np.argsort(x, kind="mergesort")
    start = 0
    while start < size:
        stop = start + 1
        while stop < size and x[order[stop]] == x[order[start]]:
            stop += 1
        r = (start + 1 + stop) / 2.0
        for k in range(start, stop):
            ranks[order[k]] = r
        start = stop
    return ranks


@njit(cache=True)
def split_chains(x):
    """(C, D) -> (2C, D // 2): first and last halves of every chain."""
    c, d = x.shape
    half = d // 2
    out = np.empty((2 * c, half))
    for i in range(c):
        for k in range(half):
            out[2 * i, k] = x[i, k]
            out[2 * i + 1, k] = x[i, d - half + k]
    return out


@njit(cache=True)
def _z_scale(x):
    """Normal scores of the pooled average ranks, same shape as ``x``."""
    flat = x.ravel()
    size = flat.size
    z = np.empty(size)
    few, idx, vals = _few_values(flat)
    if few:  # binary and Rao-Blackwellised draws: count, and score each value once
        nv = vals.size
        counts = np.zeros(nv)
        for k in range(size):
            counts[idx[k]] += 1.0
        scores = np.empty(nv)
        below = 0.0
        for q in range(nv):
            scores[q] = normal_quantile((below + (counts[q] + 1.0) / 2.0 - 0.375) / (size + 0.25))
            below += counts[q]
        for k in range(size):
            z[k] = scores[idx[k]]
        return z.reshape(x.shape)
    ranks = _average_ranks(flat)
    for k in range(size):
        z[k] = normal_quantile((ranks[k] - 0.375) / (size + 0.25))
    return z.reshape(x.shape)


@njit(cache=True)
def _chain_means(z):
    """Per-chain means, exact for a chain that never moved (so its deviations are exactly 0)."""
    m, n = z.shape
    means = np.empty(m)
    for c in range(m):
        first = z[c, 0]
        total = 0.0
        moved = False
        for k in range(n):
            total += z[c, k]
            if z[c, k] != first:
                moved = True
        means[c] = total / n if moved else first
    return means


@njit(cache=True)
def rhat_from(means, within, n):
    """R-hat from the chain means and the mean within-chain variance, n draws per chain."""
    m = means.size
    grand = means.mean()
    between = 0.0
    for c in range(m):
        between += (means[c] - grand) ** 2
    between = n * between / (m - 1)
    if within == 0.0:
        return 1.0 if between == 0.0 else np.inf
    return math.sqrt((between / within + n - 1.0) / n)


@njit(cache=True)
def _rhat(z):
    """Gelman-Rubin R-hat of already split chains (M, N)."""
    m, n = z.shape
    means = _chain_means(z)
    within = 0.0
    for c in range(m):
        ss = 0.0
        for k in range(n):
            ss += (z[c, k] - means[c]) ** 2
        within += ss / (n - 1)
    return rhat_from(means, within / m, n)


# Reassociation lets LLVM vectorise the long sums; the strict left-to-right order is
# latency-bound.  The sums move in the last bits only (4e-14 relative on a 40-box
# run) and are the same from run to run on one machine.
_SUM_FLAGS = {"reassoc", "contract"}


@njit(cache=True, fastmath=_SUM_FLAGS)
def _mean_autocov(z, means, lag):
    """Chain-averaged biased autocovariance at ``lag`` of (M, N) chains."""
    m, n = z.shape
    total = 0.0
    for c in range(m):
        s = 0.0
        for k in range(n - lag):
            s += (z[c, k] - means[c]) * (z[c, k + lag] - means[c])
        total += s / n
    return total / m


def _autocov_fft(centered: np.ndarray) -> np.ndarray:
    """Chain-averaged biased autocovariance at every lag of centred chains (M, N), by
    ``numpy.fft`` (zero-padded to a power of two at least 2N, so no lag wraps around)."""
    n = centered.shape[1]
    size = 1 << (2 * n - 1).bit_length()
    f = np.fft.rfft(centered, n=size, axis=1)
    return (np.fft.irfft(f * f.conj(), n=size, axis=1)[:, :n] / n).mean(axis=0)


@njit(cache=True)
def _all_mean_autocov(z, means):
    """Chain-averaged biased autocovariance at every lag, by FFT: shape (N,)."""
    m, n = z.shape
    centered = np.empty((m, n))
    for c in range(m):
        for k in range(n):
            centered[c, k] = z[c, k] - means[c]
    # numba has no FFT: numpy's, in object mode (only slowly mixing quantities get here)
    with objmode(out="float64[:]"):
        out = _autocov_fft(centered)
    return out


# Lags summed directly before switching to one FFT per chain.  With the vectorised
# sums, direct lags beat the FFT up to about this many for chains of a few thousand
# draws: diagnostics of a 40-box run (1560 edges, 4 x 4000 draws) took 0.49 s,
# against 1.29 s with 40 lags and strict sums.
_LAZY_LAGS = 200


@njit(cache=True)
def chain_ess(z):
    """Effective sample size of split chains (M, N): Geyer's initial monotone sequence."""
    m, n = z.shape
    means = _chain_means(z)
    mean_var = _mean_autocov(z, means, 0) * n / (n - 1.0)
    var_plus = mean_var * (n - 1.0) / n
    if m > 1:
        grand = 0.0
        for c in range(m):
            grand += means[c]
        grand /= m
        b = 0.0
        for c in range(m):
            b += (means[c] - grand) ** 2
        var_plus += b / (m - 1)
    total = m * n
    if var_plus == 0.0:
        return float(total)
    if mean_var == 0.0:
        # Every split chain is constant but they differ: rho_t = 1 at every lag,
        # and the estimator's limit is one draw per pair of halves.
        return m / 2.0
    acov = np.empty(n)  # NaN until computed: well-mixing chains stop after a few lags
    for k in range(n):
        acov[k] = np.nan
    acov[0] = mean_var * (n - 1.0) / n
    rho = np.zeros(n)
    rho[0] = 1.0
    rho_even = 1.0
    if n > 1:
        acov[1] = _mean_autocov(z, means, 1)
    rho_odd = 1.0 - (mean_var - acov[1]) / var_plus if n > 1 else 0.0
    if n > 1:
        rho[1] = rho_odd
    t = 1
    while t < n - 3 and rho_even + rho_odd > 0.0:
        if np.isnan(acov[t + 2]):
            if t + 2 < _LAZY_LAGS:
                acov[t + 1] = _mean_autocov(z, means, t + 1)
                acov[t + 2] = _mean_autocov(z, means, t + 2)
            else:
                acov = _all_mean_autocov(z, means)
        rho_even = 1.0 - (mean_var - acov[t + 1]) / var_plus
        rho_odd = 1.0 - (mean_var - acov[t + 2]) / var_plus
        if rho_even + rho_odd >= 0.0:
            rho[t + 1] = rho_even
            rho[t + 2] = rho_odd
        t += 2
    max_t = t - 2
    if rho_even > 0.0 and max_t + 1 < n:
        rho[max_t + 1] = rho_even
    t = 1
    while t <= max_t - 2:
        if rho[t + 1] + rho[t + 2] > rho[t - 1] + rho[t]:
            rho[t + 1] = (rho[t - 1] + rho[t]) / 2.0
            rho[t + 2] = rho[t + 1]
        t += 2
    cut = max(max_t + 1, 0)
    head = 0.0
    for t in range(cut):
        head += rho[t]
    tail = 0.0
    for t in range(cut, min(max_t + 2, n)):
        tail += rho[t]
    tau = -1.0 + 2.0 * head + tail
    tau = max(tau, 1.0 / math.log10(total))
    return total / tau


@njit(cache=True)
def is_degenerate(constant, total, d, out):
    """Fill ``out`` for a constant quantity (R-hat 1, ESS = draws, MCSE 0) or too few draws."""
    if constant:
        out[0] = 1.0
        out[1] = float(total)
        out[2] = 0.0
        return True
    if d < 4:
        out[:] = np.nan
        return True
    return False


@njit(cache=True)
def _summarize_one(x, out):
    """Diagnostics of one quantity, draws ``x`` (C, D) -> out[:] = rhat, ess_bulk, mcse."""
    c, d = x.shape
    lo = x.min()
    hi = x.max()
    if is_degenerate(lo == hi, c * d, d, out):
        return
    split = split_chains(x)
    z = _z_scale(split)
    # The median of the split draws, as in Vehtari et al.'s code and ArviZ (for an odd
    # number of draws the middle one, dropped by the split, is not counted).
    med = np.median(split)
    folded = np.abs(split - med)
    rhat_bulk = _rhat(z)
    rhat_tail = _rhat(_z_scale(folded))
    out[0] = max(rhat_bulk, rhat_tail)
    out[1] = chain_ess(z)
    sd = math.sqrt(np.var(x) * x.size / (x.size - 1.0))
    out[2] = sd / math.sqrt(chain_ess(split))


@njit(cache=True, parallel=True)
def summarize_columns(x):
    """(C, D, V) float draws -> (V, 3) [rhat, ess_bulk, mcse]."""
    v = x.shape[2]
    out = np.empty((v, 3))
    for q in prange(v):
        col = np.ascontiguousarray(x[:, :, q])
        _summarize_one(col, out[q])
    return out
