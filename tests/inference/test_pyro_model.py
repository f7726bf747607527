import itertools

import numpy as np
import pyro.poutine as poutine
import pytest
import torch

from prsr import decide, exact_posterior, log_weight
from prsr.exceptions import InvalidInputError, TooLargeError
from prsr.inference.pyro_model import pyro_exact_marginals, site_name, support_model


@pytest.mark.parametrize("n", [3, 4])
def test_pyro_log_joint_equals_library_log_weight(n, rng):
    P = rng.uniform(0.05, 0.95, (n, n))
    for _ in range(30):
        W = rng.random((n, n)) < 0.4
        np.fill_diagonal(W, False)
        data = {
            site_name(i, j): torch.tensor(float(W[i, j]), dtype=torch.float64)
            for i, j in itertools.permutations(range(n), 2)
        }
        tr = poutine.trace(poutine.condition(support_model, data)).get_trace(P)
        ours = log_weight(P, W)
        theirs = float(tr.log_prob_sum())
        if np.isinf(ours):
            assert theirs == -np.inf
        else:
            assert theirs == pytest.approx(ours, abs=1e-10)


@pytest.mark.parametrize("n", [3, 4])
def test_pyro_enumeration_reproduces_exact_marginals(n, rng):
    for P in [rng.uniform(0.05, 0.95, (n, n)), np.full((n, n), 0.9)]:
        np.testing.assert_allclose(
            pyro_exact_marginals(P), exact_posterior(P).marginals, atol=1e-10
        )


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_pyro_enumeration_matches_exact_enumeration_up_to_five(n, rng):
    # Pyro's own enumeration of the factor graph against the library's exact enumerator.
    P = rng.uniform(0.05, 0.95, (n, n))
    np.fill_diagonal(P, 0.0)
    got = pyro_exact_marginals(P)
    np.testing.assert_allclose(got, exact_posterior(P).marginals, atol=1e-12)
    assert np.all(np.diag(got) == 0.0)


def test_pyro_model_takes_hard_evidence_as_constants(rng):
    P = rng.uniform(0.05, 0.95, (4, 4))
    P[0, 1], P[1, 2], P[3, 0] = 1.0, 1.0, 0.0  # forces SUPP(0, 2) by transitivity
    got = pyro_exact_marginals(P)
    np.testing.assert_allclose(got, exact_posterior(P).marginals, atol=1e-12)
    assert got[0, 1] == 1.0 and got[3, 0] == 0.0 and got[0, 2] == pytest.approx(1.0, abs=1e-12)
    tr = poutine.trace(support_model).get_trace(P)
    assert site_name(0, 1) not in tr.nodes and site_name(0, 2) in tr.nodes


def test_decide_with_pyro_agrees_with_exact(rng):
    P = rng.uniform(0.05, 0.95, (4, 4))
    d, e = decide(P, method="pyro"), decide(P, method="exact")
    assert d.method == "pyro" and d.action == e.action
    np.testing.assert_allclose(d.expected_costs, e.expected_costs, atol=1e-12)
    assert d.prob_best is None and not d.diagnostics


def test_decide_with_pyro_refuses_large_sets_and_sampler_options():
    with pytest.raises(TooLargeError, match=r"stops at n = 5; got n = 6.*method='exact'"):
        decide(np.full((6, 6), 0.5), method="pyro")
    with pytest.raises(InvalidInputError, match="apply to method='mcmc' only"):
        decide(np.full((3, 3), 0.5), method="pyro", num_samples=100)
