"""prsr: probabilistic support relations and the decision which box to unload first.

An implementation of Mojtahedzadeh et al., "Probabilistic Relational Scene
Representation and Decision Making Under Incomplete Information for Robotic
Manipulation Tasks" (ICRA 2014).  ``P[i, j]`` is everywhere the probability
that object i supports object j.
"""

from .geometry import Box
from .model import edge_log_factors, is_consistent, log_weight, transitive_closure, world_costs
from .posterior import Decision, Posterior

__version__ = "0.1.0"

__all__ = [
    "Box",
    "Decision",
    "Posterior",
    "__version__",
    "edge_log_factors",
    "is_consistent",
    "log_weight",
    "transitive_closure",
    "world_costs",
]
