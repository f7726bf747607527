"""Paired comparisons of two decision makers on the same incomplete sets.

Two makers that choose in the same sets are compared set by set: the difference
of their losses (squared cost gaps, (DMC - MPC)^2, whose mean is the MSE(cost) of
Eq. 14) in each set.  :func:`paired_comparison` gives the mean difference with a
paired bootstrap confidence interval (``scipy.stats.bootstrap`` over the sets),
the sets each maker wins, and two paired tests from ``scipy.stats``: the sign
test (``binomtest`` on the sets where the two differ) and the Wilcoxon
signed-rank test.  A claim that one maker is better should rest on these, not on
two MSEs side by side.

The sets are treated as independent draws.  Sets drawn from one scene share
boxes (and all the sets of the rebuilt pile are subsets of one pile), so the
intervals and p-values there are optimistic: they speak for these sets, not for
new piles.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from ._validation import check_random_state
from .exceptions import InvalidInputError

__all__ = ["paired_comparison", "squared_gaps"]


def squared_gaps(evaluation, maker: str) -> np.ndarray:
    """Per-set loss of one maker in an :class:`prsr.evaluation.Evaluation`: (DMC - MPC)^2.

    >>> from types import SimpleNamespace
    >>> ev = SimpleNamespace(chosen_costs={"a": np.array([2, 0])}, min_costs=np.array([0, 0]))
    >>> squared_gaps(ev, "a").tolist()
    [4.0, 0.0]
    """
    if maker not in evaluation.chosen_costs:
        raise InvalidInputError(
            f"no decision maker {maker!r}; evaluated: {list(evaluation.chosen_costs)}."
        )
    gap = np.asarray(evaluation.chosen_costs[maker]) - np.asarray(evaluation.min_costs)
    return gap.astype(np.float64) ** 2


def paired_comparison(
    a, b, *, confidence: float = 0.95, n_resamples: int = 9999, random_state=None
) -> dict:
    """Compare two makers' per-set losses on the same sets (lower is better).

    Parameters
    ----------
    a, b : array_like of shape (s,)
        Loss of maker A and of maker B in each of the same s sets (e.g.
        :func:`squared_gaps`).
    confidence : float, default 0.95
        Level of the bootstrap interval.
    n_resamples : int, default 9999
        Bootstrap resamples of the sets.
    random_state : None, int or numpy.random.Generator
        Seeds the bootstrap.

    Returns
    -------
    dict
        ``sets``; ``mean_difference`` (mean of a - b: the difference of the MSEs);
        ``ci`` [low, high], a percentile bootstrap interval of it (``[d, d]`` when
        every set has the same difference d); ``a_better``, ``b_better``, ``ties``
        (sets where a < b, a > b, a == b); ``sign_test_p``, two-sided
        ``scipy.stats.binomtest`` of ``a_better`` among the sets that differ (1.0
        when none differ); ``wilcoxon_p``, two-sided ``scipy.stats.wilcoxon``
        dropping the ties (1.0 when none differ).

    Examples
    --------
    A wins 6 sets, loses none, ties 4: the sign test's p is 2 / 2**6.

    >>> r = paired_comparison([0] * 6 + [1] * 4, [1] * 10, random_state=0)
    >>> r["a_better"], r["b_better"], r["ties"], r["mean_difference"], r["sign_test_p"]
    (6, 0, 4, -0.6, 0.03125)
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1)
    b = np.asarray(b, dtype=np.float64).reshape(-1)
    if a.shape != b.shape or a.size == 0:
        raise InvalidInputError(
            f"a and b must hold one loss per set for the same non-empty sets; got {a.size} "
            f"and {b.size} values."
        )
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise InvalidInputError("a and b must be finite losses; got NaN or infinity.")
    if not 0.0 < confidence < 1.0:
        raise InvalidInputError(f"confidence must lie in (0, 1); got {confidence!r}.")
    d = a - b
    better, worse = int(np.sum(d < 0)), int(np.sum(d > 0))
    if np.all(d == d[0]):
        ci = [float(d[0]), float(d[0])]
    else:
        res = stats.bootstrap(
            (d,),
            np.mean,
            confidence_level=confidence,
            n_resamples=int(n_resamples),
            method="percentile",
            random_state=check_random_state(random_state),
        )
        ci = [float(res.confidence_interval.low), float(res.confidence_interval.high)]
    differ = better + worse
    sign_p = stats.binomtest(better, differ, 0.5).pvalue if differ else 1.0
    wilcoxon_p = stats.wilcoxon(d, zero_method="wilcox").pvalue if differ else 1.0
    return {
        "sets": int(d.size),
        "mean_difference": float(d.mean()),
        "ci": ci,
        "confidence": confidence,
        "a_better": better,
        "b_better": worse,
        "ties": int(d.size - differ),
        "sign_test_p": float(sign_p),
        "wilcoxon_p": float(wilcoxon_p) if not math.isnan(wilcoxon_p) else 1.0,
    }
