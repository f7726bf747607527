"""prsr: probabilistic support relations and the decision which box to unload first.

An implementation of Mojtahedzadeh et al., "Probabilistic Relational Scene
Representation and Decision Making Under Incomplete Information for Robotic
Manipulation Tasks" (ICRA 2014).  ``P[i, j]`` is everywhere the probability
that object i supports object j.
"""

from .classifier import SupportClassifier, load_default_classifier, support_probabilities
from .decision import decide
from .exact import PayoffMatrix, exact_posterior, payoff_matrix
from .features import pair_features
from .geometry import Box
from .mcmc import rejection_posterior, sample_posterior, sample_worlds
from .model import edge_log_factors, is_consistent, log_weight, transitive_closure, world_costs
from .posterior import Decision, Posterior
from .worlds import consistent_worlds, count_consistent_worlds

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
