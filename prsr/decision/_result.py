"""The result types of a decision: :class:`Decision`, and the recommended maker's
:class:`RecommendedDecision` with its evidence."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..inference.posterior import Posterior, argmin_cost, best_two

#: A decision is a close call when the runner-up's expected cost is within this many
#: boxes of the chosen one's (or within two Monte Carlo standard errors of the margin).
CLOSE_MARGIN = 0.05


@dataclass(frozen=True)
class Decision:
    """Which object to remove first: what :func:`prsr.decide` and every decision maker return.

    The paper's decision (Eq. 12) removes the object of minimum expected cost; the
    baselines of :mod:`prsr.decision.policies` choose by other rules and fill only
    the fields they have.

    Attributes
    ----------
    action : int
        Index of the object to remove first (ties: lowest index).  Also
        :attr:`index` (the name the decision makers' ``Choice`` used).
    expected_costs : ndarray of shape (n,) or None
        The costs that were minimised, where there are any (Eq. 13 for the
        posterior; the row sums of P for the independent baseline; the true costs
        for the oracle).
    posterior : Posterior or None
        The posterior the decision came from (None for the baselines).
    method : str or None
        The inference method that produced the posterior (``"exact"``, ``"mcmc"``,
        ``"pyro"``), as :func:`prsr.decide` chose it for ``method="auto"``.
    P : ndarray of shape (n, n) or None
        The support probabilities the decision was made from (``P[i, j]`` = P(i
        supports j)), where a decision maker read them.
    """

    action: int
    expected_costs: np.ndarray | None = None
    posterior: Posterior | None = None
    method: str | None = None
    P: np.ndarray | None = None

    @property
    def index(self) -> int:
        """:attr:`action` under the name the decision makers' results used (``Choice.index``)."""
        return self.action

    @property
    def diagnostics(self) -> dict:
        """The posterior's sampler diagnostics (empty for exact inference or no posterior)."""
        return {} if self.posterior is None else self.posterior.diagnostics

    @property
    def prob_best(self) -> np.ndarray | None:
        """Per object, P(it is a best first removal); see :attr:`Posterior.prob_best`."""
        return None if self.posterior is None else self.posterior.prob_best

    @property
    def prob_zero_cost(self) -> np.ndarray | None:
        """Per object, P(it supports nothing); see :attr:`Posterior.prob_zero_cost`."""
        return None if self.posterior is None else self.posterior.prob_zero_cost

    @property
    def expected_cost_mcse(self) -> np.ndarray | None:
        """Monte Carlo standard error of each expected cost (None for exact inference)."""
        return None if self.posterior is None else self.posterior.expected_cost_mcse

    @property
    def prob_chosen_best(self) -> float | None:
        """Probability that the chosen object is a best first removal (None if not computed)."""
        if self.prob_best is None:
            return None
        return float(self.prob_best[self.action])

    @property
    def runner_up(self) -> int | None:
        """Index of the second-lowest expected cost (None when n = 1 or without costs)."""
        if self.expected_costs is None:
            return None
        return best_two(self.expected_costs)[1]

    @property
    def margin(self) -> float | None:
        """Expected cost of :attr:`runner_up` minus that of :attr:`action` (None when n = 1)."""
        if self.posterior is not None:
            return self.posterior.margin
        second = self.runner_up
        if second is None:
            return None
        ec = np.asarray(self.expected_costs, dtype=np.float64)
        return float(ec[second] - ec[self.action])

    @property
    def margin_mcse(self) -> float | None:
        """Monte Carlo standard error of :attr:`margin` (None for exact inference)."""
        return None if self.posterior is None else self.posterior.margin_mcse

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
    def from_posterior(cls, posterior: Posterior, P=None) -> Decision:
        """The minimum-expected-cost decision of ``posterior`` (Eq. 12; ties: lowest index)."""
        ec = posterior.expected_costs
        return cls(
            action=argmin_cost(ec),
            expected_costs=ec,
            posterior=posterior,
            method=posterior.method,
            P=P,
        )


@dataclass(frozen=True)
class RecommendedDecision(Decision):
    """A :class:`prsr.Decision` of the recommended maker.

    ``expected_costs`` are the costs :math:`C_j` it minimised (unseen load
    included); ``posterior`` is the paper's posterior over consistent worlds of
    the detected boxes, after the hard factors; ``unseen_load`` the estimated
    undetected boxes on each detected box.  ``scores``: what the choice minimised,
    :math:`C_j + w m_j` on the candidates the removal check tested (inf on the
    others), :math:`C` without a check.  The runner-up and the margin are those of
    the scores (of :math:`C` where fewer than two are finite), so that a margin below
    0 is a tie sent to the higher box; ``prob_best`` and ``prob_zero_cost`` (of the
    posterior's own costs, without the unseen load) are None.  ``physics_movers``:
    the boxes the removal check saw move for each tested candidate (NaN where
    untested), or None without a check; ``removal_risk``: the learned risk of each
    tested candidate (NaN where untested), or None without a risk model.
    """

    scores: np.ndarray | None = None
    unseen_load: np.ndarray | None = None
    P: np.ndarray | None = None
    physics_movers: np.ndarray | None = None
    removal_risk: np.ndarray | None = None

    @property
    def prob_best(self):
        return None

    @property
    def prob_zero_cost(self):
        return None

    @property
    def expected_cost_mcse(self):
        mcse = self.posterior.expected_cost_mcse
        if mcse is None or self.unseen_load is None:
            return mcse
        # C_j = u_j + sum_y M[j, y] (1 + u_y): the draws' error on M, scaled
        return mcse * (1.0 + float(np.max(self.unseen_load, initial=0.0)))

    def _ranked(self) -> np.ndarray:
        """The scores, or C where fewer than two scores are finite (one tested box)."""
        costs = np.asarray(self.expected_costs, dtype=np.float64)
        if self.scores is None or np.isfinite(self.scores).sum() < 2:
            return costs
        return np.asarray(self.scores, dtype=np.float64)

    @property
    def runner_up(self):
        ranked = self._ranked()
        if len(ranked) < 2:
            return None
        rest = ranked.copy()
        rest[self.action] = np.inf
        return best_two(rest)[0]

    @property
    def margin(self):
        k = self.runner_up
        if k is None:
            return None
        ranked = self._ranked()
        return float(ranked[k] - ranked[self.action])

    @property
    def margin_mcse(self):
        mcse = self.expected_cost_mcse
        k = self.runner_up
        if mcse is None or k is None:
            return None
        return float(np.hypot(mcse[self.action], mcse[k]))
