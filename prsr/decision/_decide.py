"""The decision of section IV: remove the object of minimum expected cost (Eq. 12)."""

from __future__ import annotations

from .._validation import check_probability_matrix
from ..exceptions import InvalidInputError
from ..inference.posterior import Decision

#: ``method="auto"`` enumerates exactly up to this n and samples beyond.
AUTO_EXACT_MAX_N = 7

METHODS = ("auto", "exact", "mcmc")


def decide(P, method: str = "auto", random_state=None, **sampler_options) -> Decision:
    """Choose the object to remove first: argmin of the expected cost (Eq. 12-13).

    Parameters
    ----------
    P : array_like of shape (n, n)
        ``P[i, j]`` = probability that object i supports object j; diagonal ignored.
    method : {"auto", "exact", "mcmc"}, default "auto"
        "exact" enumerates every consistent world (n <= 8); "mcmc" runs the
        constrained sampler (:func:`prsr.sample_posterior`); "auto" uses exact
        inference for n <= 7 (well under a second) and the sampler beyond.
    random_state : None, int or numpy.random.Generator
        Seed of the sampler; ignored by exact inference.
    **sampler_options
        Passed to :func:`prsr.sample_posterior` (num_samples, num_chains, ...).
        With ``method="auto"`` they apply only when the sampler is chosen; with
        ``method="exact"`` they are an error.

    Returns
    -------
    Decision
        ``action`` (ties broken towards the lowest index), ``expected_costs``,
        ``posterior`` and ``method`` (the method actually used).

    Examples
    --------
    Box 0 surely supports box 1, which supports box 2: remove box 2 first.

    >>> P = [[0, 0.95, 0.5], [0.05, 0, 0.9], [0.05, 0.1, 0]]
    >>> decide(P).action
    2
    """
    if method not in METHODS:
        raise InvalidInputError(f"method must be one of {METHODS}; got {method!r}.")
    P = check_probability_matrix(P)
    n = P.shape[0]
    if sampler_options:
        import inspect

        from ..inference.mcmc import sample_posterior

        valid = set(inspect.signature(sample_posterior).parameters) - {"P", "random_state"}
        unknown = sorted(set(sampler_options) - valid)
        if unknown:
            raise InvalidInputError(
                f"unknown sampler options {unknown}; sample_posterior takes {sorted(valid)}."
            )
    chosen = method
    if method == "auto":
        chosen = "exact" if n <= AUTO_EXACT_MAX_N else "mcmc"
    if chosen == "exact":
        if sampler_options and method == "exact":
            raise InvalidInputError(
                f"sampler options {sorted(sampler_options)} apply to method='mcmc' only; "
                "exact inference takes none."
            )
        from ..inference.exact import exact_posterior

        posterior = exact_posterior(P)
    else:
        from ..inference.mcmc import sample_posterior

        posterior = sample_posterior(P, random_state=random_state, **sampler_options)
    return Decision.from_posterior(posterior)
