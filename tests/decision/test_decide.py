"""decide: one check of P, the auto rule in one place, sampler settings as one object, one
result type for decide and every decision maker."""

from __future__ import annotations

import numpy as np
import pytest

from prsr import Box, decide
from prsr.decision import AUTO_EXACT_MAX_N, Decision, SamplerOptions, choose_method
from prsr.decision.policies import (
    Choice,
    HeightDecisionMaker,
    IndependentDecisionMaker,
    OracleDecisionMaker,
    PayoffDecisionMaker,
    RandomDecisionMaker,
)
from prsr.exceptions import InvalidInputError


@pytest.mark.parametrize("n", [1, 2, AUTO_EXACT_MAX_N, AUTO_EXACT_MAX_N + 1, 12])
def test_auto_rule_is_recorded_in_the_decision(n):
    P = np.full((n, n), 0.2)
    chosen = choose_method(n)
    assert chosen == ("exact" if n <= AUTO_EXACT_MAX_N else "mcmc")
    d = decide(P, random_state=0, num_samples=400) if chosen == "mcmc" else decide(P)
    assert d.method == chosen == d.posterior.method


def test_bad_method_is_refused():
    with pytest.raises(InvalidInputError, match=r"method must be one of \('auto', 'exact'"):
        choose_method(3, "gibbs")
    with pytest.raises(InvalidInputError, match="method must be one of"):
        decide([[0, 0.5], [0.5, 0]], method="gibbs")


def test_sampler_options_object_equals_keywords():
    P = np.full((9, 9), 0.3)
    a = decide(P, "mcmc", 5, num_samples=300, num_chains=2)
    b = decide(P, "mcmc", 5, sampler=SamplerOptions(num_samples=300, num_chains=2))
    np.testing.assert_array_equal(a.expected_costs, b.expected_costs)
    assert a.diagnostics["num_chains"] == 2 and b.diagnostics["num_samples"] == 300


def test_sampler_settings_errors():
    P = np.full((3, 3), 0.3)
    with pytest.raises(InvalidInputError, match=r"unknown sampler options \['num_sample'\]"):
        decide(P, "mcmc", num_sample=3)
    with pytest.raises(InvalidInputError, match="either as sampler=SamplerOptions"):
        decide(P, "mcmc", sampler=SamplerOptions(), num_samples=3)
    with pytest.raises(InvalidInputError, match=r"sampler must be a prsr\.inference\.Sampler"):
        decide(P, "mcmc", sampler={"num_samples": 3})
    with pytest.raises(InvalidInputError, match=r"\['num_samples'\] apply to method='mcmc' only"):
        decide(P, "exact", num_samples=3)
    # auto on a small set ignores them (the sampler is not chosen), as before
    assert decide(P, num_samples=3).method == "exact"
    # a decision maker checks its settings when it is built, before any set
    with pytest.raises(InvalidInputError, match="unknown sampler options"):
        PayoffDecisionMaker(num_sample=3)


def _boxes(n):
    return [Box((0.4, 0.4, 0.4), (0.0, 1.0, 0.2 + 0.4 * k)) for k in range(n)]


def test_every_decision_maker_returns_the_one_result_type():
    P = np.array([[0, 0.95, 0.9], [0.05, 0, 0.9], [0.05, 0.1, 0]])
    truth = np.array([[0, 1, 1], [0, 0, 1], [0, 0, 0]], dtype=bool)
    boxes = _boxes(3)
    results = [
        PayoffDecisionMaker().choose_from_probabilities(P),
        IndependentDecisionMaker().choose_from_probabilities(P),
        HeightDecisionMaker().choose(boxes, []),
        RandomDecisionMaker(random_state=0).choose(boxes, []),
        OracleDecisionMaker(truth).choose(boxes, []),
    ]
    assert Choice is Decision
    for r in results:
        assert isinstance(r, Decision) and r.index == r.action
    payoff, independent, height, _, oracle = results
    # the payoff maker returns decide's own Decision, with the P it read
    d = decide(P)
    assert payoff.action == d.action == 2 and payoff.method == "exact"
    np.testing.assert_array_equal(payoff.expected_costs, d.expected_costs)
    np.testing.assert_array_equal(payoff.P, P)
    assert payoff.prob_best is not None and payoff.margin == d.margin
    np.testing.assert_array_equal(independent.expected_costs, P.sum(axis=1))
    assert independent.posterior is None and independent.prob_best is None
    assert independent.diagnostics == {}
    ec = P.sum(axis=1)
    assert independent.runner_up == 1 and independent.margin == pytest.approx(ec[1] - ec[2])
    assert height.action == 2 and height.expected_costs is None and height.margin is None
    assert not height.is_close_call
    np.testing.assert_array_equal(oracle.expected_costs, [2.0, 1.0, 0.0])
