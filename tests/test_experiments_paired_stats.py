"""Paired comparisons against hand-computed references."""

import itertools
import math

import numpy as np
import pytest

from prsr.exceptions import InvalidInputError
from prsr.experiments.paired_stats import paired_comparison


def _sign_test_p(wins, losses):
    """Two-sided exact sign test, summed by hand."""
    n = wins + losses
    k = min(wins, losses)
    tail = sum(math.comb(n, j) for j in range(k + 1)) / 2**n
    return min(1.0, 2 * tail)


@pytest.mark.parametrize(("wins", "losses", "ties"), [(6, 0, 4), (7, 3, 20), (1, 4, 0), (9, 9, 2)])
def test_counts_and_sign_test_match_the_binomial_sum(wins, losses, ties):
    a = np.r_[np.zeros(wins), np.full(losses, 4.0), np.ones(ties)]
    b = np.r_[np.ones(wins), np.ones(losses), np.ones(ties)]
    r = paired_comparison(a, b, random_state=0)
    assert (r["a_better"], r["b_better"], r["ties"]) == (wins, losses, ties)
    assert r["mean_difference"] == pytest.approx(np.mean(a - b))
    assert r["sign_test_p"] == pytest.approx(_sign_test_p(wins, losses))


def test_wilcoxon_matches_the_exact_permutation_distribution():
    # distinct non-zero |differences|: every sign flip equally likely under the null
    d = np.array([0.5, -1.5, 2.0, 3.0, 4.5, 6.0, -0.25, 7.0])
    ranks = np.argsort(np.argsort(np.abs(d))) + 1
    observed = min(ranks[d > 0].sum(), ranks[d < 0].sum())
    stat = [
        min(
            sum(r for r, s in zip(ranks, signs) if s), sum(r for r, s in zip(ranks, signs) if not s)
        )
        for signs in itertools.product([True, False], repeat=len(d))
    ]
    want = np.mean(np.asarray(stat) <= observed)
    r = paired_comparison(d, np.zeros_like(d), random_state=0)
    assert r["wilcoxon_p"] == pytest.approx(want)


def test_bootstrap_interval_agrees_with_the_t_interval_on_many_sets():
    rng = np.random.default_rng(1)
    a = rng.normal(1.0, 1.0, 2000)
    b = a - rng.normal(0.3, 1.0, 2000)
    r = paired_comparison(a, b, n_resamples=4000, random_state=2)
    d = a - b
    half = 1.96 * d.std(ddof=1) / math.sqrt(d.size)
    assert r["ci"][0] < r["mean_difference"] < r["ci"][1]
    assert r["ci"][0] == pytest.approx(d.mean() - half, abs=0.01)
    assert r["ci"][1] == pytest.approx(d.mean() + half, abs=0.01)
    again = paired_comparison(a, b, n_resamples=4000, random_state=2)
    assert again["ci"] == r["ci"]


def test_identical_makers_have_a_point_interval_and_p_one():
    r = paired_comparison([0, 1, 4], [0, 1, 4])
    assert r["ci"] == [0.0, 0.0]
    assert (r["sign_test_p"], r["wilcoxon_p"], r["ties"]) == (1.0, 1.0, 3)


@pytest.mark.parametrize(
    ("a", "b", "kwargs", "match"),
    [
        ([0, 1], [0], {}, "one loss per set"),
        ([], [], {}, "one loss per set"),
        ([0, np.nan], [0, 1], {}, "finite losses"),
        ([0, 1], [1, 0], {"confidence": 95}, "confidence must lie in"),
    ],
)
def test_bad_input(a, b, kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        paired_comparison(a, b, **kwargs)


def test_wilcoxon_with_few_tied_differences_is_exact():
    # four sets, all won by one: every sign flip of four equal |d| -> p = 2 / 16, as the
    # sign test; the normal approximation would say 0.046
    r = paired_comparison([0.0] * 4 + [1.0] * 489, [1.0] * 493, random_state=0)
    assert r["wilcoxon_p"] == pytest.approx(0.125)
    assert r["sign_test_p"] == pytest.approx(0.125)
    one = paired_comparison([0.0] + [1.0] * 9, [1.0] * 10, random_state=0)
    assert (one["wilcoxon_p"], one["sign_test_p"], one["a_better"]) == (1.0, 1.0, 1)
