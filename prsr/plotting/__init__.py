"""Figures: the scene in 3D, the support graph, marginals, the payoff matrix, the paper's plots.

matplotlib (and networkx) are imported inside the functions, so ``import prsr``
stays light and works on machines without a display.  Every function draws on
the ``ax`` it is given (or on a new figure) and returns the axes it drew on, so
figures compose: ``plot_marginals(M, ax=axes[0]); plot_support_graph(P, ax=axes[1])``.
Matrices follow the library's convention: ``M[i, j]`` is about object i
supporting object j.
"""

from ._matrices import (
    binned_mse,
    plot_binned_mse,
    plot_confusion_matrix,
    plot_marginals,
    plot_payoff_matrix,
)
from ._scene import oblique_layout, plot_decision, plot_scene, plot_support_graph

__all__ = [
    "binned_mse",
    "oblique_layout",
    "plot_binned_mse",
    "plot_confusion_matrix",
    "plot_decision",
    "plot_marginals",
    "plot_payoff_matrix",
    "plot_scene",
    "plot_support_graph",
]
