"""The sampler's settings as one object, and their defaults (no numba: the command line
imports it before any kernel)."""

from __future__ import annotations

import difflib
import inspect
from dataclasses import dataclass, fields

from ..exceptions import InvalidInputError

#: Draws kept per chain by default: more for small problems, where sweeps are cheap and
#: the marginals are checked to 0.02, fewer for whole containers, where time counts.
DEFAULT_NUM_SAMPLES_SMALL = 8000
DEFAULT_NUM_SAMPLES = 4000
SMALL_N = 10
DEFAULT_NUM_WARMUP = 500
DEFAULT_NUM_CHAINS = 4
DEFAULT_TARGET_MCSE = 0.005


@dataclass(frozen=True)
class SamplerOptions:
    """Settings of the constrained sampler, carried as one object from the caller to
    :func:`~prsr.sample_posterior` (the keyword arguments of that function, same defaults).

    :func:`prsr.decide` and :class:`~prsr.decision.policies.PayoffDecisionMaker` take
    one instead of loose keyword arguments; the values are checked where the sampler
    runs, with the messages of :func:`~prsr.sample_posterior`.

    >>> SamplerOptions(num_samples=2000).num_chains
    4
    >>> SamplerOptions.from_keywords({"num_sample": 10})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: unknown sampler options ['num_sample']; ...
    """

    num_samples: int | None = None
    num_warmup: int = DEFAULT_NUM_WARMUP
    num_chains: int = DEFAULT_NUM_CHAINS
    thin: int | None = None
    target_mcse: float = DEFAULT_TARGET_MCSE
    max_sweeps: int | None = None
    init: object = "spread"
    kernel: str = "full"
    progress: bool = False
    settle: float | None = None
    tempering: object = None

    @classmethod
    def from_keywords(cls, options: dict) -> SamplerOptions:
        """The options of a dict of keyword arguments; unknown names are an error."""
        valid = sorted(f.name for f in fields(cls))
        unknown = sorted(set(options) - set(valid))
        if unknown:
            raise InvalidInputError(
                f"unknown sampler options {unknown}; sample_posterior takes {valid}."
            )
        return cls(**options)

    def keywords(self) -> dict:
        """The options as keyword arguments of :func:`~prsr.sample_posterior`."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def check_sampler_keywords(options: dict, owner) -> dict:
    """``options`` (a copy) if every name is a :class:`SamplerOptions` field, else an error.

    For the makers that take the sampler's options as loose keyword arguments beside their
    own (``owner``, the class): a misspelt option of the maker lands there too, and would
    be ignored wherever exact inference decides, so the error names the nearest of both.

    >>> from prsr.decision.recommended import RecommendedDecisionMaker as R
    >>> check_sampler_keywords({"num_samples": 10}, R)
    {'num_samples': 10}
    >>> check_sampler_keywords({"physics_candidate": 3}, R)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: RecommendedDecisionMaker: unknown option \
'physics_candidate' (did you mean 'physics_candidates'?); ...
    """
    valid = sorted(f.name for f in fields(SamplerOptions))
    unknown = sorted(set(options) - set(valid))
    if unknown:
        own = [
            k for k, p in inspect.signature(owner).parameters.items() if p.kind == p.KEYWORD_ONLY
        ]
        near = {k: difflib.get_close_matches(k, own + valid, n=1) for k in unknown}
        name = next((k for k in unknown if near[k]), unknown[0])  # a misspelling first
        hint = f" (did you mean {near[name][0]!r}?)" if near[name] else ""
        raise InvalidInputError(
            f"{owner.__name__}: unknown option {name!r}{hint}; it takes {sorted(own)} and the "
            f"sampler's {valid}"
            + (f" (also unknown: {[k for k in unknown if k != name]})" if len(unknown) > 1 else "")
            + "."
        )
    return dict(options)
