"""The world model as a Pyro program: one Bernoulli site per ordered pair, a hard factor.

This is the model the user asked for, written with Pyro primitives so that Pyro's
own machinery (tracing, exact enumeration with ``TraceEnum_ELBO``) can check the
library.  Its Bernoulli probabilities come from :func:`prsr.model.edge_log_factors`,
the shared model definition; the transitivity factor is 0 for a consistent world
and ``-inf`` otherwise.  Exact enumeration in Pyro builds a tensor of 2^(n(n-1))
entries, so it is a reference for n <= 4 (5 at most), not a way to do inference.
"""

from __future__ import annotations

import itertools

import numpy as np
import pyro
import pyro.distributions as dist
import torch

from .model import edge_log_factors


def site_name(i: int, j: int) -> str:
    """Name of the sample site of SUPP(i, j)."""
    return f"supp_{i}_{j}"


def support_model(P) -> dict:
    """Pyro model of the support relations among n objects.

    Parameters
    ----------
    P : array_like of shape (n, n)
        ``P[i, j]`` = prior probability that object i supports object j.

    Returns
    -------
    dict
        ``{(i, j): tensor}`` of the sampled support variables.

    Examples
    --------
    >>> import pyro.poutine as poutine
    >>> data = {"supp_0_1": torch.tensor(1.0), "supp_1_0": torch.tensor(0.0)}
    >>> tr = poutine.trace(poutine.condition(support_model, data)).get_trace([[0, .8], [.5, 0]])
    >>> round(float(tr.log_prob_sum()), 6)  # log(0.8 * 0.5)
    -0.916291
    """
    log_on, log_off = edge_log_factors(P)
    n = log_on.shape[0]
    # logits = log P - log(1 - P): the same numbers the enumerator and sampler use
    with np.errstate(invalid="ignore"):
        logits = np.where(np.isneginf(log_off), np.inf, log_on - log_off)
    logits = torch.as_tensor(logits, dtype=torch.float64)
    s = {}
    for i, j in itertools.permutations(range(n), 2):
        s[i, j] = pyro.sample(site_name(i, j), dist.Bernoulli(logits=logits[i, j]))
    violated = torch.zeros((), dtype=torch.bool)
    for i, j, k in itertools.permutations(range(n), 3):
        violated = violated | ((s[i, j] * s[j, k] * (1 - s[i, k])) > 0)
    pyro.factor(
        "transitivity",
        torch.where(violated, torch.tensor(-torch.inf, dtype=torch.float64), 0.0),
    )
    return s


def pyro_exact_marginals(P) -> np.ndarray:
    """Exact marginals by Pyro's own enumeration (``TraceEnum_ELBO.compute_marginals``).

    A reference for small n only (the enumerated tensor has 2^(n(n-1)) entries).
    """
    log_on, _ = edge_log_factors(P)
    n = log_on.shape[0]
    model = pyro.infer.config_enumerate(support_model, "parallel")

    def guide(P):
        pass

    elbo = pyro.infer.TraceEnum_ELBO(max_plate_nesting=0)
    marginals = elbo.compute_marginals(model, guide, P)
    out = np.zeros((n, n))
    for (i, j), _ in np.ndenumerate(out):
        if i != j:
            d = marginals[site_name(i, j)]
            out[i, j] = float(torch.exp(d.log_prob(torch.tensor(1.0, dtype=torch.float64))))
    return out
