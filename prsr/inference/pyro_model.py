"""The world model as a Pyro program: one Bernoulli site per ordered pair, a hard factor.

This is the model the user asked for, written with Pyro primitives so that Pyro's
own machinery (tracing, exact enumeration with ``TraceEnum_ELBO``) can check the
library.  It is built from the :class:`~prsr.inference.model.WorldModel`, the shared
model definition: its Bernoulli logits are the model's ``log_odds``; the
transitivity factor is 0 for a consistent world and ``-inf`` otherwise.  Exact
enumeration in Pyro builds a tensor of 2^(n(n-1)) entries, so it is a reference for
n <= 5 (:data:`MAX_PYRO_N`), not a way to do inference on a container;
``decide(P, method="pyro")`` runs it on such small sets.
"""

from __future__ import annotations

import itertools

import numpy as np
import pyro
import pyro.distributions as dist
import torch

from ..exceptions import TooLargeError
from .model import as_world_model
from .posterior import Posterior

#: Largest n Pyro's enumeration takes here (2^20 joint assignments, a few seconds).
MAX_PYRO_N = 5


def site_name(i: int, j: int) -> str:
    """Name of the sample site of SUPP(i, j)."""
    return f"supp_{i}_{j}"


def support_model(P) -> dict:
    """Pyro model of the support relations among n objects.

    Parameters
    ----------
    P : array_like of shape (n, n) or WorldModel
        ``P[i, j]`` = prior probability that object i supports object j.

    Returns
    -------
    dict
        ``{(i, j): tensor}`` of the support variables: a sample site
        (:func:`site_name`) per free edge; hard 0/1 evidence enters as a constant.

    Examples
    --------
    >>> import pyro.poutine as poutine
    >>> data = {"supp_0_1": torch.tensor(1.0), "supp_1_0": torch.tensor(0.0)}
    >>> tr = poutine.trace(poutine.condition(support_model, data)).get_trace([[0, .8], [.5, 0]])
    >>> round(float(tr.log_prob_sum()), 6)  # log(0.8 * 0.5)
    -0.916291
    """
    model = as_world_model(P)
    n = model.n
    # logits = log P - log(1 - P) (+-inf for hard evidence): the numbers every method uses
    logits = torch.as_tensor(model.log_odds, dtype=torch.float64)
    s = {}
    for i, j in itertools.permutations(range(n), 2):
        if model.certain[i, j] or model.impossible[i, j]:
            # Hard evidence is a constant, not a site: a Bernoulli of infinite logit
            # scores NaN in Pyro, and one of probability 1 - eps is not exact.
            s[i, j] = torch.tensor(float(model.certain[i, j]), dtype=torch.float64)
        else:
            s[i, j] = pyro.sample(site_name(i, j), dist.Bernoulli(logits=logits[i, j]))
    violated = torch.zeros((), dtype=torch.bool)
    for i, j, k in itertools.permutations(range(n), 3):
        violated = violated | ((s[i, j] * s[j, k] * (1 - s[i, k])) > 0)
    pyro.factor(
        "transitivity",
        torch.where(violated, torch.tensor(-torch.inf, dtype=torch.float64), 0.0),
    )
    return s


def _too_large(n: int) -> TooLargeError:
    return TooLargeError(
        f"Pyro's exact enumeration holds all 2^(n(n-1)) assignments and stops at n = "
        f"{MAX_PYRO_N}; got n = {n} (2^{n * (n - 1)}). Use method='exact' (n <= 8) or 'mcmc'."
    )


def pyro_exact_marginals(P) -> np.ndarray:
    """Exact marginals by Pyro's own enumeration (``TraceEnum_ELBO.compute_marginals``).

    A reference for small n only (the enumerated tensor has 2^(n(n-1)) entries).

    Parameters
    ----------
    P : array_like of shape (n, n) or WorldModel
        ``P[i, j]`` = prior probability that object i supports object j; n <= 5.

    Returns
    -------
    ndarray of shape (n, n)
        ``marginals[i, j]`` = posterior probability of SUPP(i, j); diagonal 0.

    >>> pyro_exact_marginals([[0, 0.8], [0.3, 0]]).round(6)   # two objects: the priors
    array([[0. , 0.8],
           [0.3, 0. ]])
    """
    model = as_world_model(P, max_n=MAX_PYRO_N, too_large=_too_large)
    n = model.n
    if n == 1:
        return np.zeros((1, 1))
    enumerated = pyro.infer.config_enumerate(support_model, "parallel")

    def guide(model):
        pass

    elbo = pyro.infer.TraceEnum_ELBO(max_plate_nesting=0)
    marginals = elbo.compute_marginals(enumerated, guide, model)
    out = np.zeros((n, n))
    for (i, j), _ in np.ndenumerate(out):
        if model.certain[i, j]:
            out[i, j] = 1.0
        elif i != j and not model.impossible[i, j]:
            d = marginals[site_name(i, j)]
            log_p = d.log_prob(torch.tensor(1.0, dtype=torch.float64))
            # An edge forced by transitivity has logit +inf, whose log_prob is NaN in torch.
            out[i, j] = float(d.probs) if torch.isnan(log_p) else float(torch.exp(log_p))
    return out


def pyro_posterior(P) -> Posterior:
    """The posterior marginals of :func:`pyro_exact_marginals` as a :class:`Posterior`.

    What ``decide(P, method="pyro")`` runs: ``method="pyro"``; expected costs from the
    marginals (Eq. 13); no ``prob_best``, ``prob_zero_cost`` or normaliser.

    >>> pyro_posterior([[0, 0.9], [0.1, 0]]).expected_costs.round(6)
    array([0.9, 0.1])
    """
    return Posterior(marginals=pyro_exact_marginals(P), method="pyro")
