"""The decision of section IV: remove the object of minimum expected cost (Eq. 12)."""

from __future__ import annotations

from .._validation import check_random_state
from ..exceptions import InvalidInputError
from ..inference.model import WorldModel, as_world_model
from ..inference.options import SamplerOptions
from ._result import Decision

#: ``method="auto"`` enumerates exactly up to this n and samples beyond.
AUTO_EXACT_MAX_N = 7

METHODS = ("auto", "exact", "mcmc", "pyro")


def check_method(method) -> str:
    """``method`` if it is one of :data:`METHODS`, else an error naming them."""
    if not isinstance(method, str) or method not in METHODS:
        raise InvalidInputError(f"method must be one of {METHODS}; got {method!r}.")
    return method


def choose_method(n: int, method: str = "auto") -> str:
    """The inference method :func:`decide` runs on n objects: the one place of the "auto" rule.

    ``"auto"`` is exact enumeration for n <= :data:`AUTO_EXACT_MAX_N` (well under a
    second) and the sampler beyond; any other method is returned as it is.

    >>> choose_method(7), choose_method(8), choose_method(3, "mcmc")
    ('exact', 'mcmc', 'mcmc')
    """
    method = check_method(method)
    if method == "auto":
        return "exact" if n <= AUTO_EXACT_MAX_N else "mcmc"
    return method


def check_decidable(n: int, method: str = "auto") -> None:
    """Refuse n objects too many for ``method``, with the error its inference would raise.

    For the decision makers, which check this before they compute any feature.

    >>> check_decidable(64)
    >>> check_decidable(9, "exact")
    Traceback (most recent call last):
    ...
    prsr.exceptions.TooLargeError: exact inference enumerates every consistent world and \
stops at n = 8 (642,779,354 worlds); got n = 9. Use method='mcmc' (prsr.sample_posterior) \
for larger sets.
    """
    chosen = choose_method(n, method)
    if chosen == "exact":
        from ..inference.exact import MAX_EXACT_N as limit
        from ..inference.exact import _too_large_for_exact as too_large
    elif chosen == "pyro":
        from ..inference.pyro_model import MAX_PYRO_N as limit
        from ..inference.pyro_model import _too_large as too_large
    else:
        from ..inference._starts import too_large_for_sampler as too_large
        from ..inference.mcmc import MAX_N as limit
    if n > limit:
        raise too_large(n)


def decide(
    P,
    method: str = "auto",
    random_state=None,
    *,
    sampler: SamplerOptions | None = None,
    **sampler_options,
) -> Decision:
    """Choose the object to remove first: argmin of the expected cost (Eq. 12-13).

    Parameters
    ----------
    P : array_like of shape (n, n) or WorldModel
        ``P[i, j]`` = probability that object i supports object j; diagonal ignored.
        Checked once, here (a :class:`~prsr.inference.model.WorldModel` was checked
        when it was built); every inference then runs on that model.
    method : {"auto", "exact", "mcmc", "pyro"}, default "auto"
        "exact" enumerates every consistent world (n <= 8); "mcmc" runs the
        constrained sampler (:func:`prsr.sample_posterior`); "auto" uses exact
        inference for n <= 7 (well under a second) and the sampler beyond
        (:func:`choose_method`); "pyro" runs Pyro's exact enumeration of the model
        (:func:`prsr.inference.pyro_model.pyro_posterior`, n <= 5: a check of the
        library, seconds at n = 5).
    random_state : None, int or numpy.random.Generator
        Seed of the sampler; ignored by exact inference.
    sampler : SamplerOptions, optional
        Settings of the sampler (:class:`~prsr.inference.SamplerOptions`).
    **sampler_options
        The same settings as keywords (num_samples, num_chains, ...), instead of
        ``sampler``.  With ``method="auto"`` they apply only when the sampler is
        chosen; with ``method="exact"`` or ``"pyro"`` they are an error.

    Returns
    -------
    Decision
        ``action`` (ties broken towards the lowest index), ``expected_costs``,
        ``posterior``, ``method`` (the method actually used) and ``P``.

    Examples
    --------
    Box 0 surely supports box 1, which supports box 2: remove box 2 first.

    >>> P = [[0, 0.95, 0.5], [0.05, 0, 0.9], [0.05, 0.1, 0]]
    >>> d = decide(P)
    >>> d.action, d.method
    (2, 'exact')
    """
    check_method(method)
    check_random_state(random_state)  # also where exact inference would not read it
    if sampler_options:
        if sampler is not None:
            raise InvalidInputError(
                f"pass the sampler settings either as sampler=SamplerOptions(...) or as keywords; "
                f"got both (keywords {sorted(sampler_options)})."
            )
        sampler = SamplerOptions.from_keywords(sampler_options)
    elif sampler is not None and not isinstance(sampler, SamplerOptions):
        raise InvalidInputError(
            f"sampler must be a prsr.inference.SamplerOptions; got {type(sampler).__name__}."
        )
    model = as_world_model(P)
    chosen = choose_method(model.n, method)
    if chosen != "mcmc" and sampler is not None and method != "auto":
        given = sorted(sampler_options) if sampler_options else "sampler=SamplerOptions(...)"
        raise InvalidInputError(
            f"sampler options {given} apply to method='mcmc' only; "
            f"{'exact inference' if method == 'exact' else 'Pyro enumeration'} takes none."
        )
    posterior = _posterior(model, chosen, random_state, sampler or SamplerOptions())
    return Decision.from_posterior(posterior, P=model.P)


def _posterior(model: WorldModel, method: str, random_state, sampler: SamplerOptions):
    # The inference modules load numba (exact, mcmc) or torch (pyro): imported when used,
    # so that importing prsr.decision, as the command line does first, stays light.
    if method == "exact":
        from ..inference.exact import exact_posterior

        return exact_posterior(model)
    if method == "pyro":
        from ..inference.pyro_model import pyro_posterior

        return pyro_posterior(model)
    from ..inference.mcmc import sample_posterior

    return sample_posterior(model, random_state=random_state, **sampler.keywords())
