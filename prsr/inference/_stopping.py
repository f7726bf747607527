"""When an adaptive run of the sampler is done: R-hat, the MCSE target, and the noise of
R-hat over few draws, which no thinning lowers."""

from __future__ import annotations

import math

import numpy as np
from scipy.special import fdtri


def rhat_noise(draws: int, num_chains: int, edges: int, passing: float = 0.99) -> float:
    """The split R-hat that independent draws keep to on all ``edges`` edges with
    probability ``passing``: sqrt((L - 1) / L + F / L), with ``F`` the matching quantile
    of the F(M - 1, M (L - 1)) law of between- over within-chain variance, M = 2
    ``num_chains`` split chains of L = ``draws`` // 2; the bulk and the folded R-hat
    count as two tests per edge.  About 1 + 2 / draws at ``passing`` 0.99.

    >>> round(rhat_noise(20, 4, 12), 3), round(rhat_noise(4000, 4, 650), 4)
    (1.157, 1.001)
    >>> round(rhat_noise(20, 4, 12, passing=0.5), 3)  # the typical largest R-hat
    1.068
    """
    L, M = draws // 2, 2 * num_chains
    if L < 2:
        return math.inf
    exceed = -math.expm1(math.log(passing) / (2 * max(edges, 1)))  # per test
    f = float(fdtri(M - 1, M * (L - 1), 1.0 - exceed))
    return math.sqrt((L - 1) / L + f / L)


def too_few_draws(max_rhat, draws: int, num_chains: int, edges: int, threshold) -> bool:
    """Whether an R-hat above ``threshold`` is the noise of too few draws: independent
    draws would fail it too, 9 times in 10 (:func:`rhat_noise` at ``passing`` 0.1 above
    it), and ``max_rhat`` lies within their scatter (at ``passing`` 0.99).  Where a
    rerun would pass more often, the run goes on as before (doubling, then passing).

    >>> too_few_draws(1.03, 20, 4, 12, 1.01), too_few_draws(1.03, 100, 4, 12, 1.01)
    (True, False)
    """
    hopeless = rhat_noise(draws, num_chains, edges, passing=0.1) > threshold
    return hopeless and max_rhat <= rhat_noise(draws, num_chains, edges)


def few_draws_message(max_rhat, draws: int, num_chains: int, n: int, threshold) -> str:
    """What a run of ``n`` objects whose largest R-hat is :func:`too_few_draws` warns, with
    the draws per chain for which independent draws pass ``threshold`` (99 %); else ""."""
    edges = n * (n - 1)
    if not too_few_draws(max_rhat, draws, num_chains, edges, threshold):
        return ""
    need = draws
    while rhat_noise(need, num_chains, edges) > threshold:
        need = int(need * 1.25) + 2
    return (
        f"too few draws to confirm convergence: the largest split R-hat, {max_rhat:.4g} > "
        f"{threshold}, is within the {rhat_noise(draws, num_chains, edges):.4g} that {draws} "
        f"independent draws per chain scatter to, which no thinning lowers. Increase "
        f"num_samples (now {draws}) to about {need} or more"
    )


def adaptive_done(stats, draws, num_chains, target_mcse, spent, threshold, held_all=True) -> bool:
    """Whether an adaptive run whose off-diagonal ``stats`` (R-hat, ESS, MCSE; ESS and MCSE
    NaN when only R-hat was read) come from ``draws`` per chain is done: every R-hat
    passes ``threshold`` and the work budget is ``spent``, or the MCSE target is met, or
    thinning cannot help (the ESS of every edge that misses it is half the draws held).
    R-hat that fails from :func:`too_few_draws` (a run of a few dozen draws) also ends
    the run once it holds all its draws (``held_all``; a round sized to R-hat may hold
    fewer until the next completes them): thinning cannot lower that noise, and
    rerolling until one round passes by chance doubles the run each time (such runs used
    to thin on to ``max_sweeps``: 8.8 s for 4 boxes and 20 draws against 0.12 s for the
    default 8000); the run then warns.

    >>> stats = np.tile([[1.002, 80.0, 0.05]], (12, 1))  # 12 edges (4 objects)
    >>> stats[0, 0] = 1.03
    >>> adaptive_done(stats, 20, 4, 0.005, False, 1.01)  # within the noise of 20 draws
    True
    >>> adaptive_done(stats, 2000, 4, 0.005, True, 1.01)  # 2000 draws: it failed
    False
    """
    rhat = stats[:, 0]
    if np.any(rhat > threshold):
        noise = too_few_draws(float(np.max(rhat)), draws, num_chains, len(stats), threshold)
        return held_all and noise
    short = stats[:, 2] > target_mcse
    half = 0.5 * num_chains * draws  # thinning cannot push the ESS above the draws held
    return spent or not short.any() or bool(np.all(stats[short, 1] >= half))
