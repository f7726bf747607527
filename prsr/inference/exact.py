r"""Exact inference over all consistent worlds (the paper's section III.C and IV).

The posterior over worlds is Eq. 8 restricted to consistent worlds and
renormalised (Eq. 9-10).  :func:`exact_posterior` sums it without storing the
worlds, up to n = 8 (642,779,354 worlds); :func:`payoff_matrix` builds the
paper's Table II explicitly for small n.

.. math::

    EC(A_j) = \sum_i P(w_i^c)\, c_{ij} = \sum_{y \ne j} P(\mathrm{SUPP}(j, y))

by linearity of expectation, so expected costs follow from the marginals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_probability_matrix
from ..exceptions import PrsrError, TooLargeError
from . import _exact_kernels as K
from .model import check_hard_evidence, edge_log_factors
from .posterior import Posterior
from .worlds import (
    _LOWBIT,
    MAX_MATERIALISE_N,
    consistent_worlds,
    count_consistent_worlds,
    enumerate_states,
    factor_tables,
)

#: Largest n for exact marginals.
MAX_EXACT_N = K.MAX_N


def _scaled_factors(P):
    """Edge factors divided by their larger value, so products stay in [0, 1].

    Returns the scaled (on, off) factors and the log of the total scale.
    """
    log_on, log_off = edge_log_factors(P)
    top = np.maximum(log_on, log_off)
    on = np.exp(log_on - top)
    off = np.exp(log_off - top)
    np.fill_diagonal(on, 1.0)
    np.fill_diagonal(off, 1.0)
    return on, off, float(top.sum())


def exact_posterior(P) -> Posterior:
    """Exact posterior marginals of the support relations.

    Parameters
    ----------
    P : array_like of shape (n, n)
        ``P[i, j]`` = prior probability that object i supports object j (the
        classifier's estimate); the diagonal is ignored.  Entries 0 and 1 are hard
        evidence.  ``n <= 8``.

    Returns
    -------
    Posterior
        ``marginals[i, j]`` = P(SUPP(i, j) | transitivity), ``expected_costs``
        (Eq. 13), ``log_normalizer`` = log of the sum of Eq. 8 over consistent
        worlds (1 / alpha of Eq. 9), ``num_worlds`` = number of consistent worlds,
        and, summed over the same worlds, ``prob_best`` (P(the cost of j is the
        minimum over all objects), ties counting for every tied object) and
        ``prob_zero_cost`` (P(j supports nothing)).

    Raises
    ------
    TooLargeError
        If n > 8; use ``prsr.sample_posterior`` (MCMC) instead.
    InconsistentEvidenceError
        If hard 0/1 entries of P leave no consistent world.

    References
    ----------
    Mojtahedzadeh et al., ICRA 2014, section III.B-C (Eq. 8-10) and IV (Eq. 13).

    Examples
    --------
    Two objects: the four worlds are all consistent, so the marginals are the priors.

    >>> post = exact_posterior([[0, 0.3], [0.6, 0]])
    >>> post.marginals.round(6)
    array([[0. , 0.3],
           [0.6, 0. ]])
    >>> post.expected_costs.round(6)
    array([0.3, 0.6])
    """
    P = check_probability_matrix(P)
    n = P.shape[0]
    if n > MAX_EXACT_N:
        raise TooLargeError(
            f"exact inference enumerates every consistent world and stops at n = {MAX_EXACT_N} "
            f"(642,779,354 worlds); got n = {n}. Use method='mcmc' "
            "(prsr.sample_posterior) for larger sets."
        )
    check_hard_evidence(P)
    if n == 1:
        return Posterior(
            marginals=np.zeros((1, 1)),
            method="exact",
            log_normalizer=0.0,
            num_worlds=1,
            prob_best=np.ones(1),
            prob_zero_cost=np.ones(1),
        )
    on, off, log_scale = _scaled_factors(P)
    tin, tout = factor_tables(on, off)
    states, weights = enumerate_states(n - 2, tin, tout)
    Z, M, B, Z0 = K.final_pass(states, weights, n, tin, tout, _LOWBIT)
    if not Z > 0.0:
        raise PrsrError(
            "exact inference underflowed: every consistent world has probability below 1e-308 "
            "relative to the most likely assignment. Clip P away from 0 and 1 "
            "(e.g. np.clip(P, 1e-6, 1 - 1e-6))."
        )
    marg = M / Z
    np.fill_diagonal(marg, 0.0)
    np.clip(marg, 0.0, 1.0, out=marg)
    return Posterior(
        marginals=marg,
        method="exact",
        log_normalizer=float(np.log(Z) + log_scale),
        num_worlds=count_consistent_worlds(n),
        prob_best=np.clip(B / Z, 0.0, 1.0),
        prob_zero_cost=np.clip(Z0 / Z, 0.0, 1.0),
    )


@dataclass(frozen=True)
class PayoffMatrix:
    """The paper's Table II: consistent worlds, their probabilities and action costs.

    Attributes
    ----------
    worlds : ndarray of shape (q', n, n), bool
        ``worlds[w, i, j]`` = object i supports object j in world w.
    probabilities : ndarray of shape (q',)
        P(w) normalised over the consistent worlds (Eq. 9-10).
    costs : ndarray of shape (q', n), int
        ``costs[w, j]`` = number of objects that j supports in world w (Eq. 11).
    """

    worlds: np.ndarray
    probabilities: np.ndarray
    costs: np.ndarray

    @property
    def expected_costs(self) -> np.ndarray:
        """Eq. 13: ``probabilities @ costs``, shape (n,)."""
        return self.probabilities @ self.costs

    @property
    def action(self) -> int:
        """Eq. 12: the action of minimum expected cost (ties: lowest index)."""
        from .posterior import argmin_cost

        return argmin_cost(self.expected_costs)


def payoff_matrix(P) -> PayoffMatrix:
    """Build the explicit payoff matrix (Table II) of a small problem.

    Parameters
    ----------
    P : array_like of shape (n, n)
        ``P[i, j]`` = prior probability that object i supports object j; n <= 7.

    Returns
    -------
    PayoffMatrix
        Every consistent world (including those of probability 0 under hard
        evidence) with its probability and the cost of each action.

    Examples
    --------
    >>> pm = payoff_matrix(np.full((3, 3), 0.5))
    >>> pm.worlds.shape, float(pm.probabilities.sum())
    ((29, 3, 3), 1.0)
    """
    P = check_probability_matrix(P)
    n = P.shape[0]
    if n > MAX_MATERIALISE_N:
        raise TooLargeError(
            f"payoff_matrix stores every consistent world and stops at n = {MAX_MATERIALISE_N}; "
            f"got n = {n}. Use exact_posterior(P) (n <= 8) for expected costs."
        )
    check_hard_evidence(P)
    worlds = consistent_worlds(n)
    log_on, log_off = edge_log_factors(P)
    offdiag = ~np.eye(n, dtype=bool)
    logw = np.where(worlds, log_on, log_off)[:, offdiag].sum(axis=1)
    w = np.exp(logw - logw.max())
    probs = w / w.sum()
    costs = worlds.sum(axis=2).astype(np.int64)
    return PayoffMatrix(worlds=worlds, probabilities=probs, costs=costs)
