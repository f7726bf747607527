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


#: A decision is a close call when the runner-up's expected cost is within this many
#: boxes of the chosen one's (or within two Monte Carlo standard errors of the margin).
CLOSE_MARGIN = 0.05


@dataclass(frozen=True)
class Decision:
    """The paper's decision (Eq. 12): remove the object with minimum expected cost.

    Attributes
    ----------
    action : int
        Index of the object to remove first (ties: lowest index).
    expected_costs : ndarray of shape (n,)
    posterior : Posterior
    method : str
        The inference method that produced the posterior.
    """

    action: int
    expected_costs: np.ndarray
    posterior: Posterior
    method: str

    @property
    def diagnostics(self) -> dict:
        """The posterior's sampler diagnostics (empty for exact inference)."""
        return self.posterior.diagnostics

    @property
    def prob_best(self) -> np.ndarray | None:
        """Per object, P(it is a best first removal); see :attr:`Posterior.prob_best`."""
        return self.posterior.prob_best

    @property
    def prob_zero_cost(self) -> np.ndarray | None:
        """Per object, P(it supports nothing); see :attr:`Posterior.prob_zero_cost`."""
        return self.posterior.prob_zero_cost

    @property
    def expected_cost_mcse(self) -> np.ndarray | None:
        """Monte Carlo standard error of each expected cost (None for exact inference)."""
        return self.posterior.expected_cost_mcse

    @property
    def prob_chosen_best(self) -> float | None:
        """Probability that the chosen object is a best first removal (None if not computed)."""
        if self.prob_best is None:
            return None
        return float(self.prob_best[self.action])

    @property
    def runner_up(self) -> int | None:
        """Index of the second-lowest expected cost (None when n = 1)."""
        return self.posterior.best_two[1]

    @property
    def margin(self) -> float | None:
        """Expected cost of :attr:`runner_up` minus that of :attr:`action` (None when n = 1)."""
        return self.posterior.margin

    @property
    def margin_mcse(self) -> float | None:
        """Monte Carlo standard error of :attr:`margin` (None for exact inference)."""
        return self.posterior.margin_mcse

    @property
    def is_close_call(self) -> bool:
        """Whether the choice hangs on which of two nearly equal objects wins.

        True when the margin is below :data:`CLOSE_MARGIN` expected boxes, or below
        twice its Monte Carlo standard error (the sampler cannot tell the two apart).

        >>> from prsr import decide
        >>> decide([[0, 0.5], [0.5, 0]]).is_close_call
        True
        >>> decide([[0, 0.9], [0.1, 0]]).is_close_call
        False
        """
        margin = self.margin
        if margin is None:
            return False
        mcse = self.margin_mcse
        return bool(margin < CLOSE_MARGIN or (mcse is not None and margin < 2.0 * mcse))

    @classmethod
    def from_posterior(cls, posterior: Posterior) -> Decision:
        ec = posterior.expected_costs
        return cls(
            action=argmin_cost(ec), expected_costs=ec, posterior=posterior, method=posterior.method
        )
