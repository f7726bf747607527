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

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .exceptions import InvalidInputError
from .metrics import (
    _check_support,
    average_entropy,
    balanced_error_rate,
    correct_selection_rate,
    mse_cost,
    random_expected_mse,
    success_rate,
    true_costs,
)
from .policies import (
    DecisionMaker,
    HeightDecisionMaker,
    IndependentDecisionMaker,
    OracleDecisionMaker,
    PayoffDecisionMaker,
    ProbabilityDecisionMaker,
    RandomDecisionMaker,
    _check_boxes,
    _check_points,
)

__all__ = [
    "CRITERIA",
    "Evaluation",
    "IncompleteSet",
    "default_makers",
    "evaluate_sets",
    "sets_from_scene",
]

#: The criteria of Fig. 4 (attribute name, axis label, bin edges).  Per-set success
#: rates of 20 pairs are multiples of 0.05 and BERs often too, so the edges sit
#: between those values; entropies (nats) span [0, ln 2].
CRITERIA = {
    "success_rate": ("classifier success rate", np.linspace(0.475, 1.025, 12)),
    "balanced_error_rate": ("balanced error rate", np.linspace(-0.025, 0.525, 12)),
    "average_entropy": ("average entropy (nats)", np.linspace(0.0, 0.7, 15)),
}


@dataclass(frozen=True, eq=False)
class IncompleteSet:
    """Detected boxes of one scene, its point cloud and the ground truth among the boxes.

    Attributes
    ----------
    boxes : tuple of Box, length r
    points : ndarray of shape (N, 3)
        The whole scene's point cloud (the features read all of it).
    support : ndarray of bool, shape (r, r)
        ``support[i, j]``: removing box i of the set makes box j of the set move.
    scene : int
        Identifier of the scene (e.g. its seed).
    indices : tuple of int
        Positions of the set's boxes in the scene.
    """

    boxes: tuple
    points: np.ndarray
    support: np.ndarray
    scene: int = -1
    indices: tuple = ()

    def __post_init__(self):
        boxes = tuple(_check_boxes(self.boxes))
        support = _check_support(self.support)
        if support.shape[0] != len(boxes):
            raise InvalidInputError(
                f"support has shape {support.shape} but the set has {len(boxes)} boxes."
            )
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "points", _check_points(self.points))
        object.__setattr__(self, "support", support)
        object.__setattr__(self, "indices", tuple(int(i) for i in self.indices))

    @property
    def costs(self) -> np.ndarray:
        """True cost of each box: how many boxes of the set it supports."""
        return true_costs(self.support)


def sets_from_scene(scene, index_sets: Iterable[Sequence[int]], scene_id: int = -1):
    """The :class:`IncompleteSet` of each list of box indices of a scene.

    Parameters
    ----------
    scene : object with ``boxes``, ``points`` and ``support``
        A :class:`prsr.sim.SimulatedScene` or alike; ``support[i, j]``: box i
        supports box j (removal test).
    index_sets : iterable of sequences of int
        Each the scene indices of one set's boxes.
    scene_id : int, default -1
        Recorded as :attr:`IncompleteSet.scene`.

    Returns
    -------
    list of IncompleteSet

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from prsr import Box
    >>> tower = SimpleNamespace(
    ...     boxes=[Box((0.4, 0.4, 0.4), (0, 1, 0.2 + 0.4 * k)) for k in range(3)],
    ...     points=np.zeros((0, 3)), support=np.triu(np.ones((3, 3), bool), 1))
    >>> [s.costs.tolist() for s in sets_from_scene(tower, [(0, 2), (2, 1)])]
    [[1, 0], [0, 1]]
    """
    support = np.asarray(scene.support, dtype=bool)
    n = len(scene.boxes)
    out = []
    for idx in index_sets:
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        if idx.size == 0 or idx.min() < 0 or idx.max() >= n or len(np.unique(idx)) != idx.size:
            raise InvalidInputError(
                f"a set must list distinct box indices in 0..{n - 1}; got {idx.tolist()}."
            )
        out.append(
            IncompleteSet(
                boxes=tuple(scene.boxes[i] for i in idx),
                points=scene.points,
                support=support[np.ix_(idx, idx)],
                scene=scene_id,
                indices=tuple(idx.tolist()),
            )
        )
    return out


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
            ``sets``; ``makers``: name -> ``mse``, ``correct_rate``,
            ``mean_cost_gap``; ``random_expected_mse``; ``classifier``
            (:meth:`classifier_summary`).
        """
        makers = {}
        for name in self.makers:
            gap = self.chosen_costs[name] - self.min_costs
            makers[name] = {
                "mse": self.mse(name),
                "correct_rate": self.correct_rate(name),
                "mean_cost_gap": float(gap.mean()),
            }
        return {
            "sets": self.num_sets,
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
            Bin edges; default those of :data:`CRITERIA`.

        Returns
        -------
        edges : ndarray of shape (b + 1,)
        mse : ndarray of shape (b,)
            NaN for empty bins.
        counts : ndarray of int, shape (b,)
        """
        from .plotting import binned_mse

        x = self._criterion(criterion)
        edges = CRITERIA[criterion][1] if bins is None else bins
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
        from .plotting import plot_binned_mse

        x = self._criterion(criterion)
        keep = np.isfinite(x)
        names = list(self.makers if makers is None else makers)
        label, edges = CRITERIA[criterion]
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
            "pair_counts": dict(self.pair_counts),
        }


