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
3. **Ties to the highest box**: costs within ``tie_tolerance`` of the minimum are told
   apart by the height of the boxes' centres (the highest first), not by index.
4. **Physics on what was detected** (optional, injected): a ``removal_check``
   callable (:class:`prsr.sim.detected.DetectedRemovalCheck`) removes each of the
   ``physics_candidates`` boxes of lowest :math:`C_j` from a scene rebuilt from the
   detected boxes and counts the detected boxes that move, :math:`m_j`.  The
   choice is the candidate of least :math:`C_j + w\\,m_j` (``w`` =
   ``physics_weight``), ties to the highest.  The decision layer does not run the
   simulator itself: the check is passed in (:func:`prsr.policies.recommended`
   wires the simulator's).  Options, off by default: ``phantoms=True`` puts boxes
   fitted to the unexplained cloud points into the check's scene
   (:func:`prsr.scene.phantoms.phantom_boxes`); ``physics_rule="highest-still"`` takes
   the highest tested candidate whose check moves at most ``still_threshold`` boxes.
5. **Learned removal risk** (optional, ``risk_model``, :mod:`prsr.learning.removal_risk`):
   the tested candidates scored by a model of how many boxes of the whole container
   move, fitted to removal tests of simulated containers.

``P[i, j]`` is everywhere the probability that box i supports box j.  Boxes remembered
from earlier scans (:mod:`prsr.decision.memory`) join as context (``choosable``).

References
----------
.. [1] R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal,
   "Probabilistic Relational Scene Representation and Decision Making Under
   Incomplete Information for Robotic Manipulation Tasks", ICRA 2014.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_flag, check_probability_matrix, check_random_state
from ..exceptions import InvalidInputError
from ..inference.exact import exact_posterior
from ..inference.mcmc import sample_posterior
from ..inference.options import check_sampler_keywords
from ..learning.removal_risk import removal_features
from ..scene import check_boxes, check_points
from ..scene._frame import warn_frame
from ..scene.geometry import warn_overlapping, warn_oversized
from ..scene.phantoms import carton_counts, check_phantom_options, phantom_boxes
from ..scene.points import DEFAULT_BOUNDS
from ._candidates import (
    PHYSICS_RULES,
    TIE_TOLERANCE,
    check_choosable,
    check_physics_options,
    highest_tied,
    removal_candidates,
    started_check,
    tested_scores,
)
from ._decide import check_decidable, choose_method
from ._result import Decision, RecommendedDecision
from .evidence import check_nonnegative, impossible_support, unseen_load
from .makers import ProbabilityDecisionMaker

__all__ = [
    "PHYSICS_RULES",
    "RecommendedDecision",
    "RecommendedDecisionMaker",
    "impossible_support",
    "removal_candidates",
    "unseen_load",
]


def _plain(d: RecommendedDecision) -> Decision:
    """What ``choose`` returns: the action, the costs minimised and P after the hard factors."""
    return Decision(action=d.action, expected_costs=d.expected_costs, P=d.P)


#: The inference methods of the recommended maker (:func:`prsr.decide`'s but "pyro").
_METHODS = ("auto", "exact", "mcmc")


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
    removal_check : callable, optional
        ``removal_check(boxes, candidates, random_state=...)`` -> movers per
        candidate (:class:`prsr.sim.detected.DetectedRemovalCheck`); None: no
        physics.  One with a ``start(boxes)`` method is started before the sampler
        (:func:`prsr.decision._candidates.started_check`).
    physics_candidates : int >= 1, default 5
        How many boxes of lowest :math:`C_j` the check tests.
    physics_weight : float >= 0, default 1
        Weight ``w`` of the movers in :math:`C_j + w\\,m_j`.
    height_candidates : int >= 0, default 0
        Also test this many of the highest detected boxes (by centre), beside the
        ``physics_candidates`` of lowest :math:`C_j`.
    physics_rule : {"score", "highest-still"}, default "score"
        How the check's movers decide among the tested candidates: "score", the
        least :math:`C_j + w\\,m_j` (ties to the highest); "highest-still", the
        highest tested candidate with :math:`m_j \\le` ``still_threshold`` (by centre,
        ties to the lowest index, as the greedy oracle), else the least score.  Needs
        ``removal_check``; not with ``risk_model``.
    still_threshold : float >= 0, default 0
        With ``physics_rule="highest-still"``: the most movers (phantoms counted with
        their weights) for a candidate to count as moving nothing.
    phantoms : bool, default False
        Put estimated undetected boxes (:func:`prsr.scene.phantoms.phantom_boxes`,
        from the cloud points no detected box explains) into the check's rebuilt
        scene; a phantom that moves counts the cartons it stands for
        (:func:`prsr.scene.phantoms.carton_counts`).  Needs ``removal_check``.
    phantom_weight : float >= 0, default 1
        What one carton of a moving phantom counts, against 1 for a detected box
        (phantoms are guesses).
    phantom_options : dict, optional
        Options of :func:`prsr.scene.phantoms.phantom_boxes` (checked at once).
    risk_model : fitted regressor, optional
        A removal risk (:func:`prsr.learning.removal_risk.load_default_removal_risk`):
        the tested candidates are scored by its ``predict`` on
        :func:`prsr.learning.removal_risk.removal_features` instead of
        :math:`C_j + w\\,m_j`.  Needs ``removal_check``.
    risk_threshold : float >= 0, default 0
        With a risk model: the highest tested candidate of risk below this is taken,
        else the one of least risk (0: always the least risk, ties to the highest).
    risk_weight : float >= 0, optional
        Given: the risk is added, times this, to :math:`C_j + w\\,m_j` instead of
        replacing it (``risk_threshold`` then unused).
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
    reads_points = True

    def __init__(
        self,
        classifier=None,
        *,
        rule_out_above: bool = True,
        use_unseen_load: bool = True,
        tie_tolerance: float = TIE_TOLERANCE,
        method: str = "auto",
        load_options: dict | None = None,
        removal_check=None,
        physics_candidates: int = 5,
        physics_weight: float = 1.0,
        height_candidates: int = 0,
        physics_rule: str = "score",
        still_threshold: float = 0.0,
        phantoms: bool = False,
        phantom_weight: float = 1.0,
        phantom_options: dict | None = None,
        risk_model=None,
        risk_threshold: float = 0.0,
        risk_weight: float | None = None,
        **sampler_options,
    ):
        super().__init__(classifier)
        flags = (
            ("rule_out_above", rule_out_above),
            ("use_unseen_load", use_unseen_load),
            ("phantoms", phantoms),
        )
        rule_out_above, use_unseen_load, phantoms = (check_flag(f, name) for name, f in flags)
        if not isinstance(method, str) or method not in _METHODS:
            raise InvalidInputError(
                f"method must be one of {_METHODS}; got {method!r} ('pyro': PayoffDecisionMaker)."
            )
        self.rule_out_above = rule_out_above
        self.use_unseen_load = use_unseen_load
        self.tie_tolerance = check_nonnegative("tie_tolerance", tie_tolerance)
        self.method = method
        self.load_options = dict(load_options or {})
        if removal_check is not None and not callable(removal_check):
            raise InvalidInputError(
                f"removal_check must be a callable (boxes, candidates, random_state=...) or "
                f"None; got {type(removal_check).__name__}. Pass a "
                "prsr.sim.detected.DetectedRemovalCheck()."
            )
        self.removal_check = removal_check
        self.physics_candidates = check_nonnegative(
            "physics_candidates", physics_candidates, integer=True
        )
        if self.physics_candidates < 1:
            raise InvalidInputError(
                f"physics_candidates must be an integer >= 1; got {physics_candidates!r}."
            )
        self.physics_weight = check_nonnegative("physics_weight", physics_weight)
        self.height_candidates = check_nonnegative(
            "height_candidates", height_candidates, integer=True
        )
        if phantoms and removal_check is None:
            raise InvalidInputError(
                "phantoms=True puts estimated undetected boxes into the removal check's scene; "
                "got no removal_check. Pass one (prsr.policies.recommended() does) or drop "
                "phantoms."
            )
        if phantom_options is not None and not isinstance(phantom_options, dict):
            raise InvalidInputError(
                f"phantom_options must be a dict of prsr.scene.phantoms.phantom_boxes options; "
                f"got {type(phantom_options).__name__}."
            )
        self.phantoms = phantoms
        self.phantom_weight = check_nonnegative("phantom_weight", phantom_weight)
        self.phantom_options = check_phantom_options(**(phantom_options or {}))
        check_physics_options(removal_check, risk_model, physics_rule)
        self.risk_model = risk_model
        self.physics_rule = physics_rule
        self.still_threshold = check_nonnegative("still_threshold", still_threshold)
        self.risk_threshold = check_nonnegative("risk_threshold", risk_threshold)
        self.risk_weight = (
            None if risk_weight is None else check_nonnegative("risk_weight", risk_weight)
        )
        self.sampler_options = check_sampler_keywords(sampler_options, type(self))

    def choose(self, boxes, points, *, random_state=None, support=None) -> Decision:
        boxes = check_boxes(boxes)
        self._check_decidable(len(boxes))  # before the features of every pair
        warn_overlapping(boxes)
        warn_frame(boxes)
        points = check_points(points)
        P = self.probabilities(boxes, points)  # warns once if the sizes are not metres
        return _plain(self._decide(P, boxes, points, random_state, None))

    def choose_from_probabilities(self, P, boxes=None, **options) -> Decision:
        """Choose from precomputed support probabilities of the detected boxes.

        Parameters and keywords are those of :meth:`decide`.

        Returns
        -------
        Decision
            ``expected_costs``: the costs :math:`C_j` minimised; ``P``: the support
            probabilities after the hard factors.
        """
        return _plain(self.decide(P, boxes, **options))

    def decide(self, P, boxes=None, *, points=None, random_state=None, bounds=None, choosable=None):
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
            ``load_options``, else :data:`prsr.scene.points.DEFAULT_BOUNDS`).
        choosable : int, optional
            Only the first ``choosable`` boxes may be chosen (None: all); the others are
            context, as boxes remembered from earlier scans (:mod:`prsr.decision.memory`).

        Returns
        -------
        RecommendedDecision
        """
        if boxes is None:
            raise InvalidInputError(
                "the recommended decision maker reads the boxes' geometry: pass boxes= with P."
            )
        boxes = check_boxes(boxes)
        warn_oversized(boxes)
        return self._decide(P, boxes, points, random_state, bounds, choosable)

    def _decide(self, P, boxes, points, random_state, bounds, choosable=None):
        P = check_probability_matrix(P)
        rng = check_random_state(random_state)  # the check's; checked also for exact inference
        n = P.shape[0]
        if len(boxes) != n:
            raise InvalidInputError(
                f"P describes {n} objects but {len(boxes)} boxes were given; pass this set's P."
            )
        last = n if choosable is None else check_choosable(choosable, n)  # before the work
        P = P.copy()
        if self.rule_out_above:
            P[impossible_support(boxes)] = 0.0
        method = "exact" if choose_method(n, self.method) == "exact" else "mcmc"
        where = bounds if bounds is not None else self.load_options.get("bounds")
        where = DEFAULT_BOUNDS if where is None else where  # the container, for the cloud
        check = None
        if self.removal_check is not None:  # begun before the sampler: see started_check
            extra = None
            if self.phantoms and points is not None:
                ghosts = phantom_boxes(boxes, points, bounds=where, **self.phantom_options)
                weights = self.phantom_weight * carton_counts(ghosts, boxes)
                extra = {"phantoms": ghosts, "phantom_weights": weights}
            check = started_check(self.removal_check, boxes, extra)
        if method == "exact":
            posterior = exact_posterior(P)
        else:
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
        movers = risk = None
        open_costs = np.where(np.arange(n) < last, costs, np.inf)  # context: no candidate
        score, tolerance = open_costs, self.tie_tolerance
        if check is not None:
            k, h = self.physics_candidates, self.height_candidates
            tested = removal_candidates(open_costs, boxes, k, h)
            tested = tested[np.isfinite(open_costs[tested])]
            found = check(tested, random_state=rng)
            movers = np.full(n, np.nan)
            movers[tested] = found
            if self.risk_model is not None:
                cloud = np.zeros((0, 3)) if points is None else points
                X = removal_features(boxes, cloud, bounds=where, expected_costs=costs, unseen=u,
                                     movers=movers)  # fmt: skip
                risk = np.full(n, np.nan)
                risk[tested] = self.risk_model.predict(X[tested])
            score, tolerance = tested_scores(
                costs, tested, found, physics_weight=self.physics_weight,
                physics_rule=self.physics_rule, still_threshold=self.still_threshold,
                tolerance=tolerance, risk=risk, risk_threshold=self.risk_threshold,
                risk_weight=self.risk_weight,
            )  # fmt: skip
        return RecommendedDecision(
            action=highest_tied(score, boxes, tolerance),
            expected_costs=costs,
            posterior=posterior,
            method=method,
            scores=score,
            unseen_load=u,
            P=P,
            physics_movers=movers,
            removal_risk=risk,
        )

    def _check_decidable(self, n: int) -> None:
        check_decidable(n, self.method)

    def __repr__(self) -> str:
        return (
            f"RecommendedDecisionMaker(rule_out_above={self.rule_out_above}, "
            f"use_unseen_load={self.use_unseen_load}, tie_tolerance={self.tie_tolerance}, "
            f"method={self.method!r}, physics={self.removal_check is not None}, "
            f"phantoms={self.phantoms}, risk={self.risk_model is not None}, "
            f"physics_rule={self.physics_rule!r})"
        )
