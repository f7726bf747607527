r"""Convergence diagnostics for Markov chains: rank-normalised split R-hat, bulk ESS, MCSE.

The estimators follow Vehtari, Gelman, Simpson, Carpenter and Bürkner (2021).
Draws are split in half (the middle draw of an odd-length chain is dropped),
pooled and replaced by normal scores of their average ranks,

.. math::

    z = \Phi^{-1}\!\left(\frac{r - 3/8}{S + 1/4}\right),

so ties (binary or Rao-Blackwellised edge draws) share one score.  R-hat is
the larger of the bulk value (on ``z``) and the tail value (on the folded draws
``|x - median(x)|``); the effective sample size uses Geyer's initial monotone
sequence on the same ``z``; the Monte Carlo standard error of the mean is the
standard deviation over the ESS of the raw (not rank-normalised) split draws.

Degenerate inputs never raise: a quantity constant over every draw of every
chain has R-hat 1, ESS equal to the number of draws and MCSE 0; one that is
constant inside each chain but differs between chains (chains that never
flip) has R-hat ``inf``; fewer than 4 draws per chain give NaN.

References
----------
.. [1] A. Vehtari, A. Gelman, D. Simpson, B. Carpenter, P.-C. Bürkner,
   "Rank-normalization, folding, and localization: An improved R-hat for
   assessing convergence of MCMC", Bayesian Analysis 16(2), 2021.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..exceptions import InvalidInputError
from ._threads import run_threads

__all__ = ["ess_bulk", "mcse_mean", "split_rhat", "summary"]

_MAX_FEW = 8  # up to this many distinct values, ranks are found by counting


@njit(cache=True)
def _ndtri(p):
    """Inverse standard normal CDF: Abramowitz-Stegun 26.2.23 polished by Halley steps.

    Works on the lower tail q = min(p, 1 - p) (1 - p is exact for p >= 1/2), so
    the residual Phi(z) - q never cancels.
    """
    q = p if p < 0.5 else 1.0 - p
    t = math.sqrt(-2.0 * math.log(q))
    z = -(
        t
        - (2.515517 + 0.802853 * t + 0.010328 * t * t)
        / (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t)
    )
    for _ in range(3):
        e = 0.5 * math.erfc(-z / math.sqrt(2.0)) - q
        u = e * math.sqrt(2.0 * math.pi) * math.exp(0.5 * z * z)
        z = z - u / (1.0 + 0.5 * z * u)
    return z if p < 0.5 else -z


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
def _split(x):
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
            scores[q] = _ndtri((below + (counts[q] + 1.0) / 2.0 - 0.375) / (size + 0.25))
            below += counts[q]
        for k in range(size):
            z[k] = scores[idx[k]]
        return z.reshape(x.shape)
    ranks = _average_ranks(flat)
    for k in range(size):
        z[k] = _ndtri((ranks[k] - 0.375) / (size + 0.25))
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
def _rhat_from(means, within, n):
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
    return _rhat_from(means, within / m, n)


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


@njit(cache=True)
def _fft(a, inverse):
    """In-place iterative radix-2 FFT of the complex array ``a`` (length a power of 2)."""
    size = a.size
    j = 0
    for i in range(1, size):
        bit = size >> 1
        while j & bit:
            j ^= bit
            bit >>= 1
        j |= bit
        if i < j:
            t = a[i]
            a[i] = a[j]
            a[j] = t
    length = 2
    sign = 1.0 if inverse else -1.0
    while length <= size:
        w_len = complex(math.cos(2 * math.pi / length), sign * math.sin(2 * math.pi / length))
        half = length // 2
        for start in range(0, size, length):
            w = 1.0 + 0.0j
            for k in range(half):
                u = a[start + k]
                v = a[start + k + half] * w
                a[start + k] = u + v
                a[start + k + half] = u - v
                w *= w_len
        length <<= 1


@njit(cache=True)
def _all_mean_autocov(z, means):
    """Chain-averaged biased autocovariance at every lag, by FFT: shape (N,)."""
    m, n = z.shape
    size = 1
    while size < 2 * n:
        size <<= 1
    out = np.zeros(n)
    buf = np.empty(size, dtype=np.complex128)
    for c in range(m):
        buf[:] = 0.0
        for k in range(n):
            buf[k] = z[c, k] - means[c]
        _fft(buf, False)
        for k in range(size):
            buf[k] = buf[k] * buf[k].conjugate()
        _fft(buf, True)
        for k in range(n):
            out[k] += buf[k].real / size / n
    return out / m


# Lags summed directly before switching to one FFT per chain.  With the vectorised
# sums, direct lags beat the FFT up to about this many for chains of a few thousand
# draws: diagnostics of a 40-box run (1560 edges, 4 x 4000 draws) took 0.49 s,
# against 1.29 s with 40 lags and strict sums.
_LAZY_LAGS = 200


@njit(cache=True)
def _ess(z):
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
def _degenerate(constant, total, d, out):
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
    if _degenerate(lo == hi, c * d, d, out):
        return
    split = _split(x)
    z = _z_scale(split)
    med = np.median(x)
    folded = np.abs(split - med)
    rhat_bulk = _rhat(z)
    rhat_tail = _rhat(_z_scale(folded))
    out[0] = max(rhat_bulk, rhat_tail)
    out[1] = _ess(z)
    sd = math.sqrt(np.var(x) * x.size / (x.size - 1.0))
    out[2] = sd / math.sqrt(_ess(split))


@njit(cache=True, parallel=True)
def _summarize_columns(x):
    """(C, D, V) float draws -> (V, 3) [rhat, ess_bulk, mcse]."""
    v = x.shape[2]
    out = np.empty((v, 3))
    for q in prange(v):
        col = np.ascontiguousarray(x[:, :, q])
        _summarize_one(col, out[q])
    return out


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
            score = _ndtri((below + (tied + 1.0) / 2.0 - 0.375) / (size + 0.25))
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
    return _rhat_from(means, within / m, n)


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
    if _degenerate(constant, c * d, d, out):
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
    median = _code_median(vals, counts, total)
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
    out[1] = _ess(z)
    out[2] = sd / math.sqrt(_ess(raw))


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


def _check_draws(draws) -> np.ndarray:
    x = np.asarray(draws)
    if x.dtype == object or not (np.issubdtype(x.dtype, np.number) or x.dtype == bool):
        raise InvalidInputError(f"draws must be a numeric array; got dtype {x.dtype}.")
    if x.ndim < 2:
        raise InvalidInputError(
            f"draws must have shape (chains, draws, ...); got shape {x.shape}. "
            "Wrap a single chain as draws[None]."
        )
    if x.shape[0] < 1 or x.shape[1] < 1:
        raise InvalidInputError(f"draws needs at least one chain and one draw; got {x.shape}.")
    x = x.astype(np.float64)
    if not np.all(np.isfinite(x)):
        raise InvalidInputError("draws must be finite; found NaN or infinity.")
    return x


def summary(draws) -> dict:
    """Rank-normalised split R-hat, bulk ESS and MCSE of the mean of every quantity.

    Parameters
    ----------
    draws : array_like of shape (chains, draws, ...)
        Markov chain draws; trailing axes index the quantities.

    Returns
    -------
    dict
        ``"rhat"``, ``"ess"`` and ``"mcse"``, each of shape ``draws.shape[2:]``.

    References
    ----------
    .. [1] Vehtari et al. (2021), see :mod:`prsr.diagnostics`.

    Examples
    --------
    A quantity that never changes has R-hat 1 and no Monte Carlo error; chains
    stuck at different values have R-hat infinity:

    >>> import numpy as np
    >>> s = summary(np.zeros((4, 100)))
    >>> float(s["rhat"]), float(s["ess"]), float(s["mcse"])
    (1.0, 400.0, 0.0)
    >>> float(split_rhat([[0.0] * 50, [1.0] * 50]))
    inf
    """
    x = _check_draws(draws)
    shape = x.shape[2:]
    flat = np.ascontiguousarray(x.reshape(x.shape[0], x.shape[1], -1))
    out = _summarize_columns(flat)
    return {
        "rhat": out[:, 0].reshape(shape),
        "ess": out[:, 1].reshape(shape),
        "mcse": out[:, 2].reshape(shape),
    }


def split_rhat(draws) -> np.ndarray:
    """Rank-normalised split R-hat (max of bulk and tail) of every quantity.

    Parameters
    ----------
    draws : array_like of shape (chains, draws, ...)

    Returns
    -------
    ndarray of shape ``draws.shape[2:]``
        Values near 1 (say <= 1.01) indicate that the chains agree.

    >>> import numpy as np
    >>> x = np.random.default_rng(0).normal(size=(4, 1000))
    >>> bool(abs(split_rhat(x) - 1.0) < 0.01)
    True
    """
    return summary(draws)["rhat"]


def ess_bulk(draws) -> np.ndarray:
    """Bulk effective sample size (rank-normalised split chains) of every quantity.

    >>> import numpy as np
    >>> x = np.random.default_rng(0).normal(size=(4, 1000))   # independent draws
    >>> bool(3000 < ess_bulk(x) < 5000)
    True
    """
    return summary(draws)["ess"]


def mcse_mean(draws) -> np.ndarray:
    """Monte Carlo standard error of the mean of every quantity: sd / sqrt(ESS of the mean).

    >>> import numpy as np
    >>> x = np.random.default_rng(0).normal(size=(4, 2500))   # sd 1, 10000 draws
    >>> bool(0.009 < mcse_mean(x) < 0.011)
    True
    """
    return summary(draws)["mcse"]
