"""Decision makers: which box of an incomplete set to unload first.

Every decision maker answers the same question through one method,
``choose(boxes, points) -> Choice``: given the detected boxes of an incomplete set
(a list of :class:`prsr.Box`) and the scene's point cloud, the index of the box
to remove first.  The paper's method is :class:`PayoffDecisionMaker`; the others
are the baselines it is measured against (section V.B and the related work):

========================== ====================================================
:class:`PayoffDecisionMaker`  SVM probabilities P + world model + payoff (Eq. 12-13)
:class:`IndependentDecisionMaker`  expected costs straight from P (no transitivity)
:class:`HeightDecisionMaker`  highest centre of mass first (Papazov et al. [3])
:class:`RandomDecisionMaker`  uniform choice (the paper's baseline)
:class:`OracleDecisionMaker`  minimum true cost (ground truth; the best possible)
========================== ====================================================

The makers that read support probabilities also take them precomputed through
``choose_from_probabilities(P, boxes)``, so an evaluation computes ``P`` once per
set and hands it to all of them.  ``P[i, j]`` is always the probability that
object i supports object j.

References
----------
.. [1] R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal,
   "Probabilistic Relational Scene Representation and Decision Making Under
   Incomplete Information for Robotic Manipulation Tasks", ICRA 2014.
.. [3] C. Papazov, S. Haddadin, S. Parusel, K. Krieger, D. Burschka, "Rigid 3D
   geometry matching for grasping of known objects in cluttered scenes", IJRR 2012.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import check_probability_matrix, check_random_state
from ..exceptions import InvalidInputError
from ..geometry import Box
from ..inference.posterior import argmin_cost
from ..metrics import _check_support, true_costs
from ._decide import METHODS, decide

__all__ = [
    "Choice",
    "DecisionMaker",
    "HeightDecisionMaker",
    "IndependentDecisionMaker",
    "OracleDecisionMaker",
    "PayoffDecisionMaker",
    "ProbabilityDecisionMaker",
    "RandomDecisionMaker",
    "recommended",
]


@dataclass(frozen=True)
class Choice:
    """What a decision maker returns.

    Attributes
    ----------
    index : int
        Position in the given set of the box to remove first.
    expected_costs : ndarray of shape (n,) or None
        The costs the maker minimised, where it has them (payoff: Eq. 13;
        independent: row sums of P; oracle: the true costs).
    P : ndarray of shape (n, n) or None
        The support probabilities it used (``P[i, j]`` = P(i supports j)), if any.
    """

    index: int
    expected_costs: np.ndarray | None = None
    P: np.ndarray | None = None


def _check_boxes(boxes) -> list[Box]:
    if isinstance(boxes, Box):
        raise InvalidInputError("boxes must be a sequence of prsr.Box; got a single Box: wrap it.")
    try:
        boxes = list(boxes)
    except TypeError:
        raise InvalidInputError(
            f"boxes must be a sequence of prsr.Box; got {type(boxes).__name__}."
        ) from None
    if not boxes:
        raise InvalidInputError("boxes is empty: a decision needs at least one detected box.")
    for k, b in enumerate(boxes):
        if not isinstance(b, Box):
            raise InvalidInputError(
                f"boxes[{k}] must be a prsr.Box; got {type(b).__name__}. Build it with "
                "prsr.Box(size, position, orientation)."
            )
    return boxes


def _check_points(points) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.size == 0:
        return arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidInputError(f"points must be an (N, 3) point cloud; got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(
            "points must be finite; drop the NaN / infinite returns of the sensor first."
        )
    return arr


class DecisionMaker:
    """Base class: ``choose(boxes, points)`` returns the box to remove first.

    Subclasses implement :meth:`choose`.  ``name`` labels the maker in tables
    and figures.
    """

    name = "decision maker"

    def choose(
        self,
        boxes: Sequence[Box],
        points,
        *,
        random_state=None,
        support=None,
    ) -> Choice:
        """Choose the box of ``boxes`` to remove first.

        Parameters
        ----------
        boxes : sequence of prsr.Box, length n
            The detected boxes of the incomplete set.
        points : array_like of shape (N, 3)
            The scene's point cloud (may be empty).
        random_state : None, int or numpy.random.Generator
            For makers that draw at random (random choice, the sampler).
        support : array_like of bool, shape (n, n), optional
            Ground truth of the set (``support[i, j]``: box i supports box j).
            Read only by :class:`OracleDecisionMaker`; the others ignore it.

        Returns
        -------
        Choice
        """
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class ProbabilityDecisionMaker(DecisionMaker):
    """A decision maker that reads the support probabilities P of the set.

    ``choose`` estimates P with :func:`prsr.classifier.support_probabilities`
    (``classifier=None``: the default model, loaded once) and passes it to
    :meth:`choose_from_probabilities`.
    """

    def __init__(self, classifier=None):
        self.classifier = classifier
        self._loaded = None

    def _get_classifier(self):
        if self.classifier is not None:
            return self.classifier
        if self._loaded is None:
            from ..classifier import load_default_classifier

            self._loaded = load_default_classifier()
        return self._loaded

    def probabilities(self, boxes: Sequence[Box], points) -> np.ndarray:
        """Support probabilities ``P[i, j]`` = P(box i supports box j) of the set."""
        from ..classifier import support_probabilities

        boxes = _check_boxes(boxes)
        return support_probabilities(boxes, _check_points(points), self._get_classifier())

    def choose(self, boxes, points, *, random_state=None, support=None) -> Choice:
        return self.choose_from_probabilities(
            self.probabilities(boxes, points), boxes, random_state=random_state
        )

    def choose_from_probabilities(self, P, boxes=None, *, random_state=None) -> Choice:
        """Choose from precomputed support probabilities.

        Parameters
        ----------
        P : array_like of shape (n, n)
            ``P[i, j]`` = probability that object i supports object j.
        boxes : sequence of prsr.Box, optional
            The set's boxes (unused by the makers that read P only; checked for
            length when given).
        random_state : None, int or numpy.random.Generator

        Returns
        -------
        Choice
        """
        P = check_probability_matrix(P)
        if boxes is not None and len(_check_boxes(boxes)) != P.shape[0]:
            raise InvalidInputError(
                f"P describes {P.shape[0]} objects but {len(boxes)} boxes were given; pass the "
                "P of this set."
            )
        return self._choose(P, random_state)

    def _choose(self, P: np.ndarray, random_state) -> Choice:
        raise NotImplementedError


class PayoffDecisionMaker(ProbabilityDecisionMaker):
    """The paper's SVM + payoff decision maker (section IV).

    Estimates P with the support classifier, builds the posterior over consistent
    (transitive) worlds and removes the box of minimum expected cost (Eq. 12-13),
    through :func:`prsr.decide`.

    Parameters
    ----------
    classifier : fitted classifier, optional
        Passed to :func:`prsr.classifier.support_probabilities`; None = default model.
    method : {"auto", "exact", "mcmc"}, default "auto"
        Inference method of :func:`prsr.decide`.
    **decide_options
        Further arguments of :func:`prsr.decide` (sampler settings).

    Examples
    --------
    Box 0 surely carries box 1, which carries box 2: remove box 2.

    >>> P = [[0, 0.95, 0.5], [0.05, 0, 0.9], [0.05, 0.1, 0]]
    >>> PayoffDecisionMaker().choose_from_probabilities(P).index
    2
    """

    name = "SVM+payoff"

    def __init__(self, classifier=None, method: str = "auto", **decide_options):
        super().__init__(classifier)
        if method not in METHODS:
            raise InvalidInputError(f"method must be one of {METHODS}; got {method!r}.")
        self.method = method
        self.decide_options = decide_options

    def _choose(self, P, random_state) -> Choice:
        d = decide(P, method=self.method, random_state=random_state, **self.decide_options)
        return Choice(index=d.action, expected_costs=d.expected_costs, P=P)

    def __repr__(self) -> str:
        return f"PayoffDecisionMaker(method={self.method!r})"


class IndependentDecisionMaker(ProbabilityDecisionMaker):
    """Expected costs straight from P, ignoring transitivity: EC_j = sum_y P[j, y].

    The ablation of the world model: the expected cost of Eq. 13 if the support
    relations were independent Bernoulli variables (every world consistent).

    Examples
    --------
    Row sums 1.2, 0.9, 0.3: remove box 2.

    >>> P = [[0, 0.6, 0.6], [0.4, 0, 0.5], [0.1, 0.2, 0]]
    >>> IndependentDecisionMaker().choose_from_probabilities(P).index
    2
    """

    name = "independent"

    def _choose(self, P, random_state) -> Choice:
        ec = P.sum(axis=1)
        return Choice(index=argmin_cost(ec), expected_costs=ec, P=P)


class HeightDecisionMaker(DecisionMaker):
    """Highest centre of mass first, the policy of Papazov et al. (the paper's ref. [3]).

    Ties (boxes at the same height) go to the lowest index.

    Examples
    --------
    >>> from prsr import Box
    >>> low, high = Box((0.4, 0.4, 0.4), (0, 1, 0.2)), Box((0.4, 0.4, 0.4), (0, 1, 0.6))
    >>> HeightDecisionMaker().choose([low, high], []).index
    1
    """

    name = "height"

    def choose(self, boxes, points, *, random_state=None, support=None) -> Choice:
        boxes = _check_boxes(boxes)
        _check_points(points)
        heights = np.array([b.position[2] for b in boxes], dtype=np.float64)
        return Choice(index=argmin_cost(-heights))


class RandomDecisionMaker(DecisionMaker):
    """Uniform random choice, the paper's baseline (Random DM).

    Parameters
    ----------
    random_state : None, int or numpy.random.Generator
        Seed of the maker's own stream, used when ``choose`` gets none.  A seeded
        maker makes the same sequence of choices on every run.

    Examples
    --------
    >>> from prsr import Box
    >>> boxes = [Box((0.4, 0.4, 0.4), (x, 1, 0.2)) for x in (-0.5, 0.0, 0.5)]
    >>> dm = RandomDecisionMaker(random_state=0)
    >>> 0 <= dm.choose(boxes, []).index < 3
    True
    """

    name = "random"

    def __init__(self, random_state=None):
        self.random_state = random_state
        self._rng = check_random_state(random_state)

    def choose(self, boxes, points, *, random_state=None, support=None) -> Choice:
        boxes = _check_boxes(boxes)
        _check_points(points)
        rng = self._rng if random_state is None else check_random_state(random_state)
        return Choice(index=int(rng.integers(len(boxes))))

    def __repr__(self) -> str:
        return f"RandomDecisionMaker(random_state={self.random_state!r})"


class OracleDecisionMaker(DecisionMaker):
    """Ground truth: the box of minimum true cost (ties to the lowest index).

    The best any decision maker can do (MSE(cost) = 0); it needs the set's ground
    truth, given here or per call through ``choose(..., support=...)``.

    Parameters
    ----------
    support : array_like of bool, shape (n, n), optional
        ``support[i, j]`` = box i supports box j, for the set's boxes in order.

    Examples
    --------
    >>> from prsr import Box
    >>> boxes = [Box((0.4, 0.4, 0.4), (0, 1, z)) for z in (0.2, 0.6, 1.0)]
    >>> OracleDecisionMaker([[0, 1, 1], [0, 0, 1], [0, 0, 0]]).choose(boxes, []).index
    2
    """

    name = "oracle"

    def __init__(self, support=None):
        self.support = None if support is None else _check_support(support)

    def choose(self, boxes, points, *, random_state=None, support=None) -> Choice:
        boxes = _check_boxes(boxes)
        _check_points(points)
        truth = self.support if support is None else _check_support(support)
        if truth is None:
            raise InvalidInputError(
                "OracleDecisionMaker needs the set's ground truth: pass support=(n, n) to the "
                "constructor or to choose()."
            )
        if truth.shape[0] != len(boxes):
            raise InvalidInputError(
                f"support describes {truth.shape[0]} boxes but {len(boxes)} boxes were given."
            )
        c = true_costs(truth)
        return Choice(index=argmin_cost(c), expected_costs=c.astype(np.float64))


def recommended(classifier=None, **options):
    """The recommended decision maker (:class:`prsr.decision.recommended.RecommendedDecisionMaker`).

    The paper's world model and payoff, with physically impossible support ruled
    out, the undetected boxes the point cloud shows in the expected cost, and ties
    to the highest box.  Same ``choose(boxes, points, random_state=...)`` as the
    other makers.

    Examples
    --------
    >>> recommended().name
    'recommended'
    """
    from .recommended import RecommendedDecisionMaker

    return RecommendedDecisionMaker(classifier, **options)
