"""Effective sample size of many quantities at once, in numpy (private).

Geyer's initial monotone sequence on split chains, the estimator of
:func:`prsr.inference._diagnostic_kernels.chain_ess` (Vehtari et al. 2021, and
ArviZ), vectorised over the quantities: the first autocovariances are summed
directly, in stages over the quantities whose sequence has not ended, one
``scipy.fft`` per block gives every lag of the rest, and the truncation and the
monotone step are array operations.  The sampler's diagnostics run here, so that a fresh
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


#: Lags summed directly, in stages, before the FFT of the quantities whose sequence goes
#: on: most edges of a sampler run decorrelate within a few sweeps, and each stage
#: sums only the quantities the earlier ones left unresolved.
_DIRECT_LAGS = (6, 12, 20)


def split_ess(x: np.ndarray) -> np.ndarray:
    """ESS of already split chains ``x`` (Q, M, N), one value per quantity."""
    q, m, n = x.shape
    means = chain_means(x)
    between = means.var(axis=1, ddof=1) if m > 1 else np.zeros(q)
    centered = x - means[..., None]
    acov0 = np.einsum("qmk,qmk->q", centered, centered) / n / m
    ess = np.empty(q)
    todo = np.arange(q)
    rows = centered
    acov = np.empty((q, max(_DIRECT_LAGS)))
    acov[:, 0] = acov0
    done_lags = 1
    for stop in _DIRECT_LAGS:
        stop = min(stop, n)
        for t in range(done_lags, stop):
            acov[todo, t] = np.einsum("qmk,qmk->q", rows[..., :-t], rows[..., t:]) / n / m
        done_lags = stop
        got, resolved = geyer_ess(acov0[todo], acov[todo, :stop], between[todo], m, n)
        ess[todo[resolved]] = got[resolved]
        todo = todo[~resolved]
        if todo.size == 0 or stop == n:
            return ess
        rows = rows[~resolved]
    for a in range(0, todo.size, _BLOCK):
        idx = todo[a : a + _BLOCK]
        ess[idx] = geyer_ess(acov0[idx], _autocov(centered[idx]), between[idx], m, n)[0]
    return ess


def split_halves(x: np.ndarray) -> np.ndarray:
    """(..., C, D) -> (..., 2C, D // 2): first and last halves of every chain."""
    half = x.shape[-1] // 2
    out = np.stack([x[..., :half], x[..., x.shape[-1] - half :]], axis=-2)
    return out.reshape(*x.shape[:-2], 2 * x.shape[-2], half)
