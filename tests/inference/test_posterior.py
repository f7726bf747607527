"""Decision summaries a planner reads: margin, runner-up, close calls."""

from __future__ import annotations

import numpy as np
import pytest

from prsr import decide, exact_posterior
from prsr.inference.posterior import CLOSE_MARGIN, Decision, best_two


def test_best_two_and_margin():
    assert best_two([0.3, 0.1, 0.2]) == (1, 2)
    assert best_two([0.1, 0.1, 0.2]) == (0, 1)  # ties: lowest index first
    assert best_two([0.4]) == (0, None)
    d = decide([[0.0]])
    assert d.margin is None and d.runner_up is None and not d.is_close_call
    assert d.prob_best.tolist() == [1.0] and d.prob_chosen_best == 1.0


def test_margin_is_the_gap_between_the_best_two_expected_costs(rng):
    P = rng.uniform(0.05, 0.95, (5, 5))
    d = decide(P, method="exact")
    ec = np.sort(d.expected_costs)
    assert d.margin == pytest.approx(ec[1] - ec[0], abs=1e-15)
    assert d.expected_costs[d.runner_up] == pytest.approx(ec[1], abs=1e-15)
    assert d.runner_up != d.action
    assert d.prob_chosen_best == d.prob_best[d.action]


@pytest.mark.parametrize(
    ("gap", "close"), [(0.0, True), (0.5 * CLOSE_MARGIN, True), (4 * CLOSE_MARGIN, False)]
)
def test_close_call_by_margin(gap, close):
    # Two independent objects: expected costs are P[0, 1] and P[1, 0].
    P = np.array([[0.0, 0.4], [0.4 + gap, 0.0]])
    d = decide(P, method="exact")
    assert d.action == 0
    assert d.margin == pytest.approx(gap, abs=1e-12)
    assert d.is_close_call is close


def test_close_call_by_monte_carlo_error():
    post = exact_posterior(np.array([[0.0, 0.1], [0.9, 0.0]]))
    clear = Decision.from_posterior(post)
    assert not clear.is_close_call  # margin 0.8, no Monte Carlo error
    # The same margin with an MCSE of 0.5: the sampler could not tell the two apart.
    from dataclasses import replace

    noisy = Decision.from_posterior(replace(post, margin_mcse=0.5))
    assert noisy.margin == pytest.approx(0.8) and noisy.is_close_call
