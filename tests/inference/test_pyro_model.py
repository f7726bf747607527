import itertools

import numpy as np
import pyro.poutine as poutine
import pytest
import torch

from prsr import exact_posterior, log_weight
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
