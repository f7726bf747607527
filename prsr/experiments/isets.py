"""Incomplete sets (ISets) of detected boxes as evaluation cases, and :func:`evaluate_sets`.

An *incomplete set* is a few detected boxes of a scene, the scene's point cloud, and
the ground truth among those boxes.  :func:`evaluate_sets` lets every decision maker
choose a box in every set, computes the support probabilities ``P`` once per set
(``P[i, j]`` = P(box i supports box j)) for all the makers that read them, and returns
an :class:`prsr.experiments.evaluation.Evaluation`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import check_random_state
from ..decision.policies import (
    DecisionMaker,
    ProbabilityDecisionMaker,
)
from ..exceptions import InvalidInputError
from ..inference.model import is_consistent
from ..scene.geometry import check_boxes
from ..scene.points import check_points
from ..scene.support import check_support, true_costs
from .evaluation import Evaluation, default_makers
from .metrics import (
    average_entropy,
    balanced_error_rate,
    random_expected_mse,
    success_rate,
)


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
        boxes = tuple(check_boxes(self.boxes))
        support = check_support(self.support)
        if support.shape[0] != len(boxes):
            raise InvalidInputError(
                f"support has shape {support.shape} but the set has {len(boxes)} boxes."
            )
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "points", check_points(self.points))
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
        set's ground truth; the makers that read the cloud (``reads_points``, the
        recommended maker) get the whole scene's cloud, in which every box of the
        scene outside the set is an undetected box.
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
    >>> from prsr.policies import HeightDecisionMaker, OracleDecisionMaker
    >>> boxes = [Box((0.4, 0.4, 0.4), (0, 1, 0.2 + 0.4 * k)) for k in range(3)]
    >>> s = IncompleteSet(boxes, np.zeros((0, 3)), np.triu(np.ones((3, 3), bool), 1))
    >>> ev = evaluate_sets([s], {"height": HeightDecisionMaker(), "oracle": OracleDecisionMaker()})
    >>> ev.chosen["height"].tolist(), ev.mse("height"), ev.random_expected.tolist()
    ([2], 0.0, [1.6666666666666667])
    """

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
                cloud = {"points": s.points} if m.reads_points else {}
                choice = m.choose_from_probabilities(P, s.boxes, random_state=rng, **cloud)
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
