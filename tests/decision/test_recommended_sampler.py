"""The recommended maker's sampler options: the loop's 500 draws beneath those given."""

import numpy as np
import pytest

from prsr import Box
from prsr.decision.recommended import SAMPLER_OPTIONS, RecommendedDecisionMaker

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
    d = RecommendedDecisionMaker(method="mcmc").decide(P, boxes, random_state=seed)
    assert d.posterior.diagnostics["num_samples"] == SAMPLER_OPTIONS["num_samples"] == 500
    err = np.abs(np.asarray(d.expected_costs) - exact.expected_costs)
    assert np.all(err <= 5 * d.expected_cost_mcse + 1e-3), (err, d.expected_cost_mcse)
    assert d.action == exact.action


def test_options_given_replace_the_defaults_and_none_counts_as_not_given():
    boxes, P = _two_towers(np.random.default_rng(0))

    def draws(**options):
        maker = RecommendedDecisionMaker(method="mcmc", **options)
        return maker.decide(P, boxes, random_state=0).posterior.diagnostics["num_samples"]

    assert draws(num_samples=None, settle=None) == 500  # as prsr decide passes them
    assert draws(num_samples=300) == 300
