"""Measure the decision makers the way the paper does (section V.B), and against baselines.

An *incomplete set* (ISet) is a few detected boxes of a scene, the scene's point
cloud, and the ground truth among those boxes.  :func:`evaluate_sets` lets every
decision maker choose a box in every set, computes the support probabilities
``P`` once per set (``P[i, j]`` = P(box i supports box j)) for all the makers
that read them, and returns an :class:`Evaluation`: per set, the true cost of each
maker's choice, the minimum true cost, and the classifier's success rate,
balanced error rate and average entropy on the set (the criteria of Fig. 4).

The paper's two experiments are rebuilt below: the simulated one (Fig. 4,
:func:`simulated_experiment`) and the real configuration of Fig. 6, rebuilt in
simulation (:func:`real_configuration`, :func:`real_configuration_experiment`).

References
----------
.. [1] R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal,
   "Probabilistic Relational Scene Representation and Decision Making Under
   Incomplete Information for Robotic Manipulation Tasks", ICRA 2014, Section V.B.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._moved import moved_names
from ..decision.policies import (
    DecisionMaker,
    HeightDecisionMaker,
    IndependentDecisionMaker,
    OracleDecisionMaker,
    PayoffDecisionMaker,
    RandomDecisionMaker,
)
from ..decision.recommended import RecommendedDecisionMaker
from ..exceptions import InvalidInputError
from ..plotting import binned_mse, plot_binned_mse
from .metrics import (
    correct_selection_rate,
    mse_cost,
)

__all__ = ["CRITERIA", "Evaluation", "default_makers", "fig4_edges", "recommended_makers"]

# Names this module held before issue 12 split it; ``prsr.evaluation.X`` keeps working.
_MOVED = {
    "IncompleteSet": "prsr.experiments.isets",
    "evaluate_sets": "prsr.experiments.isets",
    "sets_from_scene": "prsr.experiments.isets",
    "MOCKUP_OPTIONS": "prsr.experiments.paper",
    "PAPER_REAL": "prsr.experiments.paper",
    "REAL_BOX_TYPES": "prsr.experiments.paper",
    "REAL_TRAINING_LAYOUT": "prsr.experiments.paper",
    "real_configuration": "prsr.experiments.paper",
    "real_configuration_experiment": "prsr.experiments.paper",
    "real_configuration_scene": "prsr.experiments.paper",
    "registration_errors": "prsr.experiments.paper",
    "simulated_experiment": "prsr.experiments.paper",
    "REPRODUCTION_SETTINGS": "prsr.experiments.reproduction",
    "reproduce": "prsr.experiments.reproduction",
    "scene_seeds": "prsr.experiments.reproduction",
    "generate_scenes": "prsr.sim.batch",
    "draw_sets": "prsr.scene.incomplete",
    "PROTOCOLS": "prsr.scene.incomplete",
    "piles_experiment": "prsr.experiments.paper",
    "train_classifier": "prsr.learning.training",
}

__getattr__ = moved_names(__name__, _MOVED)


#: The criteria of Fig. 4: attribute name -> (axis label, bin-edge grid).  Per-set
#: success rates of 20 pairs are multiples of 0.05, so those edges sit halfway
#: between; BERs lie in [0, 1] and entropies (nats) in [0, ln 2].  The figures use
#: the bins of the grid that the data reach (:func:`fig4_edges`).
CRITERIA = {
    "success_rate": ("classifier success rate", np.linspace(-0.025, 1.025, 22)),
    "balanced_error_rate": ("balanced error rate", np.linspace(-0.025, 1.025, 22)),
    "average_entropy": ("average entropy (nats)", np.linspace(0.0, 0.7, 15)),
}


def fig4_edges(criterion: str, values) -> np.ndarray:
    """The bin edges of :data:`CRITERIA` for a criterion, trimmed to the bins the values reach.

    >>> fig4_edges("success_rate", [0.8, 0.95, 1.0]).round(3).tolist()
    [0.775, 0.825, 0.875, 0.925, 0.975, 1.025]
    """
    grid = CRITERIA[criterion][1]
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return grid
    lo = max(0, int(np.searchsorted(grid, x.min(), side="right")) - 1)
    hi = min(len(grid) - 1, int(np.searchsorted(grid, x.max(), side="left")))
    return grid[lo : max(hi, lo + 1) + 1]


def default_makers(classifier=None, random_state=0) -> dict[str, DecisionMaker]:
    """The five decision makers compared in the evaluation, by name.

    Parameters
    ----------
    classifier : fitted classifier, optional
        Shared by the makers that read ``P`` (None: the default model).
    random_state : None, int or numpy.random.Generator, default 0
        Seed of the random decision maker.

    Returns
    -------
    dict of str to DecisionMaker
        "SVM+payoff", "independent", "height", "random", "oracle".
    """
    makers = [
        PayoffDecisionMaker(classifier),
        IndependentDecisionMaker(classifier),
        HeightDecisionMaker(),
        RandomDecisionMaker(random_state),
        OracleDecisionMaker(),
    ]
    return {m.name: m for m in makers}


def recommended_makers(classifier=None) -> dict[str, DecisionMaker]:
    """The recommended decision maker for in-set evaluations, as it is and without unseen load.

    In an incomplete set every box of the scene outside the set counts as undetected:
    the cloud sees it, and the recommended maker charges its load to the set box it
    rests on (:func:`prsr.decision.evidence.unseen_load`), while the in-set cost
    counts only the boxes of the set.  "recommended, no unseen load" is the same
    maker with that term off (``use_unseen_load=False``: hard factors and height
    ties only), the variant the in-set cost can judge on its own terms.

    Both decide sets of up to :data:`prsr.decision.AUTO_EXACT_MAX_N` boxes by exact
    enumeration, which draws no random numbers: evaluated beside
    :func:`default_makers`, they leave the random maker's draws unchanged.

    Parameters
    ----------
    classifier : fitted classifier, optional
        As in :func:`default_makers`.

    Returns
    -------
    dict of str to DecisionMaker
        "recommended", "recommended, no unseen load".
    """
    return {
        "recommended": RecommendedDecisionMaker(classifier),
        "recommended, no unseen load": RecommendedDecisionMaker(classifier, use_unseen_load=False),
    }


@dataclass(frozen=True)
class Evaluation:
    """Per-set results of some decision makers on some incomplete sets.

    Attributes
    ----------
    makers : tuple of str
        Names of the decision makers, in order.
    chosen : dict of str to ndarray of int, shape (s,)
        Index (in its set) of the box each maker chose.
    chosen_costs : dict of str to ndarray of int, shape (s,)
        DMC: true cost of that box.
    min_costs : ndarray of int, shape (s,)
        MPC: minimum true cost in each set.
    random_expected : ndarray of shape (s,)
        Closed-form expected squared gap of a uniform random choice in each set.
    success_rate, balanced_error_rate, average_entropy : ndarray of shape (s,)
        The classifier's criteria on each set (NaN without a maker reading ``P``).
    set_size : ndarray of int, shape (s,)
    scene : ndarray of int, shape (s,)
        The scene (seed) each set came from.
    indices : tuple of tuple of int
        Positions of each set's boxes in its scene.
    transitive_truth : ndarray of bool, shape (s,)
        Whether the set's ground truth is transitive (a consistent world).  The
        default ``"contact"`` labels always are; ``"removal"`` labels need not be: X may
        shift Y enough to count while Y's load stays put.
    pair_counts : dict
        Pairs pooled over all sets: ``tp``, ``fn``, ``fp``, ``tn`` (SUPP positive).
    """

    makers: tuple
    chosen: dict
    chosen_costs: dict
    min_costs: np.ndarray
    random_expected: np.ndarray
    success_rate: np.ndarray
    balanced_error_rate: np.ndarray
    average_entropy: np.ndarray
    set_size: np.ndarray
    scene: np.ndarray
    indices: tuple = ()
    transitive_truth: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    pair_counts: dict = field(default_factory=dict)

    @property
    def num_sets(self) -> int:
        """Number of sets evaluated."""
        return int(self.min_costs.size)

    def mse(self, maker: str) -> float:
        """MSE(cost) (Eq. 14) of one maker over all sets."""
        return mse_cost(self._costs(maker), self.min_costs)

    def correct_rate(self, maker: str) -> float:
        """Share of sets in which the maker chose a box of minimum true cost."""
        return correct_selection_rate(self._costs(maker), self.min_costs)

    def _costs(self, maker: str) -> np.ndarray:
        if maker not in self.chosen_costs:
            raise InvalidInputError(f"no decision maker {maker!r}; evaluated: {list(self.makers)}.")
        return self.chosen_costs[maker]

    def classifier_summary(self) -> dict:
        """The classifier over all pairs of all sets, and its per-set criteria averaged."""
        c = self.pair_counts
        if not c:
            return {}
        supp = c["tp"] + c["fn"]
        not_supp = c["tn"] + c["fp"]
        tpr = c["tp"] / supp if supp else float("nan")
        tnr = c["tn"] / not_supp if not_supp else float("nan")
        return {
            "pairs": supp + not_supp,
            "supp_pairs": supp,
            "supp_success": tpr,
            "not_supp_success": tnr,
            "pooled_balanced_error_rate": 1.0 - 0.5 * (tpr + tnr),
            "pooled_success_rate": (c["tp"] + c["tn"]) / max(1, supp + not_supp),
            "mean_set_success_rate": float(np.nanmean(self.success_rate)),
            "mean_set_balanced_error_rate": float(np.nanmean(self.balanced_error_rate)),
            "mean_set_average_entropy": float(np.nanmean(self.average_entropy)),
        }

    def summary(self) -> dict:
        """Every metric, per maker, plus the random maker's closed-form expectation.

        Returns
        -------
        dict
            ``sets``; ``transitive_truth_share``; ``makers``: name -> ``mse``,
            ``correct_rate``, ``mean_cost_gap``, ``mse_transitive_truth`` (over the
            sets whose ground truth is transitive); ``random_expected_mse``;
            ``classifier`` (:meth:`classifier_summary`).
        """
        makers = {}
        t = self.transitive_truth
        for name in self.makers:
            gap = self.chosen_costs[name] - self.min_costs
            makers[name] = {
                "mse": self.mse(name),
                "correct_rate": self.correct_rate(name),
                "mean_cost_gap": float(gap.mean()),
                "mse_transitive_truth": float(np.mean(gap[t] ** 2)) if t.any() else float("nan"),
            }
        return {
            "sets": self.num_sets,
            "transitive_truth_share": float(t.mean()) if t.size else float("nan"),
            "makers": makers,
            "random_expected_mse": float(self.random_expected.mean()),
            "classifier": self.classifier_summary(),
        }

    def binned(self, criterion: str, maker: str, bins=None):
        """MSE(cost) of one maker per bin of a criterion (Fig. 4).

        Parameters
        ----------
        criterion : {"success_rate", "balanced_error_rate", "average_entropy"}
        maker : str
        bins : sequence of float, optional
            Bin edges; default :func:`fig4_edges`.

        Returns
        -------
        edges : ndarray of shape (b + 1,)
        mse : ndarray of shape (b,)
            NaN for empty bins.
        counts : ndarray of int, shape (b,)
        """

        x = self._criterion(criterion)
        edges = fig4_edges(criterion, x) if bins is None else bins
        keep = np.isfinite(x)
        return binned_mse(x[keep], self._costs(maker)[keep], self.min_costs[keep], bins=edges)

    def _criterion(self, criterion: str) -> np.ndarray:
        if criterion not in CRITERIA:
            raise InvalidInputError(
                f"criterion must be one of {list(CRITERIA)}; got {criterion!r}."
            )
        return getattr(self, criterion)

    def plot(self, criterion: str, makers: Sequence[str] | None = None, axes=None):
        """Draw Fig. 4 for one criterion: MSE(cost) per bin, with the sets per bin below.

        Uses :func:`prsr.plotting.plot_binned_mse`; returns its (Axes, Axes).
        """

        x = self._criterion(criterion)
        keep = np.isfinite(x)
        names = list(self.makers if makers is None else makers)
        label = CRITERIA[criterion][0]
        edges = fig4_edges(criterion, x)
        return plot_binned_mse(
            x[keep],
            {name: self._costs(name)[keep] for name in names},
            self.min_costs[keep],
            bins=edges,
            xlabel=label,
            axes=axes,
        )

    def subset(self, mask) -> Evaluation:
        """The evaluation restricted to some sets (boolean mask or indices)."""
        mask = np.asarray(mask)
        return Evaluation(
            makers=self.makers,
            chosen={k: v[mask] for k, v in self.chosen.items()},
            chosen_costs={k: v[mask] for k, v in self.chosen_costs.items()},
            min_costs=self.min_costs[mask],
            random_expected=self.random_expected[mask],
            success_rate=self.success_rate[mask],
            balanced_error_rate=self.balanced_error_rate[mask],
            average_entropy=self.average_entropy[mask],
            set_size=self.set_size[mask],
            scene=self.scene[mask],
            indices=tuple(self.indices[k] for k in np.arange(self.num_sets)[mask]),
            transitive_truth=self.transitive_truth[mask],
            pair_counts={},
        )

    def to_dict(self) -> dict:
        """Plain lists and numbers (for JSON)."""
        return {
            "makers": list(self.makers),
            "chosen": {k: v.tolist() for k, v in self.chosen.items()},
            "chosen_costs": {k: v.tolist() for k, v in self.chosen_costs.items()},
            "min_costs": self.min_costs.tolist(),
            "random_expected": self.random_expected.tolist(),
            "success_rate": self.success_rate.tolist(),
            "balanced_error_rate": self.balanced_error_rate.tolist(),
            "average_entropy": self.average_entropy.tolist(),
            "set_size": self.set_size.tolist(),
            "scene": self.scene.tolist(),
            "indices": [list(i) for i in self.indices],
            "transitive_truth": self.transitive_truth.tolist(),
            "pair_counts": dict(self.pair_counts),
        }


# ----------------------------------------------------------------- the experiments


# ------------------------------------------------------------- the reproduction
