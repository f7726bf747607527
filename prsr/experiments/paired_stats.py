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

from .._validation import check_random_state
from ..exceptions import InvalidInputError

__all__ = [
    "DEFAULT_COMPARISONS",
    "compare_makers",
    "comparison_table",
    "paired_comparison",
    "squared_gaps",
]


#: Up to this many sets that differ, the Wilcoxon test enumerates all sign flips
#: (2**13 = 8192 < scipy's 9999 resamples, so ``PermutationMethod`` is exact).
_EXACT_WILCOXON = 13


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
        dropping the ties (1.0 when none differ), exact over all sign flips when at
        most 13 sets differ, else scipy's default (normal approximation with ties).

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
    if differ <= 1:  # no set, or one: either sign is as extreme
        wilcoxon_p = 1.0
    elif differ <= _EXACT_WILCOXON:
        # every one of the 2**differ sign flips: exact, ties among |d| included (scipy's
        # default falls back to the normal approximation when there are ties)
        wilcoxon_p = stats.wilcoxon(d[d != 0], method=stats.PermutationMethod()).pvalue
    else:
        wilcoxon_p = stats.wilcoxon(d, zero_method="wilcox").pvalue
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


#: The comparisons :func:`compare_makers` makes by default: (maker, baseline).
DEFAULT_COMPARISONS = (
    ("SVM+payoff", "random"),
    ("SVM+payoff", "height"),
    ("SVM+payoff", "independent"),
    ("independent", "height"),
    ("height", "random"),
    # last: the bootstraps share one stream, so the pairs above keep their intervals
    ("recommended", "SVM+payoff"),
    ("recommended, no unseen load", "SVM+payoff"),
    ("recommended", "height"),
)


def compare_makers(
    evaluation, comparisons=DEFAULT_COMPARISONS, *, random_state=0, **options
) -> list[dict]:
    """:func:`paired_comparison` of the squared cost gaps for pairs of makers of an evaluation.

    Parameters
    ----------
    evaluation : prsr.evaluation.Evaluation
    comparisons : sequence of (str, str), default :data:`DEFAULT_COMPARISONS`
        (maker, baseline) pairs; those naming a maker not evaluated are skipped.
    random_state : None, int or numpy.random.Generator, default 0
        Seeds the bootstraps (one stream for all comparisons).
    **options
        Further :func:`paired_comparison` arguments.

    Returns
    -------
    list of dict
        Each :func:`paired_comparison`'s dict with ``maker`` and ``baseline`` added;
        ``mean_difference`` < 0 means the maker has the lower MSE(cost).
    """
    rng = check_random_state(random_state)
    out = []
    for maker, baseline in comparisons:
        if maker in evaluation.chosen_costs and baseline in evaluation.chosen_costs:
            result = paired_comparison(
                squared_gaps(evaluation, maker),
                squared_gaps(evaluation, baseline),
                random_state=rng,
                **options,
            )
            out.append({"maker": maker, "baseline": baseline, **result})
    return out


def comparison_table(comparisons: list[dict]) -> str:
    """The comparisons of :func:`compare_makers` as a Markdown table.

    >>> table = comparison_table([{"maker": "a", "baseline": "b", "mean_difference": -0.5,
    ...     "ci": [-0.9, -0.1], "confidence": 0.95, "a_better": 5, "b_better": 1,
    ...     "sign_test_p": 0.21875, "wilcoxon_p": 0.1}])
    >>> print(table.splitlines()[-1])
    | a - b | -0.500 [-0.900, -0.100] | 5 / 1 | 0.22 | 0.1 |
    """
    if not comparisons:
        return ""
    level = round(100 * comparisons[0]["confidence"])
    lines = [
        f"| maker - baseline | difference in MSE(cost) [{level} % CI] | sets better / worse "
        "| sign test p | Wilcoxon p |",
        "|---|---|---|---|---|",
    ]
    for c in comparisons:
        lo, hi = c["ci"]
        lines.append(
            f"| {c['maker']} - {c['baseline']} | {c['mean_difference']:+.3f} "
            f"[{lo:+.3f}, {hi:+.3f}] | {c['a_better']} / {c['b_better']} | "
            f"{_p(c['sign_test_p'])} | {_p(c['wilcoxon_p'])} |"
        )
    return "\n".join(lines)


def _p(p: float) -> str:
    """A p-value in two significant digits (below 1e-4 as a bound)."""
    return "< 1e-4" if p < 1e-4 else f"{p:.2g}"
