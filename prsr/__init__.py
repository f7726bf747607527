"""prsr: probabilistic support relations and the decision which box to unload first.

An implementation of Mojtahedzadeh et al., "Probabilistic Relational Scene
Representation and Decision Making Under Incomplete Information for Robotic
Manipulation Tasks" (ICRA 2014).  ``P[i, j]`` is everywhere the probability
that object i supports object j.
"""

import importlib
import importlib.util
from typing import TYPE_CHECKING

from . import _moved

_moved.install()  # old module paths (prsr.mcmc, prsr.classifier, ...) keep importing

# The public names are imported on first use (PEP 562), so that ``import prsr`` and the
# command line start without scikit-learn, scipy and numba: a bad argument is then
# refused before those load.
_EXPORTS = {
    "SupportClassifier": "learning.classifier",
    "load_default_classifier": "learning.model_file",
    "support_probabilities": "learning.probabilities",
    "decide": "decision",
    "PayoffMatrix": "inference.exact",
    "exact_posterior": "inference.exact",
    "payoff_matrix": "inference.exact",
    "pair_features": "learning.features",
    "Box": "scene.geometry",
    "rejection_posterior": "inference.mcmc",
    "sample_posterior": "inference.mcmc",
    "sample_worlds": "inference.mcmc",
    "edge_log_factors": "inference.model",
    "is_consistent": "inference.model",
    "log_weight": "inference.model",
    "transitive_closure": "inference.model",
    "world_costs": "inference.model",
    "Decision": "inference.posterior",
    "Posterior": "inference.posterior",
    "consistent_worlds": "inference.worlds",
    "count_consistent_worlds": "inference.worlds",
}

if TYPE_CHECKING:  # pragma: no cover - for type checkers and static documentation tools
    from .decision import decide
    from .inference.exact import PayoffMatrix, exact_posterior, payoff_matrix
    from .inference.mcmc import rejection_posterior, sample_posterior, sample_worlds
    from .inference.model import (
        edge_log_factors,
        is_consistent,
        log_weight,
        transitive_closure,
        world_costs,
    )
    from .inference.posterior import Decision, Posterior
    from .inference.worlds import consistent_worlds, count_consistent_worlds
    from .learning.classifier import SupportClassifier
    from .learning.features import pair_features
    from .learning.model_file import load_default_classifier
    from .learning.probabilities import support_probabilities
    from .scene.geometry import Box


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    elif importlib.util.find_spec(f"{__name__}.{name}") is not None:
        value = importlib.import_module(f".{name}", __name__)  # prsr.sim, prsr.io, ...
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


__version__ = "0.1.0"

__all__ = [
    "Box",
    "Decision",
    "PayoffMatrix",
    "Posterior",
    "SupportClassifier",
    "__version__",
    "consistent_worlds",
    "count_consistent_worlds",
    "decide",
    "edge_log_factors",
    "exact_posterior",
    "is_consistent",
    "load_default_classifier",
    "log_weight",
    "pair_features",
    "payoff_matrix",
    "rejection_posterior",
    "sample_posterior",
    "sample_worlds",
    "support_probabilities",
    "transitive_closure",
    "world_costs",
]
