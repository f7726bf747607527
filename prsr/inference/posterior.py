"""Posterior summaries over consistent worlds, shared by every inference method."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Posterior:
    """What inference returns, whatever the method.

    Attributes
    ----------
    marginals : ndarray of shape (n, n)
        ``marginals[i, j]`` = posterior probability that object i supports object j,
        given the priors ``P`` and transitivity; diagonal 0.
    method : str
        ``"exact"``, ``"mcmc"`` or ``"rejection"``.
    log_normalizer : float or None
        Exact methods: log of the sum of the Eq. 8 weights over consistent worlds
        (the log of 1/alpha in Eq. 9). None for samplers.
    num_worlds : int or None
        Number of consistent worlds enumerated (exact), or draws kept (samplers).
    diagnostics : dict
        Sampler diagnostics (``"rhat"``, ``"ess"``, ``"mcse"`` of shape (n, n), ...).
    prob_best : ndarray of shape (n,) or None
        ``prob_best[j]`` = posterior probability that removing object j first costs
        no more than removing any other object would, i.e. that the cost of j (the
        number of objects j supports) is the minimum of the costs of all n objects
        in the world.  Ties count for every tied object, so the values sum to at
        least 1 (to exactly 1 only when the best object of every world is unique).
        None when the method does not compute it.
    prob_zero_cost : ndarray of shape (n,) or None
        ``prob_zero_cost[j]`` = posterior probability that object j supports no
        other object (removing it first disturbs nothing).  Never above
        ``prob_best[j]``.
    expected_cost_mcse : ndarray of shape (n,) or None
        Monte Carlo standard error of each expected cost (samplers); None for
        exact inference, whose expected costs carry no Monte Carlo error.
    margin_mcse : float or None
        Monte Carlo standard error of :attr:`margin` (samplers: from the draws of
        the difference of the two costs, so their correlation counts); None for
        exact inference or n = 1.

    Examples
    --------
    Box 0 surely supports box 1: box 1 is best in every world.

    >>> from prsr import exact_posterior
    >>> post = exact_posterior([[0, 1.0], [0.0, 0]])
    >>> post.prob_best.tolist(), post.prob_zero_cost.tolist(), post.margin
    ([0.0, 1.0], [0.0, 1.0], 1.0)
    """

    marginals: np.ndarray
    method: str
    log_normalizer: float | None = None
    num_worlds: int | None = None
    diagnostics: dict = field(default_factory=dict)
    prob_best: np.ndarray | None = None
    prob_zero_cost: np.ndarray | None = None
    expected_cost_mcse: np.ndarray | None = None
    margin_mcse: float | None = None

    @property
    def n(self) -> int:
        """Number of objects."""
        return int(self.marginals.shape[0])

    @property
    def expected_costs(self) -> np.ndarray:
        """Expected cost of removing each object first, shape (n,).

        Eq. 13 through linearity of expectation: EC_j = sum_y P(SUPP(j, y)).
        """
        return self.marginals.sum(axis=1)

    @property
    def best_two(self) -> tuple[int, int | None]:
        """Indices of the minimum expected cost and of the next one (None when n = 1).

        Both by :func:`argmin_cost` (ties: lowest index).
        """
        return best_two(self.expected_costs)

    @property
    def margin(self) -> float | None:
        """Expected cost of the runner-up minus that of the best object (>= 0; None if n = 1)."""
        best, second = self.best_two
        if second is None:
            return None
        ec = self.expected_costs
        return float(ec[second] - ec[best])


def argmin_cost(expected_costs, rtol: float = 1e-9, atol: float = 1e-12) -> int:
    """Index of the minimum expected cost; ties go to the lowest index.

    Costs within ``atol + rtol * |min|`` of the minimum count as tied, so
    rounding noise cannot flip the choice between equally good boxes.

    >>> argmin_cost([1.0, 0.5, 0.5 + 1e-15])
    1
    """
    ec = np.asarray(expected_costs, dtype=np.float64)
    best = ec.min()
    return int(np.flatnonzero(ec <= best + atol + rtol * abs(best))[0])


def best_two(expected_costs) -> tuple[int, int | None]:
    """The object of minimum expected cost and the runner-up (None when there is one object).

    >>> best_two([1.0, 0.5, 0.7])
    (1, 2)
    """
    ec = np.asarray(expected_costs, dtype=np.float64)
    best = argmin_cost(ec)
    if ec.size < 2:
        return best, None
    rest = ec.copy()
    rest[best] = np.inf
    return best, argmin_cost(rest)
