"""Effective sample size of many quantities at once, in numpy (private).

Geyer's initial monotone sequence on split chains, the estimator of
:func:`prsr.inference._diagnostic_kernels.chain_ess` (Vehtari et al. 2021, and
ArviZ), vectorised over the quantities: the first autocovariances come from matrix
products of chain segments (:func:`lag_sums`, one pass over the draws for 20 lags,
then 40 for the quantities whose sequence has not ended), one ``scipy.fft`` per block
gives every lag of the rest, and the truncation and the monotone step are array
operations.  The sampler's diagnostics run here, so that a fresh
process compiles no numba code for them (docs/benchmarks.md: the numba
diagnostics cost about 6 s of compilation before the first decision).
"""

from __future__ import annotations

import numpy as np
import scipy.fft

# Quantities per FFT block: large enough to amortise the calls, small enough that a
# block of 4 x 4000 draws stays in a few MB of cache-friendly memory.
_BLOCK = 32


def chain_means(x: np.ndarray) -> np.ndarray:
    """Means over the last axis, exactly the value for a chain that never moved."""
    means = x.mean(axis=-1)
    still = (x == x[..., :1]).all(axis=-1)
    return np.where(still, x[..., 0], means)


def _autocov(centered: np.ndarray) -> np.ndarray:
    """Chain-averaged biased autocovariance at every lag of centred chains (..., M, N).

    The inverse transform is linear, so the chains' power spectra are averaged
    first and transformed back once per quantity.
    """
    n = centered.shape[-1]
    size = scipy.fft.next_fast_len(2 * n - 1, real=True)
    f = scipy.fft.rfft(centered, n=size, axis=-1)
    power = (f.real**2 + f.imag**2).mean(axis=-2)
    return scipy.fft.irfft(power, n=size, axis=-1)[..., :n] / n


