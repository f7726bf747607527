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
    """

    marginals: np.ndarray
    method: str
    log_normalizer: float | None = None
    num_worlds: int | None = None
    diagnostics: dict = field(default_factory=dict)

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

    @classmethod
    def from_posterior(cls, posterior: Posterior) -> Decision:
        ec = posterior.expected_costs
        return cls(
            action=argmin_cost(ec), expected_costs=ec, posterior=posterior, method=posterior.method
        )
