"""Fill numba's on-disk cache ahead of the first decision (private).

``make`` runs ``python -m prsr.inference._warmup`` right after installing, so that the
first ``prsr demo`` or ``prsr.decide`` of a fresh checkout loads compiled
kernels instead of compiling them (docs/benchmarks.md gives both times).
"""

from __future__ import annotations

import time
import warnings

import numpy as np


def lookahead_matrix(n: int = 8) -> np.ndarray:
    """A small P on which the sampler reinserts with the look-ahead
    (:func:`prsr.inference._mcmc_kernels.lookahead_pays`): each box likely supports the
    next two, every other pair unlikely, so likely paths force unlikely supports."""
    P = np.full((n, n), 0.01)
    np.fill_diagonal(P, 0.0)
    for i in range(n):
        P[i, i + 1 : i + 3] = 0.9
    return P


def warm_caches() -> float:
    """Compile (or load) the kernels of exact inference and of the sampler, its
    diagnostics and both specialisations of its reinsertions (with the look-ahead and
    without) included: a first decision afterwards compiles nothing.

    Returns the seconds it took.
    """
    from ..exceptions import ConvergenceWarning
    from ._compile_ahead import wait
    from .exact import exact_posterior
    from .mcmc import sample_posterior

    start = time.perf_counter()
    P = np.full((5, 5), 0.3)
    np.fill_diagonal(P, 0.0)
    exact_posterior(P)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        # thin=1: one round, the same kernels compiled (the adaptive rounds ran for seconds)
        for Q in (P, lookahead_matrix()):
            sample_posterior(Q, num_samples=20, num_warmup=5, thin=1, random_state=0)
    wait()  # the kernels compiled ahead in a second process, if any, are in the cache
    return time.perf_counter() - start


if __name__ == "__main__":  # pragma: no cover
    print(f"prsr: numba kernels compiled and cached in {warm_caches():.1f} s")
