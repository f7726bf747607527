"""The paper-faithful reference: filter all 2^(n(n-1)) assignments (section III.B).

The paper enumerates every assignment of the m = n(n-1) support variables and
discards those that fail a path-consistency (transitivity) check.  That is
2^30 assignments at n = 6, so this module stops at n = 5.  It is kept as an
independent check of :mod:`prsr.worlds` and :mod:`prsr.exact` and as the
baseline of ``benchmarks/bench_exact.py``.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_positive_int, check_probability_matrix
from ..exceptions import TooLargeError
from . import _exact_kernels as K
from .model import edge_log_factors
from .worlds import states_as_worlds

#: Largest n the filter accepts (2^20 assignments).
MAX_FILTER_N = 5


def filtered_worlds(n: int) -> np.ndarray:
    """Consistent worlds found by testing every assignment, shape (q', n, n) bool.

    >>> filtered_worlds(3).shape
    (29, 3, 3)
    """
    n = check_positive_int(n, "n")
    if n > MAX_FILTER_N:
        raise TooLargeError(
            f"filtered_worlds tests all 2^(n(n-1)) assignments and stops at n = {MAX_FILTER_N}; "
            f"got n = {n} (2^{n * (n - 1)} assignments). Use prsr.consistent_worlds(n)."
        )
    pi, pj = np.nonzero(~np.eye(n, dtype=bool))
    pi = pi.astype(np.int64)
    pj = pj.astype(np.int64)
    count = K.filter_transitive_assignments(n, pi, pj, np.zeros(0, dtype=np.int64), False)
    states = np.empty(count, dtype=np.int64)
    K.filter_transitive_assignments(n, pi, pj, states, True)
    return states_as_worlds(states, n)


def filtered_posterior_marginals(P) -> tuple[np.ndarray, float]:
    """Marginals and log normaliser by the filter-then-weigh method of the paper (Eq. 8-10).

    ``P[i, j]`` is the probability that object i supports object j.

    Returns
    -------
    marginals : ndarray of shape (n, n)
    log_normalizer : float
    """
    P = check_probability_matrix(P)
    worlds = filtered_worlds(P.shape[0])
    log_on, log_off = edge_log_factors(P)
    off = ~np.eye(P.shape[0], dtype=bool)
    logw = np.where(worlds, log_on, log_off)[:, off].sum(axis=1)
    top = logw.max()
    w = np.exp(logw - top)
    Z = w.sum()
    marg = np.tensordot(w, worlds.astype(np.float64), axes=1) / Z
    return marg, float(np.log(Z) + top)
