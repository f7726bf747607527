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

import itertools
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from .exceptions import InvalidInputError
from .geometry import Box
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
from .model import is_consistent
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
    "MOCKUP_OPTIONS",
    "PAPER_REAL",
    "PROTOCOLS",
    "REAL_BOX_TYPES",
    "REAL_TRAINING_LAYOUT",
    "Evaluation",
    "IncompleteSet",
    "default_makers",
    "draw_sets",
    "evaluate_sets",
    "fig4_edges",
    "generate_scenes",
    "piles_experiment",
    "real_configuration",
    "real_configuration_experiment",
    "real_configuration_scene",
    "registration_errors",
    "sets_from_scene",
    "simulated_experiment",
    "train_classifier",
]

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


@dataclass(frozen=True, eq=False)
class IncompleteSet:
    """Detected boxes of one scene, its point cloud and the ground truth among the boxes.

    Attributes
    ----------
    boxes : tuple of Box, length r
    points : ndarray of shape (N, 3)
        The whole scene's point cloud (the features read all of it).
    support : ndarray of bool, shape (r, r)
        ``support[i, j]``: box i of the set supports box j of the set (ground truth).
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
        supports box j (the simulator's ground truth).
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
        from .plotting import binned_mse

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
        from .plotting import plot_binned_mse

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
    mpc, rand, sr, ber, ae, size, scene, indices, transitive = ([] for _ in range(9))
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
        indices.append(s.indices)
        transitive.append(is_consistent(s.support))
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
        indices=tuple(indices),
        transitive_truth=np.asarray(transitive, dtype=bool),
        pair_counts=counts if prob_names else {},
    )


# ----------------------------------------------------------------- the experiments

#: The paper's numbers (section V.B.2, Fig. 6c): share of correct selections by the
#: SVM+payoff maker per set size r, and the worst-case MSE(cost) of both makers.
PAPER_REAL = {
    "correct_rate": {3: 0.905, 4: 0.81, 5: 0.62},
    "worst_mse": {"SVM+payoff": 0.5, "random": 3.5},
}

#: The four carton sizes (m) and masses (kg) of the rebuilt real configuration.
REAL_BOX_TYPES = (
    ((0.60, 0.40, 0.40), 10.0),
    ((0.40, 0.30, 0.30), 5.0),
    ((0.50, 0.35, 0.25), 6.0),
    ((0.30, 0.25, 0.20), 3.0),
)

#: The mock-up container and the sensor looking into it (simulator options).
MOCKUP_OPTIONS = {
    "width": 2.0,
    "height": 1.3,
    "length": 1.5,
    "camera_position": (0.0, -0.5, 1.0),
    "camera_pitch": -25.0,
}

#: Layout of the training configurations of the real-configuration classifier:
#: 10 to 20 cartons of the four sizes, dropped near the back of the mock-up.
REAL_TRAINING_LAYOUT = {
    "min_boxes": 10,
    "max_boxes": 20,
    "box_types": REAL_BOX_TYPES,
    "depth_scale": 0.3,
}

# (type, centre (m), extrinsic z-y-x Euler angles (degrees)) of the seven cartons.
_REAL_PILE = (
    (0, (-0.450, 1.297, 0.200), (0.0, 0.0, 0.0)),  # 1: floor, left, at the back wall
    (0, (0.300, 1.297, 0.200), (0.0, 0.0, 0.0)),  # 2: floor, right, at the back wall
    (2, (-0.075, 1.322, 0.525), (0.0, 0.0, 0.0)),  # 3: bridging 1 and 2
    (1, (-0.100, 1.347, 0.800), (0.0, 0.0, 0.0)),  # 4: on the bridge
    (1, (-0.500, 0.927, 0.150), (0.0, 0.0, 0.0)),  # 5: floor, in front of 1
    (3, (0.777, 1.300, 0.176), (0.0, 44.1, 0.0)),  # 6: on end, leaning on 2's side
    (2, (-0.500, 0.982, 0.495), (90.0, 0.0, 17.6)),  # 7: tilted, resting on 5 and 1
)


def real_configuration() -> list:
    """The seven cartons of the rebuilt real configuration (after the paper's Fig. 6a).

    Four carton sizes (:data:`REAL_BOX_TYPES`) in the mock-up container of
    :data:`MOCKUP_OPTIONS`, not a neat grid: two cartons on the floor with a
    third bridging them and a fourth on the bridge, a carton standing on end and
    leaning on the side of another, and a carton lying tilted with its back on one
    carton and its front on a lower one.  The poses are at rest (as registered from
    a scan); :func:`real_configuration_scene` settles, scans and labels them.

    Returns
    -------
    list of Box, length 7

    Examples
    --------
    >>> boxes = real_configuration()
    >>> len(boxes), len({b.size for b in boxes})
    (7, 4)
    """
    from scipy.spatial.transform import Rotation

    boxes = []
    for kind, centre, euler in _REAL_PILE:
        size, mass = REAL_BOX_TYPES[kind]
        q = Rotation.from_euler("zyx", euler, degrees=True).as_quat()
        boxes.append(Box(size=size, position=centre, orientation=tuple(q), mass=mass))
    return boxes


def real_configuration_scene(seed: int = 0):
    """The rebuilt real configuration, settled, scanned and labelled (default labeller).

    Parameters
    ----------
    seed : int, default 0
        Seed of the sensor noise.

    Returns
    -------
    prsr.sim.SimulatedScene
    """
    from .sim import simulate_configuration

    return simulate_configuration(real_configuration(), seed=seed, **MOCKUP_OPTIONS)


def _scene_job(job):
    seed, options = job
    from .sim import generate_scene

    return generate_scene(seed, **options)


def generate_scenes(
    seeds: Sequence[int],
    options: Mapping | None = None,
    *,
    processes: int | None = None,
    cache_dir=None,
    progress=None,
    executor=None,
) -> list:
    """Random scenes of the simulator, one per seed, in parallel and cached on disk.

    Parameters
    ----------
    seeds : sequence of int
        Seeds of :func:`prsr.sim.generate_scene`.
    options : mapping, optional
        Simulator options (layout, container, sensor, ...).
    processes : int, optional
        Worker processes (default: the number of cores; 1 runs in this process).
    cache_dir : path, optional
        Scenes are read from / written to ``cache_dir/scene-<seed>.npz`` (a
        rerun, or a run after an interruption, simulates only what is missing).
        Change the directory when you change ``options``.  The files are read and
        written by this process, so that remote workers need no access to them.
    progress : callable, optional
        Wraps the iterator over finished scenes (e.g. ``functools.partial(tqdm,
        total=len(seeds))``).
    executor : concurrent.futures.Executor, optional
        Makes the scenes instead of a process pool (e.g. a Dask cluster's
        ``client.get_executor()``); ``processes`` must then be None.

    Returns
    -------
    list of prsr.sim.SimulatedScene, in the order of ``seeds``
    """
    from .sim import SimulatedScene
    from .sim._options import make_options

    if executor is not None and processes is not None:
        raise InvalidInputError(
            f"give processes or executor, not both; got processes={processes} and an executor."
        )
    options = dict(options or {})
    paths = [None] * len(seeds)
    if cache_dir is not None:
        os.makedirs(cache_dir, exist_ok=True)
        paths = [os.path.join(os.fspath(cache_dir), f"scene-{int(s)}.npz") for s in seeds]
    labeller = make_options(options).ground_truth.labeller
    cached = {}
    for k, path in enumerate(paths):
        if path is not None and os.path.exists(path):
            scene = SimulatedScene.from_npz(path)
            # a cache labelled by another rule is made again, never mixed in silently
            if scene.labeller == labeller:
                cached[k] = scene
    todo = [k for k in range(len(paths)) if k not in cached]
    jobs = [(int(seeds[k]), options) for k in todo]

    def in_order(fresh):
        fresh = iter(fresh)
        missing = set(todo)
        for k, path in enumerate(paths):
            if k in missing:
                scene = next(fresh)
                if path is not None:
                    scene.to_npz(path)
            else:
                scene = cached.pop(k)
            yield scene

    def collect(fresh):
        results = in_order(fresh)
        return list(results if progress is None else progress(results))

    if executor is not None:
        return collect(executor.map(_scene_job, jobs))
    processes = (os.cpu_count() or 1) if processes is None else int(processes)
    if processes <= 1 or len(jobs) <= 1:
        return collect(map(_scene_job, jobs))
    with ProcessPoolExecutor(max_workers=processes) as pool:
        return collect(pool.map(_scene_job, jobs))


#: The two kinds of incomplete sets: random detected boxes (the paper's ISets) and
#: local ones, a detected box and its nearest detected neighbours (:mod:`prsr.local_sets`).
PROTOCOLS = ("random", "local")


def _check_protocol(protocol: str) -> str:
    if protocol not in PROTOCOLS:
        raise InvalidInputError(f"protocol must be one of {list(PROTOCOLS)}; got {protocol!r}.")
    return protocol


def _num_sets(scene, size: int, protocol: str = "random") -> int:
    """Distinct incomplete sets of ``size`` boxes (strict subsets of the detectable ones)."""
    c = len(scene.detectable)
    if size >= c:
        return 0
    if protocol == "local":
        from .local_sets import local_incomplete_sets

        return len(local_incomplete_sets(scene, size=size, num_sets=None))
    return math.comb(c, size)


def draw_sets(
    scene, size: int, num_sets: int, random_state=None, protocol: str = "random"
) -> list[np.ndarray]:
    """Up to ``num_sets`` distinct incomplete sets of ``size`` detectable boxes of a scene.

    ``protocol="random"``: :func:`prsr.sim.incomplete_sets` (the simulator's
    definition of the paper's ISets: random strict subsets of the detectable
    boxes); ``"local"``: :func:`prsr.local_sets.local_incomplete_sets` (a detected
    box and its ``size - 1`` nearest detected neighbours).  Capped at the number of
    distinct sets the scene holds instead of refusing more.

    Parameters
    ----------
    scene : prsr.sim.SimulatedScene
    size : int
        Boxes per set (the paper: 5).
    num_sets : int
        Sets wanted; fewer come back when the scene has fewer distinct sets.
    random_state : None, int or numpy.random.Generator
    protocol : {"random", "local"}, default "random"

    Returns
    -------
    list of ndarray of int
        Sorted scene indices of each set's boxes.
    """
    from ._validation import check_positive_int

    _check_protocol(protocol)
    size = check_positive_int(size, "size", minimum=1)
    num_sets = min(
        check_positive_int(num_sets, "num_sets", minimum=1), _num_sets(scene, size, protocol)
    )
    if num_sets == 0:
        return []
    if protocol == "local":
        from .local_sets import local_incomplete_sets as draw
    else:
        from .sim import incomplete_sets as draw
    return draw(scene, size=size, num_sets=num_sets, random_state=random_state)


def train_classifier(
    scenes,
    *,
    pairs: str = "all",
    sets_per_scene: int = 5,
    protocol: str = "random",
    random_state=0,
    **classifier_options,
):
    """Fit a :class:`prsr.classifier.SupportClassifier` on the labelled pairs of some scenes.

    ``pairs="all"`` takes every ordered pair of detected boxes, the paper's training
    for its real configuration (section V.A.2); ``pairs="sets"`` the pairs of
    ``sets_per_scene`` random incomplete sets of 5 detected boxes per scene, as
    for its simulated configurations (section V.A.1).  The folds of the grid
    search are grouped by scene.

    Parameters
    ----------
    scenes : sequence of prsr.sim.SimulatedScene
    pairs : {"all", "sets"}, default "all"
    sets_per_scene : int, default 5
    protocol : {"random", "local"}, default "random"
        The kind of incomplete sets for ``pairs="sets"`` (:func:`draw_sets`).
    random_state : int, default 0
        Seeds the set draws and the classifier (fold shuffling).
    **classifier_options
        Further :class:`SupportClassifier` parameters (``param_grid``, ``cv``, ...).

    Returns
    -------
    SupportClassifier
        Fitted; ``training_`` records the scenes, pairs and SUPP pairs used.
    """
    from functools import partial

    from .classifier import SupportClassifier
    from .training import training_pairs

    scenes = list(scenes)
    data = training_pairs(
        scenes,
        pairs=pairs,
        set_size=5,
        num_sets=sets_per_scene,
        random_state=random_state,
        draw_sets=partial(draw_sets, protocol=_check_protocol(protocol)),
    )
    clf = SupportClassifier(random_state=random_state, **classifier_options)
    clf.fit(data.X, data.y, groups=data.scene)
    clf.training_ = {
        "scenes": len(scenes),
        "scene_seeds": [int(s.seed) for s in scenes],
        "pairs": len(data),
        "supp_pairs": int(data.y.sum()),
        "pairs_from": pairs if pairs == "all" else f"{protocol} sets",
    }
    return clf


def simulated_experiment(
    scenes: Sequence,
    classifier=None,
    *,
    num_sets: int = 493,
    set_size: int = 5,
    protocol: str = "random",
    random_state=0,
    progress=None,
) -> Evaluation:
    """The paper's simulated evaluation (section V.B.1, Fig. 4).

    ``num_sets`` incomplete sets of ``set_size`` detected boxes, spread evenly over
    the test scenes (configurations never used to train ``classifier``), scored for
    every default decision maker.  ``protocol`` chooses random sets (the paper's) or
    local ones (:func:`draw_sets`).

    Parameters
    ----------
    scenes : sequence of prsr.sim.SimulatedScene
        Test configurations.
    classifier : fitted classifier, optional
        None: the default model.
    num_sets, set_size : int
        The paper: 493 sets of 5 boxes.
    random_state : int, default 0
        Seeds the set draws and the random decision maker.
    progress : callable, optional
        Wraps the iterator over sets.

    Returns
    -------
    Evaluation
    """
    from ._validation import check_positive_int, check_random_state

    num_sets = check_positive_int(num_sets, "num_sets")
    _check_protocol(protocol)
    scenes = list(scenes)
    if not scenes:
        raise InvalidInputError("scenes is empty: give the test configurations.")
    rng = check_random_state(random_state)
    # Sets spread evenly; scenes with few detectable boxes hold fewer distinct sets, so
    # the others give more until num_sets are drawn.
    seed = int(rng.integers(2**63 - 1))
    per_scene = math.ceil(num_sets / len(scenes))
    while True:
        draws = check_random_state(seed)
        picks = [draw_sets(scene, set_size, per_scene, draws, protocol) for scene in scenes]
        total = sum(len(p) for p in picks)
        capacity = sum(_num_sets(scene, set_size, protocol) for scene in scenes)
        if total >= num_sets or total >= capacity:
            break
        per_scene += 1
    if total < num_sets:
        raise InvalidInputError(
            f"the {len(scenes)} scenes hold only {total} distinct {protocol} sets of "
            f"{set_size} detectable boxes; num_sets = {num_sets}. Give more scenes."
        )
    # keep num_sets: round-robin over the scenes (every scene's first sets first)
    ranked = []
    for scene, p in zip(scenes, picks):
        for rank, one in enumerate(sets_from_scene(scene, p, scene_id=scene.seed)):
            ranked.append((rank, len(ranked), one))
    keep = sorted(ranked, key=lambda t: (t[0], t[1]))[:num_sets]
    sets = [one for _, _, one in sorted(keep, key=lambda t: t[1])]
    makers = default_makers(classifier, random_state=rng)
    return evaluate_sets(sets, makers, random_state=rng, progress=progress)


def registration_errors(
    boxes, position_sigma: float, yaw_sigma: float, random_state=None, size_sigma: float = 0.0
):
    """The boxes as a registration from a real scan might give them: poses with errors.

    Each centre moves by a Gaussian of ``position_sigma`` metres along every axis
    and each box turns about the vertical by a Gaussian of ``yaw_sigma`` degrees;
    with ``size_sigma`` > 0 each extent also changes by a Gaussian of that many
    metres (kept at 2 cm or more).  Models the cuboid fitting of the paper's Fig.
    6b, which the simulated pile does not have.

    Parameters
    ----------
    boxes : sequence of Box
    position_sigma : float
        Standard deviation (m) of the centre error per axis.
    yaw_sigma : float
        Standard deviation (degrees) of the yaw error.
    random_state : None, int or numpy.random.Generator
    size_sigma : float, default 0
        Standard deviation (m) of the error of each extent.

    Returns
    -------
    list of Box

    Examples
    --------
    >>> b = [Box((0.4, 0.4, 0.4), (0.0, 1.0, 0.2))]
    >>> registration_errors(b, 0.0, 0.0, random_state=0)[0].position == b[0].position
    True
    """
    from scipy.spatial.transform import Rotation

    from ._validation import check_random_state

    for name, value in (
        ("position_sigma", position_sigma),
        ("yaw_sigma", yaw_sigma),
        ("size_sigma", size_sigma),
    ):
        if not (np.isfinite(value) and value >= 0):
            raise InvalidInputError(f"{name} must be a finite number >= 0; got {value!r}.")
    rng = check_random_state(random_state)
    out = []
    for b in _check_boxes(boxes):
        shift = rng.normal(0.0, position_sigma, 3) if position_sigma > 0 else np.zeros(3)
        yaw = rng.normal(0.0, yaw_sigma) if yaw_sigma > 0 else 0.0
        q = Rotation.from_euler("z", yaw, degrees=True) * Rotation.from_quat(b.orientation)
        moved = b.moved(position=tuple(np.add(b.position, shift)), orientation=tuple(q.as_quat()))
        if size_sigma > 0:  # drawn after the pose, so that pose-only draws stay as they were
            size = np.maximum(np.add(b.size, rng.normal(0.0, size_sigma, 3)), 0.02)
            moved = Box(
                size=tuple(size),
                position=moved.position,
                orientation=moved.orientation,
                mass=b.mass,
            )
        out.append(moved)
    return out


def piles_experiment(
    piles,
    classifier,
    *,
    sizes: Sequence[int] = (3, 4, 5),
    registration: tuple[float, float, float] = (0.0, 0.0, 0.0),
    random_state=0,
) -> dict[int, Evaluation]:
    """Fig. 6c on several piles: every set of r boxes of every pile, pooled per r.

    Parameters
    ----------
    piles : sequence of prsr.sim.SimulatedScene
        E.g. the scenes of :func:`prsr.sim.piles.accepted_piles`.
    classifier : fitted classifier
    sizes : sequence of int, default (3, 4, 5)
    registration : (float, float, float), default (0, 0, 0)
        Position (m), yaw (degrees) and size (m) standard deviations of the
        registration errors the makers see (:func:`registration_errors`, one draw per
        pile); the ground truth stays that of the true boxes.
    random_state : int, default 0
        Seeds the registration errors and the random decision maker.

    Returns
    -------
    dict of int to Evaluation
        The sets of all piles for each r (``Evaluation.scene`` names the pile).
    """
    from types import SimpleNamespace

    from ._validation import check_random_state

    rng = check_random_state(random_state)
    position_sigma, yaw_sigma, size_sigma = registration
    seen = []
    for pile in piles:
        boxes = registration_errors(
            pile.boxes, position_sigma, yaw_sigma, random_state=rng, size_sigma=size_sigma
        )
        seen.append(
            SimpleNamespace(boxes=boxes, points=pile.points, support=pile.support, seed=pile.seed)
        )
    out = {}
    for r in sizes:
        sets = []
        for pile in seen:
            n = len(pile.boxes)
            if not 1 <= int(r) <= n:
                raise InvalidInputError(f"set sizes must lie in 1..{n}; got {r}.")
            sets.extend(sets_from_scene(pile, itertools.combinations(range(n), int(r)), pile.seed))
        out[int(r)] = evaluate_sets(sets, default_makers(classifier, rng), random_state=rng)
    return out


def real_configuration_experiment(
    scene,
    classifier,
    *,
    sizes: Sequence[int] = (3, 4, 5),
    registration_noise: tuple[float, float] = (0.0, 0.0),
    random_state=0,
) -> dict[int, Evaluation]:
    """The paper's real-configuration experiment (section V.B.2, Fig. 6c), rebuilt.

    Every incomplete set of r boxes of the configuration, for each r in ``sizes``.

    Parameters
    ----------
    scene : prsr.sim.SimulatedScene
        The configuration (:func:`real_configuration_scene`).
    classifier : fitted classifier
        Trained on configurations of the same box sizes (:func:`train_classifier`).
    sizes : sequence of int, default (3, 4, 5)
    registration_noise : (float, float), default (0, 0)
        Position (m) and yaw (degrees) standard deviations of the pose errors the
        decision makers see (:func:`registration_errors`, one draw for all sets, as
        one registration of one scan); the ground truth stays that of the true poses.
    random_state : int, default 0
        Seeds the random decision maker and the registration errors.

    Returns
    -------
    dict of int to Evaluation
    """
    from types import SimpleNamespace

    from ._validation import check_random_state

    rng = check_random_state(random_state)
    n = len(scene.boxes)
    if any(registration_noise):
        seen = registration_errors(scene.boxes, *registration_noise, random_state=rng)
        scene = SimpleNamespace(
            boxes=seen, points=scene.points, support=scene.support, seed=scene.seed
        )
    out = {}
    for r in sizes:
        if not 1 <= int(r) <= n:
            raise InvalidInputError(f"set sizes must lie in 1..{n}; got {r}.")
        sets = sets_from_scene(scene, itertools.combinations(range(n), int(r)), scene.seed)
        out[int(r)] = evaluate_sets(sets, default_makers(classifier, rng), random_state=rng)
    return out


# ------------------------------------------------------------- the reproduction

#: Settings of :func:`reproduce`: the full run and the reduced one (``small=True``).
REPRODUCTION_SETTINGS = {
    "full": {
        "sim_test_scenes": 50,
        "sim_num_sets": 493,
        "sim_train_scenes": 40,
        "sim_train_sets_per_scene": 5,
        "sim_layout": {},
        "real_train_scenes": 20,
        "registration_noise": [[0.01, 2.0], [0.02, 5.0], [0.04, 10.0]],
        "registration_draws": 10,
        "piles": 5,
        "pile_registration": [0.02, 5.0, 0.02],
        "pile_sensor": {},
        "classifier_options": {},
    },
    "small": {
        "sim_test_scenes": 4,
        "sim_num_sets": 40,
        "sim_train_scenes": 6,
        "sim_train_sets_per_scene": 5,
        "sim_layout": {},
        "real_train_scenes": 6,
        "registration_noise": [[0.02, 5.0]],
        "registration_draws": 2,
        "piles": 2,
        "pile_registration": [0.02, 5.0, 0.02],
        "pile_sensor": {"resolution": [320, 240]},
        "classifier_options": {"param_grid": {"C": [1.0, 10.0], "gamma": [0.01, 0.1]}, "cv": 3},
    },
}

_SCENE_STREAMS = {"sim_test": 1, "sim_train": 2, "real_train": 3}


def scene_seeds(seed: int, stream: str, count: int) -> list[int]:
    """Seeds of the scenes of one stream of the reproduction (disjoint streams).

    Derived with :func:`prsr.sim.derive_seed` from (``seed``, stream, k), reduced
    to 63 bits so that they fit int64 arrays.

    >>> scene_seeds(0, "sim_test", 2) == scene_seeds(0, "sim_test", 2) != scene_seeds(
    ...     0, "sim_train", 2)
    True
    """
    from .sim import derive_seed

    return [derive_seed(seed, _SCENE_STREAMS[stream], k) % 2**63 for k in range(count)]


def _metadata_seeds(meta) -> set[int]:
    """Every integer listed under a key naming seeds anywhere in a model's metadata."""
    found: set[int] = set()
    if isinstance(meta, Mapping):
        for key, value in meta.items():
            if "seed" in str(key).lower():
                values = value if isinstance(value, (list, tuple)) else [value]
                found.update(int(v) for v in values if isinstance(v, (int, np.integer)))
            found |= _metadata_seeds(value)
    elif isinstance(meta, (list, tuple)):
        for value in meta:
            found |= _metadata_seeds(value)
    return found


def _options_key(options: Mapping) -> str:
    """A short digest of simulator options: cached scenes are kept per option set."""
    import hashlib
    import json

    text = json.dumps(dict(options), sort_keys=True, default=list)
    return hashlib.sha256(text.encode()).hexdigest()[:10]


def _progress(quiet: bool, desc: str, total: int | None = None):
    if quiet:
        return None
    from functools import partial

    from tqdm import tqdm

    return partial(tqdm, desc=desc, total=total, leave=False)


@contextmanager
def _serial_numba():
    """Run numba's parallel kernels on one thread for the duration (restored after).

    The sets hold at most 7 boxes, where exact inference takes well under a
    millisecond serially; its parallel kernel then costs more in thread start-up
    than it saves, hundreds of times more on a loaded machine (measured 0.27 s
    against 0.5 ms per 5-box set at load average 8 on 2 cores).
    """
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


def _fig4(ev: Evaluation, path, protocol: str = "random") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        2,
        3,
        figsize=(15, 4.8),
        sharex="col",
        gridspec_kw={"height_ratios": [3, 1]},
        layout="constrained",
    )
    for col, (criterion, tag) in enumerate(zip(CRITERIA, "abc")):
        ax_mse, _ = ev.plot(criterion, axes=(axes[0, col], axes[1, col]))
        ax_mse.set_title(f"({tag}) MSE(cost) by {CRITERIA[criterion][0]}")
    fig.suptitle(f"Simulated evaluation: {ev.num_sets} {protocol} incomplete sets of 5 boxes")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig6(scene, results: dict[int, Evaluation], path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plotting import plot_scene

    fig = plt.figure(figsize=(15, 4.6), layout="constrained")
    ax3d = fig.add_subplot(1, 3, 1, projection="3d")
    labels = [str(k + 1) for k in range(len(scene.boxes))]
    plot_scene(scene.boxes, scene.points, scene.point_box, labels=labels, ax=ax3d)
    ax3d.view_init(elev=15, azim=-95)
    ax3d.set_title("(a, b) rebuilt configuration and its scan")
    sizes = sorted(results)
    makers = results[sizes[0]].makers
    width = 0.8 / len(makers)
    ax = fig.add_subplot(1, 3, 2)
    ax2 = fig.add_subplot(1, 3, 3)
    for k, name in enumerate(makers):
        x = np.arange(len(sizes)) + (k - (len(makers) - 1) / 2) * width
        ax.bar(x, [results[r].mse(name) for r in sizes], width, label=name)
        ax2.bar(x, [100 * results[r].correct_rate(name) for r in sizes], width, label=name)
    x = np.arange(len(sizes))
    ax.plot(
        x,
        [results[r].random_expected.mean() for r in sizes],
        "k_",
        ms=30,
        mew=2,
        label="random (expected)",
    )
    paper = PAPER_REAL["correct_rate"]
    ax2.plot(
        x,
        [100 * paper.get(r, np.nan) for r in sizes],
        "r_",
        ms=30,
        mew=2,
        label="paper, SVM+payoff",
    )
    for a, ylabel in ((ax, "MSE(cost)"), (ax2, "correct selections (%)")):
        a.set_xticks(x, [f"r = {r}" for r in sizes])
        a.set_ylabel(ylabel)
        a.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, loc="upper left")
    ax2.legend(fontsize=7, loc="lower left", framealpha=0.9)
    ax2.set_ylim(0, 105)
    ax.set_title("(c) MSE(cost), all sets of r of the 7 boxes")
    ax2.set_title("correct selections (minimum true cost)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: Where the paper's numbers are quoted, what in them does not add up (issue 15).
PAPER_INCONSISTENCIES = (
    "The paper's Fig. 5a data set holds 913 not-SUPP and 457 SUPP pairs, exactly 2 : 1, "
    "which suggests subsampled not-SUPP pairs (the paper does not say so); its 1370 pairs "
    "are not a multiple of the 20 ordered pairs of a 5-box set; Fig. 5a shows 586 "
    "validation pairs where 30 % of 1370 is 411; its Fig. 6 rates 90.5 %, 81 % and 62 % "
    "are 19/21, 17/21 and 13/21 while there are 35, 35 and 21 sets of r = 3, 4, 5."
)


def _simulated_markdown(sim: dict) -> list[str]:
    kind = sim.get("protocol", "random")
    lines = [f"## Simulated evaluation, {kind} sets ({sim['summary']['sets']} sets of 5 boxes)\n"]
    share = sim["summary"]["transitive_truth_share"]
    lines.append(
        "| decision maker | MSE(cost) | correct selections | MSE(cost), the "
        f"{100 * share:.1f} % of sets with transitive ground truth |"
    )
    lines.append("|---|---|---|---|")
    for name, m in sim["summary"]["makers"].items():
        lines.append(
            f"| {name} | {m['mse']:.3f} | {100 * m['correct_rate']:.1f} % | "
            f"{m['mse_transitive_truth']:.3f} |"
        )
    lines.append(
        f"| random, closed-form expectation | {sim['summary']['random_expected_mse']:.3f} | | |"
    )
    c = sim["summary"]["classifier"]
    if c:
        lines.append(
            f"\nClassifier ({sim['classifier'].get('source', '?')}) on the {c['pairs']} pairs of "
            f"these sets ({c['supp_pairs']} SUPP, {100 * c['supp_pairs'] / max(1, c['pairs']):.1f}"
            f" %): SUPP {100 * c['supp_success']:.1f} %, not-SUPP "
            f"{100 * c['not_supp_success']:.1f} % correct at P > 0.5, pooled BER "
            f"{c['pooled_balanced_error_rate']:.3f}; per set: mean success "
            f"rate {c['mean_set_success_rate']:.3f}, mean BER "
            f"{c['mean_set_balanced_error_rate']:.3f}, mean average entropy "
            f"{c['mean_set_average_entropy']:.3f} nats."
        )
    if sim.get("paired"):
        from .paired_stats import comparison_table

        lines.append(
            "\nPaired comparisons, set by set (difference of squared cost gaps; percentile "
            "bootstrap CI over the sets; sign test on the sets where the two differ; Wilcoxon "
            "signed-rank test without the ties):\n"
        )
        lines.append(comparison_table(sim["paired"]))
    return lines


def _fig6_piles(results: dict[int, Evaluation], path, count: int, noise) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = sorted(results)
    makers = results[sizes[0]].makers
    width = 0.8 / len(makers)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    x = np.arange(len(sizes))
    for k, name in enumerate(makers):
        xs = x + (k - (len(makers) - 1) / 2) * width
        ax.bar(xs, [results[r].mse(name) for r in sizes], width, label=name)
        ax2.bar(xs, [100 * results[r].correct_rate(name) for r in sizes], width, label=name)
    ax.plot(x, [results[r].random_expected.mean() for r in sizes], "k_", ms=30, mew=2,
            label="random (expected)")  # fmt: skip
    paper = PAPER_REAL["correct_rate"]
    ax2.plot(x, [100 * paper.get(r, np.nan) for r in sizes], "r_", ms=30, mew=2,
             label="paper, SVM+payoff")  # fmt: skip
    for a, ylabel in ((ax, "MSE(cost)"), (ax2, "correct selections (%)")):
        a.set_xticks(x, [f"r = {r}" for r in sizes])
        a.set_ylabel(ylabel)
        a.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, loc="upper left")
    ax2.legend(fontsize=7, loc="lower left", framealpha=0.9)
    ax2.set_ylim(0, 105)
    pos, yaw, size = noise
    fig.suptitle(
        f"Fig. 6c on {count} drawn piles, 640 x 480 sensor, registration errors "
        f"{100 * pos:.0f} cm / {yaw:.0f} deg / size {100 * size:.0f} cm (sd)"
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _piles_markdown(piles: dict) -> list[str]:
    from .paired_stats import comparison_table

    rule = piles["acceptance_rule"]
    lines = [
        f"\n## Fig. 6 on {len(piles['piles'])} drawn piles (7 cartons of 4 sizes)\n",
        "Acceptance rule (fixed before any pile was evaluated): largest true cost >= "
        f"{rule['min_largest_cost']}, random's expected MSE(cost) over the sets of r = 5 in "
        f"[{rule['random_mse_r5'][0]}, {rule['random_mse_r5'][1]}], every box detected, at rest "
        f"as drawn. Sensor: {piles['sensor']['resolution'][0]} x "
        f"{piles['sensor']['resolution'][1]} at {tuple(piles['sensor']['camera_position'])}, "
        f"pitch {piles['sensor']['camera_pitch']}.\n",
        "| pile | candidate | true costs | random's expected MSE, r = 5 |",
        "|---|---|---|---|",
    ]
    for k, p in enumerate(piles["piles"]):
        lines.append(
            f"| {k + 1} | {p['candidate']} | {p['true_costs']} | {p['random_mse_r5']:.3f} |"
        )
    for name, cond in piles["conditions"].items():
        pos, yaw, size = cond["registration"]
        lines.append(
            f"\n### {name} (sd: position {100 * pos:.0f} cm, yaw {yaw:.0f} deg, size "
            f"{100 * size:.0f} cm)\n"
        )
        per = cond["per_size"]
        makers = list(next(iter(per.values()))["summary"]["makers"])
        lines.append(
            "| r | sets | " + " | ".join(f"{m} MSE / correct" for m in makers) + " | paper |"
        )
        lines.append("|---" * (len(makers) + 3) + "|")
        for r, entry in per.items():
            s = entry["summary"]["makers"]
            cells = [f"{s[m]['mse']:.3f} / {100 * s[m]['correct_rate']:.1f} %" for m in makers]
            paper = PAPER_REAL["correct_rate"].get(int(r))
            lines.append(
                f"| {r} | {entry['summary']['sets']} | "
                + " | ".join(cells)
                + (f" | {100 * paper:.1f} % |" if paper is not None else " | |")
            )
        worst = {
            m: max(max(entry["per_pile_mse"][m]) for entry in per.values())
            for m in ("SVM+payoff", "random")
        }
        lines.append(
            f"\nWorst-case MSE(cost) over piles and r: SVM+payoff {worst['SVM+payoff']:.3f} "
            f"(paper ~0.5), random {worst['random']:.3f} (paper ~3.5)."
        )
        for r, entry in per.items():
            lines.append(
                f"\nPaired comparisons, the {entry['summary']['sets']} sets of r = {r} of all "
                "piles (subsets of a few piles: not independent draws):\n"
            )
            lines.append(comparison_table(entry["paired"]))
    return lines


def _markdown(results: dict) -> str:
    lines = []
    for key in ("simulated", "simulated_local"):
        if key in results:
            lines.extend(_simulated_markdown(results[key]))
            lines.append("")
    real = results["real"]
    lines.append("\n## Real configuration, rebuilt (7 boxes, 4 sizes)\n")
    makers = list(next(iter(real["per_size"].values()))["summary"]["makers"])
    lines.append("| r | sets | " + " | ".join(f"{m} MSE / correct" for m in makers) + " | paper |")
    lines.append("|---" * (len(makers) + 3) + "|")
    for r, entry in real["per_size"].items():
        s = entry["summary"]["makers"]
        cells = [f"{s[m]['mse']:.3f} / {100 * s[m]['correct_rate']:.1f} %" for m in makers]
        paper = PAPER_REAL["correct_rate"].get(int(r))
        lines.append(
            f"| {r} | {entry['summary']['sets']} | "
            + " | ".join(cells)
            + (f" | {100 * paper:.1f} % |" if paper is not None else " | |")
        )
    from .paired_stats import comparison_table

    for r, entry in real["per_size"].items():
        if entry.get("paired"):
            lines.append(
                f"\nPaired comparisons on the {entry['summary']['sets']} sets of r = {r} (all "
                "subsets of one pile: the sets are not independent draws, so these tests "
                "describe this pile only):\n"
            )
            lines.append(comparison_table(entry["paired"]))
    w = real["worst_mse"]
    lines.append(
        f"\nWorst-case MSE(cost) over r: SVM+payoff {w['SVM+payoff']:.3f} (paper ~0.5), "
        f"random {w['random']:.3f} (paper ~3.5; closed-form expectation "
        f"{w['random_expected']:.3f})."
    )
    if real.get("registration_errors"):
        lines.append(
            "\nWith registration errors (the boxes the makers see are perturbed; truth "
            "unchanged), mean correct selections over the draws:\n"
        )
        names = ("SVM+payoff", "independent", "height")
        lines.append("| position / yaw error (sd) | draws | r | " + " | ".join(names) + " |")
        lines.append("|---" * (len(names) + 3) + "|")
        for entry in real["registration_errors"]:
            for r, per in entry["per_size"].items():
                cells = [f"{100 * per[m]['correct_rate']:.1f} %" for m in names]
                lines.append(
                    f"| {100 * entry['position_sigma']:.0f} cm / {entry['yaw_sigma']:.0f} deg | "
                    f"{entry['draws']} | {r} | " + " | ".join(cells) + " |"
                )
    if results.get("piles"):
        lines.extend(_piles_markdown(results["piles"]))
    lines.append(f"\nNote on the paper's numbers: {PAPER_INCONSISTENCIES}")
    t = results["timing_s"]
    lines.append("\nWall time (s): " + ", ".join(f"{k} {v:.0f}" for k, v in t.items()))
    return "\n".join(lines) + "\n"


def reproduce(
    out_dir,
    *,
    small: bool = False,
    settings: Mapping | None = None,
    seed: int = 0,
    classifier: str = "auto",
    protocol: str = "both",
    processes: int | None = None,
    quiet: bool = False,
    executor=None,
) -> dict:
    """Run the paper's section V.B experiments and write the numbers and figures.

    Steps: (1) the simulated evaluation (Fig. 4): test configurations of 30-40
    cartons, never used in training, ``sim_num_sets`` incomplete sets of 5; (2)
    the real configuration rebuilt (Fig. 6): a classifier trained on
    configurations of 10-20 cartons of its four sizes in the mock-up container,
    every set of r = 3, 4, 5 of its 7 boxes; (3) Fig. 6 on ``piles`` piles drawn in
    advance (:func:`prsr.sim.piles.accepted_piles`: kept by their cost structure
    only), scanned by another sensor than the training scenes', every set of r =
    3, 4, 5 of every pile, once with the exact boxes and once with registration
    errors in pose and size (``pile_registration``: position m, yaw degrees, size m).

    Parameters
    ----------
    out_dir : path
        Receives ``results.json``, ``results.md``, ``figures/eval_fig4.png``,
        ``figures/eval_fig4_local.png``, ``figures/eval_fig6.png``,
        ``figures/eval_fig6_piles.png``, and the simulated scenes under ``cache/``
        (a rerun reuses them).
    small : bool, default False
        The reduced run of :data:`REPRODUCTION_SETTINGS` (a minute or two).
    settings : mapping, optional
        Overrides of the chosen :data:`REPRODUCTION_SETTINGS` entries (e.g.
        ``{"sim_test_scenes": 10}``; ``sim_layout`` holds simulator options of the
        simulated scenes, default the paper's 30-40 cartons of two sizes).
    seed : int, default 0
        Seeds every scene, set draw, classifier and the random decision maker.
    classifier : {"auto", "default", "train"}, default "auto"
        Classifier of the simulated evaluation: the shipped default model, one
        trained here on ``sim_train_scenes`` fresh configurations, or "auto" (the
        default model where it loads, else train).
    protocol : {"random", "local", "both"}, default "both"
        The incomplete sets of the simulated evaluation: random detected boxes (the
        paper's), local ones (a detected box and its 4 nearest detected neighbours,
        :mod:`prsr.local_sets`), or both on the same test scenes.  A classifier
        trained here is trained on sets of the same kind.  Results of the local sets
        are under ``simulated_local`` and in ``figures/eval_fig4_local.png``.
    processes : int, optional
        Simulation worker processes (default: the number of cores).
    quiet : bool, default False
        No progress bars.
    executor : concurrent.futures.Executor, optional
        Simulates the scenes instead of a process pool (e.g. a Dask cluster's
        ``client.get_executor()``); ``processes`` must then be None.

    Returns
    -------
    dict
        What ``results.json`` holds.
    """
    import json
    import time
    from pathlib import Path

    from ._validation import check_random_state
    from .classifier import save_classifier
    from .exceptions import ModelFileError

    if classifier not in ("auto", "default", "train"):
        raise InvalidInputError(
            f"classifier must be 'auto', 'default' or 'train'; got {classifier!r}."
        )
    if protocol not in (*PROTOCOLS, "both"):
        raise InvalidInputError(f"protocol must be 'random', 'local' or 'both'; got {protocol!r}.")
    protocols = PROTOCOLS if protocol == "both" else (protocol,)
    preset = REPRODUCTION_SETTINGS["small" if small else "full"]
    unknown = sorted(set(settings or {}) - set(preset))
    if unknown:
        raise InvalidInputError(
            f"unknown settings {unknown}; valid: {sorted(preset)} (REPRODUCTION_SETTINGS)."
        )
    settings = {**preset, **(settings or {})}
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    timing: dict[str, float] = {}

    def scenes(stream, count, options):
        seeds = scene_seeds(seed, stream, count)
        return generate_scenes(
            seeds,
            options,
            processes=processes,
            executor=executor,
            cache_dir=out / "cache" / f"{stream}-{_options_key(options)}",
            progress=_progress(quiet, f"simulating {stream} scenes", len(seeds)),
        )

    # (1) the simulated evaluation, for each kind of incomplete set
    from .paired_stats import compare_makers

    default_clf = None
    if classifier in ("auto", "default"):
        from .classifier import load_default_classifier

        try:
            default_clf = load_default_classifier()
        except (ModelFileError, FileNotFoundError):
            if classifier == "default":
                raise
    train, test, simulated = None, None, {}
    for kind in protocols:
        tag = "" if kind == "random" else f"_{kind}"
        t0 = time.perf_counter()
        if default_clf is not None:
            clf, source = default_clf, "default model"
        else:
            if train is None:
                train = scenes("sim_train", settings["sim_train_scenes"], settings["sim_layout"])
            clf, source = (
                train_classifier(
                    train,
                    random_state=seed,
                    pairs="sets",
                    sets_per_scene=settings["sim_train_sets_per_scene"],
                    protocol=kind,
                    **settings["classifier_options"],
                ),
                "trained",
            )
            save_classifier(
                clf, out / f"classifier-simulated{tag}.skops", metadata={"training": clf.training_}
            )
        timing[f"simulated{tag}: classifier"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        if test is None:
            test = scenes("sim_test", settings["sim_test_scenes"], settings["sim_layout"])
            timing["simulated: test scenes"] = time.perf_counter() - t0
            t0 = time.perf_counter()
        used = {
            "metadata": getattr(clf, "metadata_", None),
            "training": getattr(clf, "training_", None),
        }
        overlap = _metadata_seeds(used) & {s.seed for s in test}
        if overlap:
            raise InvalidInputError(
                f"test scenes {sorted(overlap)} were used to train the classifier; pass "
                "another seed or classifier='train'."
            )
        with _serial_numba():
            sim = simulated_experiment(
                test,
                clf,
                num_sets=settings["sim_num_sets"],
                protocol=kind,
                random_state=seed,
                progress=_progress(
                    quiet, f"deciding (simulated, {kind} sets)", settings["sim_num_sets"]
                ),
            )
        _fig4(sim, out / "figures" / f"eval_fig4{tag}.png", kind)
        timing[f"simulated{tag}: evaluation"] = time.perf_counter() - t0
        simulated[f"simulated{tag}"] = {
            "protocol": kind,
            "classifier": {"source": source, **getattr(clf, "training_", {})},
            "scene_seeds": [s.seed for s in test],
            "summary": sim.summary(),
            "paired": compare_makers(sim, random_state=seed),
            "binned": {
                crit: {
                    name: dict(
                        zip(
                            ("edges", "mse", "counts"), (a.tolist() for a in sim.binned(crit, name))
                        )
                    )
                    for name in sim.makers
                }
                for crit in CRITERIA
            },
            "sets": sim.to_dict(),
        }

    # (2) the real configuration, rebuilt
    t0 = time.perf_counter()
    real_train = scenes(
        "real_train", settings["real_train_scenes"], {**MOCKUP_OPTIONS, **REAL_TRAINING_LAYOUT}
    )
    real_clf = train_classifier(real_train, random_state=seed, **settings["classifier_options"])
    save_classifier(
        real_clf,
        out / "classifier-real.skops",
        metadata={"training": real_clf.training_, "box_types": [list(t) for t in REAL_BOX_TYPES]},
    )
    timing["real: classifier"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    pile = real_configuration_scene(seed=seed)
    with _serial_numba():
        per_size = real_configuration_experiment(pile, real_clf, random_state=seed)
        full = evaluate_sets(
            sets_from_scene(pile, [range(len(pile.boxes))], pile.seed),
            default_makers(real_clf, seed),
        )
    _fig6(pile, per_size, out / "figures" / "eval_fig6.png")
    timing["real: evaluation"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    registration = []
    draws = check_random_state(seed)
    for position_sigma, yaw_sigma in settings["registration_noise"]:
        with _serial_numba():
            runs = [
                real_configuration_experiment(
                    pile,
                    real_clf,
                    registration_noise=(position_sigma, yaw_sigma),
                    random_state=draws,
                )
                for _ in range(settings["registration_draws"])
            ]
        registration.append(
            {
                "position_sigma": position_sigma,
                "yaw_sigma": yaw_sigma,
                "draws": len(runs),
                "per_size": {
                    str(r): {
                        name: {
                            "mse": float(np.mean([run[r].mse(name) for run in runs])),
                            "correct_rate": float(
                                np.mean([run[r].correct_rate(name) for run in runs])
                            ),
                        }
                        for name in runs[0][r].makers
                    }
                    for r in runs[0]
                },
            }
        )
    timing["real: registration errors"] = time.perf_counter() - t0

    # (3) Fig. 6 on piles nobody tuned: drawn in advance, kept by their cost structure
    t0 = time.perf_counter()
    piles_result = None
    if settings["piles"]:
        from .sim.piles import PILE_ACCEPTANCE, PILE_SENSOR, accepted_piles

        sensor = {**PILE_SENSOR, **settings["pile_sensor"]}
        drawn = accepted_piles(seed=seed, count=settings["piles"], **sensor)
        piles = [scene for _, scene, _ in drawn]
        timing["piles: simulation"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        conditions = {
            "exact boxes": (0.0, 0.0, 0.0),
            "registration errors": tuple(settings["pile_registration"]),
        }
        piles_result = {
            "acceptance_rule": PILE_ACCEPTANCE,
            "sensor": sensor,
            "piles": [
                {
                    "candidate": k,
                    "seed": int(scene.seed),
                    "true_costs": true_costs(scene.support).tolist(),
                    "support": scene.support.astype(int).tolist(),
                    "points": len(scene.points),
                    **record,
                }
                for k, scene, record in drawn
            ],
            "conditions": {},
        }
        for name, noise in conditions.items():
            with _serial_numba():
                per = piles_experiment(piles, real_clf, registration=noise, random_state=seed)
            piles_result["conditions"][name] = {
                "registration": list(noise),
                "per_size": {
                    str(r): {
                        "summary": ev.summary(),
                        "paired": compare_makers(ev, random_state=seed),
                        "per_pile_mse": {
                            m: [ev.subset(ev.scene == p.seed).mse(m) for p in piles]
                            for m in ev.makers
                        },
                    }
                    for r, ev in per.items()
                },
            }
            if name == "registration errors":
                _fig6_piles(per, out / "figures" / "eval_fig6_piles.png", len(piles), noise)
        timing["piles: evaluation"] = time.perf_counter() - t0

    results = {
        "settings": {"small": small, "seed": seed, "protocol": protocol, **settings},
        **simulated,
        "real": {
            "classifier": {
                "training": getattr(real_clf, "training_", {}),
                "best_params": dict(real_clf.best_params_),
            },
            "true_costs": true_costs(pile.support).tolist(),
            "support": pile.support.astype(int).tolist(),
            "all_pairs_classifier": full.classifier_summary(),
            "per_size": {
                str(r): {
                    "summary": ev.summary(),
                    "paired": compare_makers(ev, random_state=seed),
                }
                for r, ev in per_size.items()
            },
            "worst_mse": {
                "SVM+payoff": max(ev.mse("SVM+payoff") for ev in per_size.values()),
                "random": max(ev.mse("random") for ev in per_size.values()),
                "random_expected": max(
                    float(ev.random_expected.mean()) for ev in per_size.values()
                ),
            },
            "registration_errors": registration,
            "paper": PAPER_REAL,
        },
        **({"piles": piles_result} if piles_result is not None else {}),
        "timing_s": timing,
    }
    (out / "results.json").write_text(json.dumps(results, indent=1, default=float))
    (out / "results.md").write_text(_markdown(results))
    return results
