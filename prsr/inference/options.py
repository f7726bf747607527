"""The sampler's settings as one object, and their defaults (no numba: the command line
imports it before any kernel)."""

from __future__ import annotations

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
