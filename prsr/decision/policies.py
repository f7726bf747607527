"""Decision makers: which box of an incomplete set to unload first.

Every decision maker answers the same question through one method,
``choose(boxes, points) -> Decision``: given the detected boxes of an incomplete set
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

import numpy as np

from .._validation import check_flag, check_random_state
from ..exceptions import InvalidInputError
from ..inference.options import SamplerOptions
from ..inference.posterior import argmin_cost
from ..learning.removal_risk import load_default_removal_risk
from ..scene import check_boxes, check_points, check_support, true_costs
from ..scene._frame import warn_frame
from ..sim.detected import DetectedRemovalCheck, default_workers
from ._decide import check_decidable, check_method, decide
from ._result import Decision
from .makers import DecisionMaker, ProbabilityDecisionMaker
from .recommended import RecommendedDecisionMaker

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


#: The decision makers' result is the one result type of a decision (its old name).
Choice = Decision

#: Sampler options of :func:`recommended` where none are given (a None value counts as
#: not given, so ``prsr decide`` and ``prsr demo`` without ``--samples`` get them): the
#: unloading loop's 500 draws per chain (``prsr.unload.SAMPLER_OPTIONS``), under which
#: every documented study of the maker ran, instead of the sampler's 4000 (8000 up to 10
#: boxes).  One decision of 26 boxes: 0.52-0.58 s against 1.15-1.34 s, the same box in
#: every decision compared (docs/benchmarks.md, "Sampler speed targets, fourth pass").
RECOMMENDED_SAMPLER_OPTIONS = {"num_samples": 500}


class PayoffDecisionMaker(ProbabilityDecisionMaker):
    """The paper's SVM + payoff decision maker (section IV).

    Estimates P with the support classifier, builds the posterior over consistent
    (transitive) worlds and removes the box of minimum expected cost (Eq. 12-13),
    through :func:`prsr.decide`.

    Parameters
    ----------
    classifier : fitted classifier, optional
        Passed to :func:`prsr.classifier.support_probabilities`; None = default model.
    method : {"auto", "exact", "mcmc", "pyro"}, default "auto"
        Inference method of :func:`prsr.decide`.
    sampler : SamplerOptions, optional
        Settings of the sampler (:class:`prsr.inference.SamplerOptions`).
    **decide_options
        The same settings as keywords (num_samples, ...), instead of ``sampler``.

    Examples
    --------
    Box 0 surely carries box 1, which carries box 2: remove box 2.

    >>> P = [[0, 0.95, 0.5], [0.05, 0, 0.9], [0.05, 0.1, 0]]
    >>> PayoffDecisionMaker().choose_from_probabilities(P).index
    2
    """

    name = "SVM+payoff"

    def __init__(
        self,
        classifier=None,
        method: str = "auto",
        *,
        sampler: SamplerOptions | None = None,
        **decide_options,
    ):
        super().__init__(classifier)
        self.method = check_method(method)
        if decide_options:  # checked now, before any set is decided
            if sampler is not None:
                raise InvalidInputError(
                    "pass the sampler settings either as sampler=SamplerOptions(...) or as "
                    f"keywords; got both (keywords {sorted(decide_options)})."
                )
            sampler = SamplerOptions.from_keywords(decide_options)
        self.sampler = sampler
        self.decide_options = decide_options

    def _check_decidable(self, n: int) -> None:
        check_decidable(n, self.method)

    def _choose(self, P, random_state) -> Decision:
        return decide(P, method=self.method, random_state=random_state, sampler=self.sampler)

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

    def _choose(self, P, random_state) -> Decision:
        ec = P.sum(axis=1)
        return Decision(action=argmin_cost(ec), expected_costs=ec, P=P)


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

    def choose(self, boxes, points, *, random_state=None, support=None) -> Decision:
        boxes = check_boxes(boxes)
        check_points(points)
        warn_frame(boxes)  # "highest" reads z up
        heights = np.array([b.position[2] for b in boxes], dtype=np.float64)
        return Decision(action=argmin_cost(-heights))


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

    def choose(self, boxes, points, *, random_state=None, support=None) -> Decision:
        boxes = check_boxes(boxes)
        check_points(points)
        rng = self._rng if random_state is None else check_random_state(random_state)
        return Decision(action=int(rng.integers(len(boxes))))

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
        self.support = None if support is None else check_support(support)

    def choose(self, boxes, points, *, random_state=None, support=None) -> Decision:
        boxes = check_boxes(boxes)
        check_points(points)
        truth = self.support if support is None else check_support(support)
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
        return Decision(action=argmin_cost(c), expected_costs=c.astype(np.float64))


def recommended(
    classifier=None, *, physics: bool = True, container=None, risk: bool = False, **options
):
    """The recommended decision maker (:class:`prsr.decision.recommended.RecommendedDecisionMaker`).

    The paper's world model and payoff, with physically impossible support ruled
    out, the undetected boxes the point cloud shows in the expected cost, ties to
    the highest box, and (``physics=True``) removal tests on a scene rebuilt from
    the detected boxes among the best candidates
    (:class:`prsr.sim.detected.DetectedRemovalCheck`).  Same
    ``choose(boxes, points, random_state=...)`` as the other makers.

    Parameters
    ----------
    classifier : fitted classifier, optional
    physics : bool, default True
        Wire the simulator's removal check; False gives the maker without it (the
        recommended maker before issue 16's physics ingredient).
    container : prsr.sim.Container, optional
        The container the removal check rebuilds the scene in (default: the
        simulator's default container).
    risk : bool, default False
        Score the tested candidates by the shipped learned removal risk
        (:func:`prsr.learning.removal_risk.load_default_removal_risk`), testing the
        5 highest boxes beside the 5 of lowest cost (``height_candidates=5`` unless
        given), as it was trained, and the least risk chosen without a tolerance
        (``tie_tolerance=0`` unless given).  Needs ``physics=True``.
    **options
        Other arguments of ``RecommendedDecisionMaker`` (``removal_check`` replaces
        the simulator's check), sampler options included: where they leave one of
        :data:`RECOMMENDED_SAMPLER_OPTIONS` out or None, it applies (500 draws per chain).

    Examples
    --------
    >>> recommended().name, recommended().removal_check is not None
    ('recommended', True)
    >>> recommended(physics=False).removal_check is None
    True
    """
    physics, risk = check_flag(physics, "physics"), check_flag(risk, "risk")
    if risk:
        if not physics:
            raise InvalidInputError(
                "risk=True reads the physics check's movers; got physics=False. Drop one."
            )
        options.setdefault("risk_model", load_default_removal_risk())
        options.setdefault("height_candidates", 5)
        # the risk is a small continuous number: a tolerance of 0.05 would tie most
        # candidates and hand the choice back to height (measured: worse)
        options.setdefault("tie_tolerance", 0.0)
    if physics and options.get("removal_check") is None:
        where = {} if container is None else {"container": container}
        # the candidates' removal runs on two processes where two cores are free
        options["removal_check"] = DetectedRemovalCheck(workers=default_workers(), **where)
    elif container is not None:
        raise InvalidInputError(
            "container applies to the simulator's removal check; got physics=False or a "
            "removal_check of your own. Drop container."
        )
    for key, value in RECOMMENDED_SAMPLER_OPTIONS.items():
        if options.get(key) is None:
            options[key] = value
    return RecommendedDecisionMaker(classifier, **options)
