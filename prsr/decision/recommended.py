"""The recommended decision maker: the paper's payoff, told about the boxes nobody detected.

The paper's decision maker (:class:`prsr.policies.PayoffDecisionMaker`) counts the
cost of removing a box over the *detected* set only: a box that carries undetected
boxes looks free.  In whole containers unloaded under incomplete detection most of
the boxes knocked over were not detected at that step (``docs/decisions.md``).  The
point cloud sees those boxes' surfaces.  :class:`RecommendedDecisionMaker` keeps the
paper's world model and payoff as its core and adds what the robot has:

1. **Physically impossible support ruled out** (hard factors): a box whose bottom
   lies at or above another box's top cannot hold that box up, so ``P[i, j] = 0``
   for such pairs (:func:`impossible_support`); the world model takes 0 entries as
   hard evidence.
2. **Unseen load** (:func:`unseen_load`): the cloud points above each detected box's
   top, inside its footprint, that no detected box explains, are surfaces of
   undetected boxes resting on it.  Their vertical extent gives an estimate
   ``u_j`` of how many undetected boxes box j carries.  They enter the expected
   cost as latent "unseen box" nodes attached to their detected carrier, so that
   they also count for every box that (transitively) supports the carrier:

   .. math::

      C_j = u_j + \\sum_{y \\ne j} \\Pr(j \\text{ supports } y \\mid P)\\,(1 + u_y),

   with the support marginals of the paper's posterior over consistent worlds
   (Eq. 8-10; exact enumeration for up to 7 boxes, the constrained sampler beyond).
   With ``u = 0`` this is Eq. 13 exactly.
3. **Ties to the highest box**: boxes whose costs are within ``tie_tolerance`` of
   the minimum are told apart by the height of their centre (the highest first),
   as the "highest first" rule does, instead of by their index.

``P[i, j]`` is everywhere the probability that box i supports box j.

References
----------
.. [1] R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal,
   "Probabilistic Relational Scene Representation and Decision Making Under
   Incomplete Information for Robotic Manipulation Tasks", ICRA 2014.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from .._validation import check_probability_matrix
from ..exceptions import InvalidInputError
from ..inference.posterior import argmin_cost, best_two
from ..scene import check_boxes, check_points
from ._result import Decision
from .policies import ProbabilityDecisionMaker

__all__ = [
    "RecommendedDecision",
    "RecommendedDecisionMaker",
    "impossible_support",
    "unseen_load",
]

#: Bottom-over-top tolerance (m) of :func:`impossible_support`: box i counts as lying
#: wholly above box j when i's lowest point is no more than this below j's highest.
ABOVE_TOLERANCE = 0.02
#: Defaults of :func:`unseen_load`.
LOAD_MARGIN = 0.03
LOAD_MIN_POINTS = 15
LOAD_BOX_HEIGHT = 0.4
#: Interior (xmin, ymin, zmin, xmax, ymax, zmax) of the simulator's default container
#: (:class:`prsr.sim.Container`): its walls and ceiling are in the cloud too.
DEFAULT_BOUNDS = (-1.175, 0.0, 0.0, 1.175, 4.0, 2.39)
#: Points this close (m) to the back wall or the ceiling are the container's.
WALL_MARGIN = 0.1


def _nonneg(name: str, value, *, integer: bool = False):
    ok = isinstance(value, numbers.Integral if integer else numbers.Real) and not isinstance(
        value, bool
    )
    if not ok or not math.isfinite(value) or value < 0:
        kind = "a non-negative integer" if integer else "a finite number >= 0"
        raise InvalidInputError(f"{name} must be {kind}; got {value!r}.")
    return int(value) if integer else float(value)


def impossible_support(boxes, tol: float = ABOVE_TOLERANCE) -> np.ndarray:
    """Pairs where support is physically impossible: box i lies wholly above box j.

    Parameters
    ----------
    boxes : sequence of prsr.Box, length n
    tol : float, default :data:`ABOVE_TOLERANCE`
        Box i is above box j when ``aabb_i.zmin >= aabb_j.zmax - tol``.

    Returns
    -------
    ndarray of bool, shape (n, n)
        ``out[i, j]``: box i cannot support box j (it lies wholly above it).

    Examples
    --------
    >>> from prsr import Box
    >>> low, high = Box((0.4, 0.4, 0.4), (0, 1, 0.2)), Box((0.4, 0.4, 0.4), (0, 1, 0.6))
    >>> impossible_support([low, high]).tolist()
    [[False, False], [True, False]]
    """
    boxes = check_boxes(boxes)
    tol = _nonneg("tol", tol)
    aabbs = np.array([b.aabb for b in boxes])
    out = aabbs[:, None, 2] >= aabbs[None, :, 5] - tol
    np.fill_diagonal(out, False)
    return out


def _inside(points: np.ndarray, box, margin: float) -> np.ndarray:
    local = (points - np.asarray(box.position)) @ box.rotation
    return np.all(np.abs(local) <= 0.5 * np.asarray(box.size) + margin, axis=1)


def unseen_load(
    boxes,
    points,
    *,
    margin: float = LOAD_MARGIN,
    min_points: int = LOAD_MIN_POINTS,
    box_height: float = LOAD_BOX_HEIGHT,
    bounds=DEFAULT_BOUNDS,
) -> np.ndarray:
    """Estimated number of undetected boxes resting on each detected box.

    The unexplained points of box j are the cloud points above its top
    (``z > aabb.zmax + margin``) and inside its footprint (its axis-aligned
    footprint, ``margin`` wider towards the door, y = 0, whence the sensor looks,
    and ``margin`` narrower at the sides) that lie in no detected box grown by
    ``margin``; a point above several detected boxes counts for the highest of
    them only (the lower ones carry it through the support model).  Points
    within ``margin`` of the container's side walls and within
    :data:`WALL_MARGIN` of its back wall and ceiling are dropped first.  With at
    least ``min_points`` of them, box j carries ``max(1, round(extent /
    box_height))`` unseen boxes, ``extent`` being the height of the highest
    unexplained point above box j's top; else 0.

    Parameters
    ----------
    boxes : sequence of prsr.Box, length n
        The detected boxes.
    points : array_like of shape (N, 3)
        The scene's point cloud (container surfaces included: they lie outside the
        footprints or below the tops).
    margin : float >= 0, default :data:`LOAD_MARGIN` (m)
    min_points : int >= 0, default :data:`LOAD_MIN_POINTS`
    box_height : float > 0, default :data:`LOAD_BOX_HEIGHT` (m)
    bounds : sequence of 6 floats, default :data:`DEFAULT_BOUNDS`
        The container's interior (xmin, ymin, zmin, xmax, ymax, zmax): points within
        ``margin`` of its walls and ceiling are the container's, not load.

    Returns
    -------
    ndarray of float, shape (n,)

    Examples
    --------
    A detected box with a 40-point patch 0.3 m above its top that no detected
    box explains carries one unseen box; the other detected box none.

    >>> from prsr import Box
    >>> a, b = Box((0.4, 0.4, 0.4), (0, 2, 0.2)), Box((0.4, 0.4, 0.4), (1, 2, 0.2))
    >>> patch = np.column_stack([np.zeros(40), np.full(40, 1.85), np.linspace(0.5, 0.7, 40)])
    >>> unseen_load([a, b], patch).tolist()
    [1.0, 0.0]
    """
    boxes = check_boxes(boxes)
    pts = check_points(points)
    margin = _nonneg("margin", margin)
    min_points = _nonneg("min_points", min_points, integer=True)
    box_height = _nonneg("box_height", box_height)
    if box_height <= 0:
        raise InvalidInputError(f"box_height must be > 0 metres; got {box_height!r}.")
    lo_hi = np.asarray(bounds, dtype=np.float64)
    if lo_hi.shape != (6,) or not np.all(np.isfinite(lo_hi)) or np.any(lo_hi[3:] <= lo_hi[:3]):
        raise InvalidInputError(
            f"bounds must be 6 finite numbers (xmin, ymin, zmin, xmax, ymax, zmax) with each "
            f"max above its min; got {bounds!r}. Pass container.bounds."
        )
    load = np.zeros(len(boxes))
    # the sensor's depth noise grows with the square of the distance (about 3 cm at
    # the back wall): the far surfaces get a wider berth than the side walls
    inside = (
        (pts[:, 0] > lo_hi[0] + margin)
        & (pts[:, 0] < lo_hi[3] - margin)
        & (pts[:, 1] < lo_hi[4] - WALL_MARGIN)
        & (pts[:, 2] < lo_hi[5] - WALL_MARGIN)
    )
    pts = pts[inside]
    if not len(pts):
        return load
    explained = np.zeros(len(pts), dtype=bool)
    for b in boxes:
        explained |= _inside(pts, b, margin)
    free = pts[~explained]
    aabbs = np.array([b.aabb for b in boxes])
    xmin, ymin, _, xmax, ymax, zmax = (aabbs[:, k, None] for k in range(6))
    above = (
        (free[None, :, 2] > zmax + margin)
        & (free[None, :, 0] > xmin + margin)
        & (free[None, :, 0] < xmax - margin)
        & (free[None, :, 1] > ymin - margin)
        & (free[None, :, 1] < ymax)
    )
    # a point is the load of the highest detected box below it: what lies above a
    # stack of detected boxes counts for the top one, and reaches the lower ones
    # through the support model
    carrier = np.argmax(np.where(above, zmax, -np.inf), axis=0)
    carrier[~above.any(axis=0)] = -1
    for j in range(len(boxes)):
        mine = carrier == j
        if int(mine.sum()) >= max(1, min_points):
            extent = float(free[mine, 2].max() - zmax[j, 0])
            load[j] = max(1.0, math.floor(extent / box_height + 0.5))
    return load


@dataclass(frozen=True)
class RecommendedDecision(Decision):
    """A :class:`prsr.Decision` of the recommended maker.

    ``expected_costs`` are the costs :math:`C_j` it minimised (unseen load
    included); ``posterior`` is the paper's posterior over consistent worlds of
    the detected boxes, after the hard factors; ``unseen_load`` the estimated
    undetected boxes on each detected box.  The runner-up and the margin are
    those of :math:`C`; ``prob_best`` and ``prob_zero_cost`` (of the posterior's
    own costs, without the unseen load) are None.
    """

    unseen_load: np.ndarray | None = None
    P: np.ndarray | None = None

    @property
    def prob_best(self):
        return None

    @property
    def prob_zero_cost(self):
        return None

    @property
    def expected_cost_mcse(self):
        mcse = self.posterior.expected_cost_mcse
        if mcse is None or self.unseen_load is None:
            return mcse
        # C_j = u_j + sum_y M[j, y] (1 + u_y): the draws' error on M, scaled
        return mcse * (1.0 + float(np.max(self.unseen_load, initial=0.0)))

    @property
    def runner_up(self):
        costs = np.asarray(self.expected_costs, dtype=np.float64)
        if len(costs) < 2:
            return None
        rest = costs.copy()
        rest[self.action] = np.inf
        return best_two(rest)[0]

    @property
    def margin(self):
        k = self.runner_up
        if k is None:
            return None
        return float(self.expected_costs[k] - self.expected_costs[self.action])

    @property
    def margin_mcse(self):
        mcse = self.expected_cost_mcse
        k = self.runner_up
        if mcse is None or k is None:
            return None
        return float(np.hypot(mcse[self.action], mcse[k]))


class RecommendedDecisionMaker(ProbabilityDecisionMaker):
    """The recommended decision maker: payoff + hard geometry + unseen load + height ties.

    See the module's docstring for the model.  Every ingredient can be switched off
    (the ablation of ``docs/unloading.md``); with all three off it is the paper's
    payoff decision maker, up to ties.

    Parameters
    ----------
    classifier : fitted classifier, optional
        Support classifier; None = the shipped default model.
    rule_out_above : bool, default True
        Hard factors ``P[i, j] = 0`` where box i lies wholly above box j.
    use_unseen_load : bool, default True
        Add the unseen boxes of :func:`unseen_load` to the expected cost.
    tie_tolerance : float >= 0, default 0.05
        Costs within this of the minimum tie; ties go to the highest box.  0 keeps
        the paper's ties (lowest index).
    method : {"auto", "exact", "mcmc"}, default "auto"
        Inference over the consistent worlds, as :func:`prsr.decide`.
    load_options : dict, optional
        Keyword arguments of :func:`unseen_load`.
    **sampler_options
        Options of :func:`prsr.sample_posterior` for the sets the sampler decides.

    Examples
    --------
    A tower of three detected boxes and no cloud: the top box is removed.

    >>> from prsr import Box
    >>> tower = [Box((0.4, 0.4, 0.4), (0, 2, 0.2 + 0.4 * k)) for k in range(3)]
    >>> P = [[0, 0.9, 0.8], [0.1, 0, 0.9], [0.6, 0.7, 0]]  # a classifier fooled about box 2
    >>> RecommendedDecisionMaker().choose_from_probabilities(P, tower).index
    2
    """

    name = "recommended"

    def __init__(
        self,
        classifier=None,
        *,
        rule_out_above: bool = True,
        use_unseen_load: bool = True,
        tie_tolerance: float = 0.05,
        method: str = "auto",
        load_options: dict | None = None,
        **sampler_options,
    ):
        from ._decide import METHODS

        super().__init__(classifier)
        flags = (("rule_out_above", rule_out_above), ("use_unseen_load", use_unseen_load))
        for name, flag in flags:
            if not isinstance(flag, bool):
                raise InvalidInputError(f"{name} must be True or False; got {flag!r}.")
        if method not in METHODS:
            raise InvalidInputError(f"method must be one of {METHODS}; got {method!r}.")
        self.rule_out_above = rule_out_above
        self.use_unseen_load = use_unseen_load
        self.tie_tolerance = _nonneg("tie_tolerance", tie_tolerance)
        self.method = method
        self.load_options = dict(load_options or {})
        self.sampler_options = sampler_options

    def choose(self, boxes, points, *, random_state=None, support=None) -> Decision:
        boxes = check_boxes(boxes)
        points = check_points(points)
        return self.choose_from_probabilities(
            self.probabilities(boxes, points), boxes, points=points, random_state=random_state
        )

    def choose_from_probabilities(
        self, P, boxes=None, *, points=None, random_state=None, bounds=None
    ) -> Decision:
        """Choose from precomputed support probabilities of the detected boxes.

        Parameters are those of :meth:`decide`.

        Returns
        -------
        Decision
            ``expected_costs``: the costs :math:`C_j` minimised; ``P``: the support
            probabilities after the hard factors.
        """
        d = self.decide(P, boxes, points=points, random_state=random_state, bounds=bounds)
        return Decision(action=d.action, expected_costs=d.expected_costs, P=d.P)

    def decide(self, P, boxes=None, *, points=None, random_state=None, bounds=None):
        """The decision with its posterior, from support probabilities of the detected boxes.

        Parameters
        ----------
        P : array_like of shape (n, n)
            ``P[i, j]`` = probability that box i supports box j.
        boxes : sequence of prsr.Box, length n
            The detected boxes (needed: the geometry and the cloud are read).
        points : array_like of shape (N, 3), optional
            The point cloud; None or empty: no unseen load.
        random_state : None, int or numpy.random.Generator
            Seed of the sampler.
        bounds : sequence of 6 floats, optional
            The container's interior, for :func:`unseen_load` (default: as in
            ``load_options``, else :data:`DEFAULT_BOUNDS`).

        Returns
        -------
        RecommendedDecision
        """
        from ._decide import AUTO_EXACT_MAX_N

        P = check_probability_matrix(P)
        if boxes is None:
            raise InvalidInputError(
                "the recommended decision maker reads the boxes' geometry: pass boxes= with P."
            )
        boxes = check_boxes(boxes)
        n = P.shape[0]
        if len(boxes) != n:
            raise InvalidInputError(
                f"P describes {n} objects but {len(boxes)} boxes were given; pass the P of "
                "this set."
            )
        P = P.copy()
        if self.rule_out_above:
            P[impossible_support(boxes)] = 0.0
        method = self.method
        if method == "auto":
            method = "exact" if n <= AUTO_EXACT_MAX_N else "mcmc"
        if method == "exact":
            from ..inference.exact import exact_posterior

            posterior = exact_posterior(P)
        else:
            from ..inference.mcmc import sample_posterior

            posterior = sample_posterior(P, random_state=random_state, **self.sampler_options)
        M = np.array(posterior.marginals, dtype=np.float64)
        np.fill_diagonal(M, 0.0)
        u = np.zeros(n)
        if self.use_unseen_load and points is not None:
            options = dict(self.load_options)
            if bounds is not None:
                options["bounds"] = bounds
            u = unseen_load(boxes, points, **options)
        costs = u + M @ (1.0 + u)
        if self.tie_tolerance == 0:
            index = argmin_cost(costs)
        else:
            tied = np.flatnonzero(costs <= float(costs.min()) + self.tie_tolerance)
            heights = np.array([boxes[int(k)].position[2] for k in tied])
            index = int(tied[np.argmax(heights)])  # first of the highest: lowest index
        return RecommendedDecision(
            action=index,
            expected_costs=costs,
            posterior=posterior,
            method=method,
            unseen_load=u,
            P=P,
        )

    def __repr__(self) -> str:
        return (
            f"RecommendedDecisionMaker(rule_out_above={self.rule_out_above}, "
            f"use_unseen_load={self.use_unseen_load}, tie_tolerance={self.tie_tolerance}, "
            f"method={self.method!r})"
        )