def geyer_ess(
    acov0: np.ndarray, acov: np.ndarray, between: np.ndarray, m: int, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """ESS of split chains from their chain-averaged autocovariances.

    ``acov0`` (Q,) the lag-0 autocovariance (biased), ``acov`` (Q, L) the lags
    0..L-1 (lag 0 unused; L <= N), ``between`` (Q,) the variance of the chain
    means (ddof 1, 0 for one chain), ``m`` chains of ``n`` draws.  Zero
    variance within and between: ESS M N; constant chains that differ: M / 2.

    Returns the ESS and whether it is *resolved*: Geyer's sequence ended
    within the L lags given (an unresolved ESS needs more lags).
    """
    q, lags = acov.shape
    total = m * n
    mean_var = acov0 * n / (n - 1.0)
    var_plus = mean_var * (n - 1.0) / n + between
    out = np.full(q, float(total))
    out[(var_plus != 0.0) & (mean_var == 0.0)] = m / 2.0
    resolved = np.ones(q, dtype=bool)
    live = np.flatnonzero((var_plus != 0.0) & (mean_var != 0.0))
    if live.size == 0:
        return out, resolved
    mv = mean_var[live, None]
    vp = var_plus[live, None]
    rho_hat = 1.0 - (mv - acov[live]) / vp  # rho_hat[:, t], t >= 1
    # Pairs k = 0, 1, ...: (rho_0 = 1, rho_1), (rho_2, rho_3), ...; pair k >= 1 is
    # examined while 2k - 1 < N - 3 and every earlier pair sum is positive.
    valid = max((n - 3) // 2, 0)  # pairs 1..valid may be examined
    have = min(valid, (lags - 2) // 2)  # pairs 1..have are within the lags given
    stop = 2 * have + 2
    pairs = np.concatenate(
        [1.0 + rho_hat[:, 1:2], rho_hat[:, 2:stop:2] + rho_hat[:, 3:stop:2]], axis=1
    )
    nonpos = pairs <= 0.0
    ended = nonpos.any(axis=1)
    first = np.where(ended, nonpos.argmax(axis=1), have + 1)
    resolved[live] = ended | (have == valid)
    k_star = np.minimum(first, have)  # pairs examined
    rows = np.arange(live.size)
    last = pairs[rows, k_star]
    rho_even = np.where(k_star >= 1, rho_hat[rows, np.maximum(2 * k_star, 1)], 1.0)
    # The monotone step: pair sums 0..k* - 1 become their running minimum.
    running = np.minimum.accumulate(pairs, axis=1)
    head = np.where(np.arange(pairs.shape[1]) < k_star[:, None], running, 0.0).sum(axis=1)
    assigned = (k_star >= 1) & (last >= 0.0)
    tail = np.where((rho_even > 0.0) | assigned, rho_even, 0.0)
    tail = np.where(2 * k_star < n, tail, 0.0)
    tau = np.maximum(-1.0 + 2.0 * head + tail, 1.0 / np.log10(total))
    out[live] = total / tau
    return out, resolved


#: Lags computed directly by :func:`lag_sums`, in stages (each over the quantities
#: whose sequence has not ended), before the FFT of the rest: most edges of a sampler
#: run decorrelate within a few sweeps (a stacked 40-box wall: 3 in 4 edges within 20
#: lags, 97 in 100 within 40).
_DIRECT_LAGS = (20, 40)


def lag_sums(centered: np.ndarray, lags: int) -> np.ndarray:
    """Lagged products summed over draws and chains, ``(Q, M, N) -> (Q, lags)``.

    ``out[q, t]`` is the sum over chains m and draws k of
    ``centered[q, m, k] * centered[q, m, k + t]``, for t < lags <= N.  Each chain
    (zero-padded to whole segments) is cut into segments of ``lags`` draws: a pair at
    lag t lies in one segment or in two consecutive ones, so two matrix products per
    chain (BLAS) give the pairs of every lag at once, read off as diagonals.  Per
    chain rather than over all chains stacked, so that each product stays small (the
    callers run blocks of quantities on threads of their own).
    """
    q, m, n = centered.shape
    s = -(-n // lags)
    if s * lags != n:  # zero draws add nothing to any sum
        padded = np.zeros((q, m, s * lags))
        padded[..., :n] = centered
        centered = padded
    a = centered.reshape(q, m, s, lags)
    at = a.swapaxes(2, 3)
    same = np.matmul(at, a).sum(axis=1)  # [i, j]: draws i and j of one segment
    out = np.empty((q, lags))
    for t in range(lags):
        out[:, t] = np.trace(same, offset=t, axis1=1, axis2=2)
    if s > 1:
        # [i, j]: draw i of a segment and draw j of the next, lag lags + j - i
        nxt = np.matmul(at[:, :, :, :-1], a[:, :, 1:]).sum(axis=1)
        for t in range(1, lags):
            out[:, t] += np.trace(nxt, offset=t - lags, axis1=1, axis2=2)
    return out


def centered_ess(centered: np.ndarray, means: np.ndarray) -> np.ndarray:
    """ESS of split chains given as deviations from their chain means, (Q, M, N), (Q, M).

    A chain that never moved must have deviations exactly 0 (see :func:`chain_means`).
    """
    q, m, n = centered.shape
    between = means.var(axis=1, ddof=1) if m > 1 else np.zeros(q)
    ess = np.empty(q)
    todo = np.arange(q)
    acov0 = None
    for lags in _DIRECT_LAGS:
        lags = min(lags, n)
        rows = centered if todo.size == q else centered[todo]
        acov = lag_sums(rows, lags) / n / m
        if acov0 is None:
            acov0 = acov[:, 0]
        got, resolved = geyer_ess(acov0[todo], acov, between[todo], m, n)
        ess[todo[resolved]] = got[resolved]
        todo = todo[~resolved]
        if todo.size == 0 or lags == n:
            return ess
    for a in range(0, todo.size, _BLOCK):
        idx = todo[a : a + _BLOCK]
        ess[idx] = geyer_ess(acov0[idx], _autocov(centered[idx]), between[idx], m, n)[0]
    return ess


def split_ess(x: np.ndarray) -> np.ndarray:
    """ESS of already split chains ``x`` (Q, M, N), one value per quantity."""
    means = chain_means(x)
    return centered_ess(x - means[..., None], means)


def split_halves(x: np.ndarray) -> np.ndarray:
    """(..., C, D) -> (..., 2C, D // 2): first and last halves of every chain."""
    d = x.shape[-1]
    half = d // 2
    if d % 2 == 0:  # no middle draw to drop: a view of a contiguous x
        return x.reshape(*x.shape[:-1], 2, half).reshape(*x.shape[:-2], 2 * x.shape[-2], half)
    out = np.stack([x[..., :half], x[..., d - half :]], axis=-2)
    return out.reshape(*x.shape[:-2], 2 * x.shape[-2], half)
