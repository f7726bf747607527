"""The decision (the paper's section IV): which box to remove first, and the decision makers.

:func:`decide` turns the support probabilities ``P`` (``P[i, j]`` = probability that
object i supports object j) into a :class:`~prsr.inference.posterior.Decision`;
:mod:`prsr.decision.policies` holds the decision makers the paper compares (its own
and the baselines).  The policies are imported on first use.
"""

import importlib
from typing import TYPE_CHECKING

from ._decide import AUTO_EXACT_MAX_N, METHODS, decide

if TYPE_CHECKING:  # pragma: no cover
    from . import policies as policies


def __getattr__(name: str):
    if name != "policies":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = importlib.import_module(".policies", __name__)
    globals()[name] = value
    return value


__all__ = ["AUTO_EXACT_MAX_N", "METHODS", "decide"]
