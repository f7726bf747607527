"""The physics check's candidates, and how its movers (and a learned risk) score them (private).

:class:`prsr.decision.recommended.RecommendedDecisionMaker` starts its removal check
before it samples (:func:`started_check`), tests a few candidates with it
(:func:`removal_candidates`) and chooses among them by
:func:`tested_scores`, the highest of those tied within the returned tolerance
(:func:`highest_tied`).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from ..exceptions import InvalidInputError
from ..inference.posterior import argmin_cost

#: What decides among the tested candidates (``physics_rule``): the least
#: :math:`C_j + w\,m_j` ("score"), or the highest whose check moves at most
#: ``still_threshold`` boxes, else the least score ("highest-still").
PHYSICS_RULES = ("score", "highest-still")

#: Costs within this of the least tie, and ties go to the highest box (:func:`highest_tied`).
TIE_TOLERANCE = 0.05


def check_physics_options(removal_check, risk_model, physics_rule) -> None:
    """Refuse a risk model or a physics rule that the maker's other options cannot serve."""
    if risk_model is not None and (removal_check is None or not hasattr(risk_model, "predict")):
        raise InvalidInputError(
            "risk_model must be a fitted removal risk with predict() (prsr.learning."
            "removal_risk.load_default_removal_risk()), and reads the removal check's "
            f"movers; got {type(risk_model).__name__} with removal_check="
            f"{type(removal_check).__name__}. Pass both, or neither."
        )
    if physics_rule not in PHYSICS_RULES:
        raise InvalidInputError(
            f"physics_rule must be one of {PHYSICS_RULES}; got {physics_rule!r}."
        )
    if physics_rule != "score" and (removal_check is None or risk_model is not None):
        raise InvalidInputError(
            f"physics_rule={physics_rule!r} decides by the removal check's movers: it needs "
            f"a removal_check and no risk_model; got removal_check="
            f"{type(removal_check).__name__}, risk_model={type(risk_model).__name__}."
        )


def check_choosable(choosable, n: int) -> int:
    """How many of the ``n`` boxes, from the first, may be chosen (checked)."""
    if isinstance(choosable, bool) or not isinstance(choosable, (int, np.integer)):
        raise InvalidInputError(f"choosable must be an integer count; got {choosable!r}.")
    if not 1 <= choosable <= n:
        raise InvalidInputError(
            f"choosable must be between 1 and the {n} boxes given; got {choosable}."
        )
    return int(choosable)


def removal_candidates(costs, boxes, physics_candidates: int, height_candidates: int = 0):
    """The boxes the removal check tests: the ``physics_candidates`` of lowest cost (ties
    to the highest centre), then those of the ``height_candidates`` highest not among them."""
    heights = np.array([b.position[2] for b in boxes])
    order = np.lexsort((-heights, costs))  # lowest cost, then the highest
    tested = order[:physics_candidates]
    if height_candidates:
        highest = np.argsort(-heights, kind="stable")[:height_candidates]
        tested = np.concatenate([tested, np.setdiff1d(highest, tested)])
    return tested


def started_check(removal_check, boxes, phantoms=None):
    """The removal check of ``boxes``, begun at once where the check can, as
    ``movers(candidates, random_state=...)`` -> one float per candidate (checked).

    A check with a ``start`` method (as :meth:`prsr.sim.detected.DetectedRemovalCheck.start`,
    whose control run then goes on in a worker while the maker samples) is started; a
    plain callable is called with the candidates.  ``phantoms``: its keyword arguments
    ``phantoms`` and ``phantom_weights``, or None.
    """
    extra = phantoms or {}
    if hasattr(removal_check, "start"):
        check = removal_check.start(boxes, **extra)
    else:
        check = partial(removal_check, boxes, **extra)

    def movers(tested, random_state=None):
        return checked_movers(check(tested, random_state=random_state), tested)

    return movers


def checked_movers(found, tested) -> np.ndarray:
    """The removal check's answer as floats, one per tested candidate, or an error."""
    found = np.asarray(found, dtype=np.float64)
    if found.shape != tested.shape:
        raise InvalidInputError(
            f"removal_check must return one number per candidate ({len(tested)}); "
            f"got shape {found.shape}."
        )
    return found


def tested_scores(costs, tested, found, *, physics_weight, physics_rule, still_threshold,
                  tolerance, risk=None, risk_threshold=0.0, risk_weight=None):  # fmt: skip
    """The score to minimise (inf off the tested candidates) and its tie tolerance.

    ``found``: the check's movers of the ``tested`` candidates; ``risk`` (n,): the
    learned removal risk (NaN where not tested) or None; the other arguments are the
    maker's options of the same names.

    >>> costs = np.array([0.2, 0.0, 0.5])
    >>> tested_scores(costs, np.array([1, 0]), np.array([2.0, 0.0]), physics_weight=1.0,
    ...               physics_rule="score", still_threshold=0.0, tolerance=0.05)
    (array([0.2, 2. , inf]), 0.05)
    """
    score = np.full(costs.shape[0], np.inf)
    score[tested] = costs[tested] + physics_weight * found
    if physics_rule == "highest-still":
        still = tested[found <= still_threshold]  # those that move nothing
        if len(still):
            tolerance = _only(score, tested, still)
    if risk is not None:
        safe = tested[risk[tested] < risk_threshold]
        if risk_weight is not None:
            score[tested] += risk_weight * risk[tested]
        elif risk_threshold > 0 and len(safe):
            tolerance = _only(score, tested, safe)
        else:
            score[tested] = risk[tested]
    return score, tolerance


def _only(score, tested, keep) -> float:
    """Leave only ``keep`` of the tested candidates, tied at 0, so that the highest of them
    wins; the tie tolerance that does it."""
    score[tested] = np.inf
    score[keep] = 0.0
    return 1.0


def highest_tied(score: np.ndarray, boxes, tolerance: float) -> int:
    """The box of least ``score``; among those within ``tolerance`` of it, the highest (by
    centre; the lowest index of equally high ones).  ``tolerance`` 0: the paper's ties."""
    if tolerance == 0:
        return argmin_cost(score)
    tied = np.flatnonzero(score <= float(score.min()) + tolerance)
    heights = np.array([boxes[int(k)].position[2] for k in tied])
    return int(tied[np.argmax(heights)])
