"""The world model and inference on it (the paper's section III.B-C and IV).

``P[i, j]`` is everywhere the probability that object i supports object j.

=========================== =========================================================
:mod:`~prsr.inference.model`      the possible-worlds model: Bernoulli edges x transitivity
:mod:`~prsr.inference.worlds`     counting and listing the consistent worlds (preorders)
:mod:`~prsr.inference.exact`      exact posterior over every consistent world (n <= 8)
:mod:`~prsr.inference.mcmc`       constrained MCMC over consistent worlds (whole containers)
:mod:`~prsr.inference.reference`  brute-force filtering of all 2^(n(n-1)) assignments (tests)
:mod:`~prsr.inference.pyro_model` the model as a Pyro program (the specification)
:mod:`~prsr.inference.diagnostics` split R-hat, bulk ESS and MCSE of sampler draws
:mod:`~prsr.inference.posterior`  what every inference returns: marginals, expected costs
=========================== =========================================================

The public names are imported on first use, as in :mod:`prsr`, so that importing
the package does not load numba, scipy or torch.
"""

import importlib
from typing import TYPE_CHECKING

_EXPORTS = {
    "PayoffMatrix": "exact",
    "exact_posterior": "exact",
    "payoff_matrix": "exact",
    "rejection_posterior": "mcmc",
    "sample_posterior": "mcmc",
    "sample_worlds": "mcmc",
    "edge_log_factors": "model",
    "is_consistent": "model",
    "log_weight": "model",
    "transitive_closure": "model",
    "world_costs": "model",
    "Decision": "posterior",
    "Posterior": "posterior",
    "consistent_worlds": "worlds",
    "count_consistent_worlds": "worlds",
}

if TYPE_CHECKING:  # pragma: no cover - for type checkers and static documentation tools
    from .exact import PayoffMatrix, exact_posterior, payoff_matrix
    from .mcmc import rejection_posterior, sample_posterior, sample_worlds
    from .model import edge_log_factors, is_consistent, log_weight, transitive_closure, world_costs
    from .posterior import Decision, Posterior
    from .worlds import consistent_worlds, count_consistent_worlds


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "Decision",
    "PayoffMatrix",
    "Posterior",
    "consistent_worlds",
    "count_consistent_worlds",
    "edge_log_factors",
    "exact_posterior",
    "is_consistent",
    "log_weight",
    "payoff_matrix",
    "rejection_posterior",
    "sample_posterior",
    "sample_worlds",
    "transitive_closure",
    "world_costs",
]
