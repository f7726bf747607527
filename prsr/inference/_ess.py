"""Effective sample size of many quantities at once, in numpy (private).

Geyer's initial monotone sequence on split chains, the estimator of
:func:`prsr.inference._diagnostic_kernels.chain_ess` (Vehtari et al. 2021, and
ArviZ), vectorised over the quantities: the first autocovariances come from matrix
products of chain segments (:func:`lag_block`, 16 lags at a time up to 80, each block
for the quantities whose sequence has not ended), one ``scipy.fft`` per block of
quantities gives every lag of the rest, and the truncation and the monotone step are array
operations.  The sampler's diagnostics run here, so that a fresh
process compiles no numba code for them (docs/benchmarks.md: the numba
diagnostics cost about 6 s of compilation before the first decision).
"""

from __future__ import annotations

import functools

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


#: Lags computed directly, a block of _LAG_BLOCK at a time over the quantities whose
#: sequence has not ended, for up to _DIRECT_BLOCKS blocks before the FFT of the rest:
#: most edges of a sampler run decorrelate within a few sweeps (a stacked 40-box wall: 3
#: in 4 edges within 20 lags, 97 in 100 within 40).
_LAG_BLOCK = 16
_DIRECT_BLOCKS = 5


def _segments(centered: np.ndarray, lags: int) -> np.ndarray:
    """Chains (Q, M, N) cut into segments of ``lags`` draws, (Q, M, S, lags); the last
    zero-padded (zero draws add nothing to any sum)."""
    q, m, n = centered.shape
    s = -(-n // lags)
    if s * lags != n:
        padded = np.zeros((q, m, s * lags))
        padded[..., :n] = centered
        centered = padded
    return centered.reshape(q, m, s, lags)


def _diagonal_sums(seg: np.ndarray, d: int) -> np.ndarray:
    """Pairs of draws ``d`` segments apart, summed by lag: (Q, M, S, L) -> (Q, 2 L - 1),
    column L - 1 + r the pairs at lag d L + r (r from 1 - L to L - 1).

    One matrix product per chain (BLAS) sums draw i of every segment times draw j of the
    segment d further; its diagonal j - i = r holds the pairs at lag d L + r.
    """
    q, _, s, lags = seg.shape
    if d >= s:
        return np.zeros((q, 2 * lags - 1))
    prod = np.matmul(seg[:, :, : s - d].swapaxes(2, 3), seg[:, :, d:]).sum(axis=1)
    return prod.reshape(q, lags * lags) @ _diagonals(lags)


@functools.cache
def _diagonals(lags: int) -> np.ndarray:
    """(L L, 2 L - 1) 0/1 matrix: entry (i, j) of an L x L matrix, flattened, to column
    L - 1 + j - i, so that a product with it sums each diagonal of the matrix."""
    i, j = np.divmod(np.arange(lags * lags), lags)
    out = np.zeros((lags * lags, 2 * lags - 1))
    out[np.arange(lags * lags), lags - 1 + j - i] = 1.0
    return out


def lag_block(seg: np.ndarray, d: int, here=None, after=None):
    """Lags d L .. d L + L - 1 of segments ``seg`` (:func:`_segments`), summed over draws
    and chains, (Q, L); with the diagonal sums at d and d + 1 (``here`` and ``after``:
    given or computed), so that the next block computes only those at d + 2.

    ``out[q, t]`` is the sum over chains m and draws k of ``x[q, m, k] * x[q, m, k + d L
    + t]``: a pair at that lag lies in segments d or d + 1 apart, so the diagonal sums of
    those two offsets give every lag of the block at once.  Per chain rather than over
    all chains stacked, so that each product stays small.
    """
    lags = seg.shape[-1]
    here = _diagonal_sums(seg, d) if here is None else here
    after = _diagonal_sums(seg, d + 1) if after is None else after
    out = here[:, lags - 1 :].copy()
    out[:, 1:] += after[:, : lags - 1]
    return out, after


def centered_ess(centered: np.ndarray, means: np.ndarray) -> np.ndarray:
    """ESS of split chains given as deviations from their chain means, (Q, M, N), (Q, M).

    A chain that never moved must have deviations exactly 0 (see :func:`chain_means`).
    The lags come a block at a time (:func:`lag_block`), each only for the quantities
    whose Geyer sequence has not ended; block d reuses the diagonal sums at d of the
    block before, so each costs one product per chain.
    """
    q, m, n = centered.shape
    between = means.var(axis=1, ddof=1) if m > 1 else np.zeros(q)
    ess = np.empty(q)
    lags = min(_LAG_BLOCK, n)
    seg = _segments(centered, lags)
    todo = np.arange(q)
    acov = np.zeros((q, 0))
    after = None
    for d in range(_DIRECT_BLOCKS):
        block, after = lag_block(seg, d, None if d == 0 else after)
        acov = np.concatenate([acov, block / n / m], axis=1)[:, :n]
        got, resolved = geyer_ess(acov[:, 0], acov, between[todo], m, n)
        ess[todo[resolved]] = got[resolved]
        if resolved.all() or acov.shape[1] == n:
            return ess
        todo, seg, acov, after = (a[~resolved] for a in (todo, seg, acov, after))
    acov0 = acov[:, 0]
    for a in range(0, todo.size, _BLOCK):
        idx = todo[a : a + _BLOCK]
        rows = slice(a, a + _BLOCK)
        ess[idx] = geyer_ess(acov0[rows], _autocov(centered[idx]), between[idx], m, n)[0]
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