def _as_makers(makers) -> dict[str, DecisionMaker]:
    if isinstance(makers, Mapping):
        items = dict(makers)
    else:
        items = {}
        for m in makers:
            if getattr(m, "name", None) in items:
                raise InvalidInputError(
                    f"two decision makers are named {m.name!r}; pass a dict name -> maker."
                )
            items[getattr(m, "name", repr(m))] = m
    if not items:
        raise InvalidInputError("makers is empty: evaluate at least one decision maker.")
    for name, m in items.items():
        if not isinstance(m, DecisionMaker):
            raise InvalidInputError(
                f"makers[{name!r}] must be a prsr.policies.DecisionMaker; got {type(m).__name__}."
            )
    return items


def evaluate_sets(
    sets: Iterable[IncompleteSet],
    makers=None,
    *,
    classifier=None,
    random_state=0,
    progress=None,
) -> Evaluation:
    """Let every decision maker choose in every incomplete set, and score the choices.

    Parameters
    ----------
    sets : iterable of IncompleteSet
    makers : dict of str to DecisionMaker, or sequence of DecisionMaker, optional
        Default: :func:`default_makers` (``classifier``, seed 0).  Makers sharing
        a classifier share one computation of ``P`` per set; the oracle gets the
        set's ground truth.
    classifier : fitted classifier, optional
        For the default makers only.
    random_state : None, int or numpy.random.Generator, default 0
        Passed to the probability-based makers (the sampler, if ``method="mcmc"``).
    progress : callable, optional
        Wraps the iterator over sets (e.g. ``tqdm``).

    Returns
    -------
    Evaluation
        The classifier criteria come from the ``P`` of the first maker that reads it.

    Examples
    --------
    A tower of three boxes seen as one set: the oracle and the height rule take the top.

    >>> from prsr import Box
    >>> boxes = [Box((0.4, 0.4, 0.4), (0, 1, 0.2 + 0.4 * k)) for k in range(3)]
    >>> s = IncompleteSet(boxes, np.zeros((0, 3)), np.triu(np.ones((3, 3), bool), 1))
    >>> ev = evaluate_sets([s], {"height": HeightDecisionMaker(), "oracle": OracleDecisionMaker()})
    >>> ev.chosen["height"].tolist(), ev.mse("height"), ev.random_expected.tolist()
    ([2], 0.0, [1.6666666666666667])
    """
    from ._validation import check_random_state

    rng = check_random_state(random_state)
    makers = _as_makers(default_makers(classifier) if makers is None else makers)
    names = tuple(makers)
    prob_names = [k for k in names if isinstance(makers[k], ProbabilityDecisionMaker)]
    chosen = {k: [] for k in names}
    costs = {k: [] for k in names}
    mpc, rand, sr, ber, ae, size, scene = [], [], [], [], [], [], []
    counts = {"tp": 0, "fn": 0, "fp": 0, "tn": 0}
    iterator = sets if progress is None else progress(sets)
    for s in iterator:
        if not isinstance(s, IncompleteSet):
            raise InvalidInputError(
                f"sets must hold prsr.evaluation.IncompleteSet; got {type(s).__name__}."
            )
        c = s.costs
        cache: dict[int, np.ndarray] = {}
        P_ref = None
        for k in names:
            m = makers[k]
            if isinstance(m, ProbabilityDecisionMaker):
                key = id(m._get_classifier())
                if key not in cache:
                    cache[key] = m.probabilities(s.boxes, s.points)
                P = cache[key]
                if P_ref is None:
                    P_ref = P
                choice = m.choose_from_probabilities(P, s.boxes, random_state=rng)
            else:
                choice = m.choose(s.boxes, s.points, support=s.support)
            chosen[k].append(choice.index)
            costs[k].append(int(c[choice.index]))
        mpc.append(int(c.min()))
        rand.append(random_expected_mse(s.support))
        size.append(len(s.boxes))
        scene.append(s.scene)
        if P_ref is not None and len(s.boxes) >= 2:
            sr.append(success_rate(P_ref, s.support))
            ber.append(balanced_error_rate(P_ref, s.support))
            ae.append(average_entropy(P_ref))
            off = ~np.eye(len(s.boxes), dtype=bool)
            pred, act = P_ref[off] > 0.5, s.support[off]
            counts["tp"] += int(np.sum(pred & act))
            counts["fn"] += int(np.sum(~pred & act))
            counts["fp"] += int(np.sum(pred & ~act))
            counts["tn"] += int(np.sum(~pred & ~act))
        else:
            sr.append(np.nan)
            ber.append(np.nan)
            ae.append(np.nan)
    if not mpc:
        raise InvalidInputError("sets is empty: evaluate at least one incomplete set.")
    return Evaluation(
        makers=names,
        chosen={k: np.asarray(v, dtype=np.int64) for k, v in chosen.items()},
        chosen_costs={k: np.asarray(v, dtype=np.int64) for k, v in costs.items()},
        min_costs=np.asarray(mpc, dtype=np.int64),
        random_expected=np.asarray(rand, dtype=np.float64),
        success_rate=np.asarray(sr, dtype=np.float64),
        balanced_error_rate=np.asarray(ber, dtype=np.float64),
        average_entropy=np.asarray(ae, dtype=np.float64),
        set_size=np.asarray(size, dtype=np.int64),
        scene=np.asarray(scene, dtype=np.int64),
        pair_counts=counts if prob_names else {},
    )
