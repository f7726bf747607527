"""The shipped recommended maker's sampler options: the loop's 500 draws where none are given."""

import numpy as np
import pytest

from prsr import Box
from prsr.decision.policies import RECOMMENDED_SAMPLER_OPTIONS, recommended
from prsr.decision.recommended import RecommendedDecisionMaker

CARTON = (0.4, 0.4, 0.4)


def _two_towers(rng):
    boxes = [Box(CARTON, (x, 2.0, 0.2 + 0.4 * k)) for x in (0.0, 1.0) for k in range(3)]
    P = rng.uniform(0.01, 0.3, (6, 6))
    for base in (0, 3):  # each box likely supports the one above it
        P[base, base + 1] = P[base + 1, base + 2] = 0.9
    np.fill_diagonal(P, 0)
    return boxes, P


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_default_options_decide_as_exact_inference_within_their_mcse(seed):
    boxes, P = _two_towers(np.random.default_rng(seed))
    exact = RecommendedDecisionMaker(method="exact").decide(P, boxes)
    d = recommended(physics=False, method="mcmc").decide(P, boxes, random_state=seed)
    assert d.posterior.diagnostics["num_samples"] == 500
    assert RECOMMENDED_SAMPLER_OPTIONS == {"num_samples": 500}
    err = np.abs(np.asarray(d.expected_costs) - exact.expected_costs)
    assert np.all(err <= 5 * d.expected_cost_mcse + 1e-3), (err, d.expected_cost_mcse)
    assert d.action == exact.action


def test_options_given_replace_the_defaults_and_none_counts_as_not_given():
    boxes, P = _two_towers(np.random.default_rng(0))

    def draws(maker):
        return maker.decide(P, boxes, random_state=0).posterior.diagnostics["num_samples"]

    assert draws(recommended(physics=False, method="mcmc", num_samples=None, settle=None)) == 500
    assert draws(recommended(physics=False, method="mcmc", num_samples=300)) == 300
    # the maker's own class keeps the sampler's defaults (8000 draws up to 10 boxes)
    assert draws(RecommendedDecisionMaker(method="mcmc")) == 8000
