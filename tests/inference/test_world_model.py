"""The validated-once model object: every method takes it and gives what it gives for P."""

from __future__ import annotations

import numpy as np
import pytest

import prsr.inference.model as model_module
from prsr import (
    decide,
    exact_posterior,
    payoff_matrix,
    rejection_posterior,
    sample_posterior,
    sample_worlds,
)
from prsr.exceptions import InconsistentEvidenceError, InvalidInputError, TooLargeError
from prsr.inference import WorldModel, as_world_model
from prsr.inference.model import edge_log_factors
from prsr.inference.pyro_model import pyro_exact_marginals
from prsr.inference.reference import filtered_posterior_marginals


def _P(rng, n, hard=False):
    P = rng.uniform(0.05, 0.95, (n, n))
    np.fill_diagonal(P, 0.0)
    if hard:
        P[0, 1], P[1, 2] = 1.0, 0.0
    return P


@pytest.mark.parametrize("hard", [False, True])
def test_model_holds_the_edge_factors_of_P(rng, hard):
    P = _P(rng, 5, hard)
    m = WorldModel(P)
    on, off = edge_log_factors(P)
    np.testing.assert_array_equal(m.log_on, on)
    np.testing.assert_array_equal(m.log_off, off)
    with np.errstate(invalid="ignore"):
        expected = on - off
    np.fill_diagonal(expected, 0.0)
    np.testing.assert_array_equal(m.log_odds, expected)
    offd = ~np.eye(5, dtype=bool)
    # p_on is the probability of an edge given that both values are legal: P itself
    np.testing.assert_allclose(m.p_on[offd], P[offd], atol=1e-15)
    np.testing.assert_allclose(m.p_on + m.p_off, 1.0, atol=1e-15)
    assert m.certain.sum() == int(hard) and m.impossible.sum() == int(hard)
    assert m.n == 5 and not np.shares_memory(m.P, P)


def test_model_is_checked_when_built_and_cannot_be_rebound():
    with pytest.raises(InvalidInputError, match=r"P must hold probabilities in \[0, 1\]"):
        WorldModel([[0, 1.5], [0, 0]])
    with pytest.raises(InconsistentEvidenceError, match="no consistent world"):
        WorldModel([[0, 1, 0], [0, 0, 1], [0, 0, 0]])
    m = WorldModel([[0, 0.5], [0.5, 0]])
    with pytest.raises(AttributeError, match="read-only"):
        m.P = np.zeros((2, 2))
    assert as_world_model(m) is m


@pytest.mark.parametrize("hard", [False, True])
def test_every_method_gives_the_same_on_the_model_as_on_P(rng, hard):
    P = _P(rng, 4, hard)
    m = WorldModel(P)
    a, b = exact_posterior(P), exact_posterior(m)
    np.testing.assert_array_equal(a.marginals, b.marginals)
    np.testing.assert_array_equal(a.prob_best, b.prob_best)
    assert a.log_normalizer == b.log_normalizer
    np.testing.assert_array_equal(payoff_matrix(P).probabilities, payoff_matrix(m).probabilities)
    kw = dict(num_samples=200, random_state=3)
    np.testing.assert_array_equal(sample_worlds(P, **kw), sample_worlds(m, **kw))
    np.testing.assert_array_equal(
        rejection_posterior(P, num_samples=500, random_state=1).marginals,
        rejection_posterior(m, num_samples=500, random_state=1).marginals,
    )
    np.testing.assert_array_equal(
        filtered_posterior_marginals(P)[0], filtered_posterior_marginals(m)[0]
    )
    np.testing.assert_array_equal(pyro_exact_marginals(P), pyro_exact_marginals(m))
    d = decide(m, method="exact")
    assert d.action == decide(P, method="exact").action
    np.testing.assert_array_equal(d.P, m.P)


@pytest.mark.parametrize("method", ["exact", "mcmc", "auto"])
def test_decide_checks_P_once(monkeypatch, method):
    calls = []
    original = model_module.check_probability_matrix

    def counting(P, *args, **kwargs):
        calls.append(1)
        return original(P, *args, **kwargs)

    monkeypatch.setattr(model_module, "check_probability_matrix", counting)
    P = np.full((4, 4), 0.3)
    decide(P, method=method, random_state=0, num_samples=400) if method == "mcmc" else decide(
        P, method=method
    )
    assert len(calls) == 1


def test_size_limits_are_checked_before_the_evidence():
    # Too large and inconsistent: each method's own size error comes first, as before.
    P = np.full((9, 9), 0.5)
    P[0, 1] = P[1, 2] = 1.0
    P[0, 2] = 0.0
    with pytest.raises(TooLargeError, match="exact inference enumerates"):
        exact_posterior(P)
    with pytest.raises(TooLargeError, match="payoff_matrix stores"):
        payoff_matrix(P)
    with pytest.raises(TooLargeError, match="Pyro's exact enumeration"):
        pyro_exact_marginals(P[:6, :6])
    with pytest.raises(TooLargeError, match="bit-set kernels hold at most 64"):
        sample_posterior(np.full((65, 65), 0.5))
    with pytest.raises(TooLargeError, match="bit-set kernels hold at most 64"):
        sample_posterior(WorldModel(np.full((65, 65), 0.5)))
