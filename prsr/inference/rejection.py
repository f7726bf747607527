"""Rejection sampling: exact i.i.d. draws of the posterior, for small n (a baseline)."""

from __future__ import annotations

import time

import numpy as np

from .._validation import check_positive_int, check_random_state
from ..exceptions import TooLargeError
from . import _mcmc_kernels as K
from ._starts import world_model_of
from .posterior import Posterior


def rejection_posterior(
    P,
    *,
    num_samples: int = 10_000,
    max_proposals: int = 10_000_000,
    random_state=None,
) -> Posterior:
    """Exact i.i.d. baseline: draw every edge from Bernoulli(P), keep the transitive worlds.

    The kept worlds are exact independent draws from the posterior (Eq. 9-10),
    but the acceptance rate (the total prior mass of consistent worlds) falls
    super-exponentially with n.  After every batch of proposals the call
    refuses as soon as ``num_samples`` acceptances would need more than
    ``max_proposals`` proposals even at an optimistic (upper-bound) rate.

    Parameters
    ----------
    P : array_like of shape (n, n) or WorldModel
        ``P[i, j]`` = prior probability that object i supports object j.
    num_samples : int, default 10000
        Accepted worlds wanted; every accepted world of the last batch is kept,
        so ``num_worlds`` may be larger.
    max_proposals : int, default 10000000
        Most proposals to draw.
    random_state : None, int or numpy.random.Generator

    Returns
    -------
    Posterior
        ``method="rejection"``, ``num_worlds`` = accepted draws, diagnostics
        ``"acceptance_rate"``, ``"num_proposed"``, ``"mcse"`` (n, n) (binomial
        standard error) and ``"seconds"``.

    Raises
    ------
    TooLargeError
        When the projected number of proposals exceeds ``max_proposals``.

    >>> post = rejection_posterior([[0, 0.5], [0.5, 0]], num_samples=1000, random_state=0)
    >>> post.diagnostics["acceptance_rate"]     # every 2-object world is consistent
    1.0
    """
    model = world_model_of(P)
    num_samples = check_positive_int(num_samples, "num_samples", 1)
    max_proposals = check_positive_int(max_proposals, "max_proposals", 1)
    rng = check_random_state(random_state)
    start = time.perf_counter()
    n = model.n
    batch = int(max(1000, min(200_000, 4_000_000 // max(n * n, 1))))
    kept_sum = np.zeros((n, n))
    accepted = 0
    proposed = 0
    while accepted < num_samples:
        size = min(batch, max_proposals - proposed)
        if size <= 0:
            break
        draws = rng.random((size, n, n)) < model.P
        ok = K.transitive_draws(K.pack_rows(draws), n)
        proposed += size
        keep = draws[ok]
        kept_sum += keep.sum(axis=0)
        accepted += int(ok.sum())
        # Refuse as soon as even an optimistic rate (about a 95% upper bound)
        # cannot deliver num_samples within max_proposals.
        optimistic = (accepted + 3.0) / proposed
        needed = proposed + (num_samples - accepted) / optimistic
        if accepted < num_samples and needed > max_proposals:
            raise TooLargeError(
                f"rejection sampling would need about {needed:.3g} proposals for "
                f"num_samples={num_samples} at n={n}: {accepted} of {proposed} independent "
                "draws were transitive so far. Use sample_posterior(P) (MCMC), exact "
                f"inference for n <= 8, or lower num_samples / raise max_proposals (now "
                f"{max_proposals})."
            )
    if accepted < num_samples:
        raise TooLargeError(
            f"rejection sampling accepted only {accepted} of {proposed} proposals "
            f"(max_proposals={max_proposals}) but num_samples={num_samples} were wanted; "
            "raise max_proposals or use sample_posterior(P)."
        )
    marginals = kept_sum / accepted
    np.fill_diagonal(marginals, 0.0)
    mcse = np.sqrt(marginals * (1.0 - marginals) / accepted)
    diagnostics = {
        "acceptance_rate": accepted / proposed,
        "num_proposed": proposed,
        "mcse": mcse,
        "seconds": time.perf_counter() - start,
    }
    return Posterior(marginals, method="rejection", num_worlds=accepted, diagnostics=diagnostics)
