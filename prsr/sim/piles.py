"""Seeded piles of 7 cartons of four sizes, like the paper's real configuration (Fig. 6a).

The paper tests its decision maker on one real pile: seven cartons of four sizes
in a mock-up container, not a neat grid.  :func:`random_pile` draws such piles
from a seed: two cartons on the floor against the back wall with a gap, a third
bridging them (a box on two others), and four more from one of two recipes:

- ``"lean"``: three cartons stacked on the bridge (two and a loose carton in front
  where the roof is too low for three), and a carton standing on end, leaning on
  the side of a floor carton;
- ``"step"``: two cartons stacked on the bridge, a lower carton in front of a floor
  carton, and a carton lying tilted from the floor carton's front top edge down to
  the lower carton's top.

Types, gaps, offsets, yaws and tilt angles are drawn; physics (pybullet) settles
the pile, the sensor scans it and the default labeller labels it.

:func:`accepted_piles` keeps the first piles of a seeded candidate stream whose
*cost structure* is like the paper's (:func:`pile_acceptance`): the rule reads only
the ground truth of the pile, never a decision maker's result, and is fixed here
before any pile was evaluated.

Frame: as :mod:`prsr.sim` (x across, y from the door to the back wall, z up).
"""

from __future__ import annotations

import itertools

import numpy as np

from .._validation import check_positive_int, recorded_seed, seed_alias
from ..exceptions import InvalidInputError, SimulationError
from ..scene.simulated import derive_seed
from ..scene.support import true_costs
from .physics import settle
from .pile_recipes import PILE_BOX_TYPES, PILE_CONTAINER, random_pile
from .scene import simulate_configuration

__all__ = [
    "PILE_ACCEPTANCE",
    "PILE_BOX_TYPES",
    "PILE_CONTAINER",
    "PILE_SENSOR",
    "accepted_piles",
    "pile_acceptance",
    "pile_scene",
    "random_pile",
]

#: The sensor of the piles: another sensor than the training scenes' (160 x 120 at
#: (0, -0.5, 1.0), pitch -25): 640 x 480 from another spot and angle, with the depth-dependent
#: Kinect noise of :class:`prsr.sim.SensorOptions`.
PILE_SENSOR = {
    "resolution": (640, 480),
    "camera_position": (0.15, -0.7, 1.0),
    "camera_pitch": -18.0,
    "noise": True,
}

#: The acceptance rule of :func:`pile_acceptance`, fixed before any pile was evaluated:
#: the largest true cost at least 4 (the paper's random MSE of 3.5 needs boxes carrying
#: four or more), the closed-form expected MSE(cost) of a random choice over the 21 sets
#: of r = 5 within 1 of the paper's 3.5, every box detected by the sensor, and the pile
#: at rest as drawn (no box moved more than 5 cm or turned more than 10 degrees while
#: settling).
PILE_ACCEPTANCE = {
    "min_largest_cost": 4,
    "random_mse_r5": (2.5, 4.5),
    "max_settle_displacement": 0.05,
    "max_settle_rotation_deg": 10.0,
}


def pile_acceptance(scene, settle_displacement=None, settle_rotation=None) -> dict:
    """Whether a settled, labelled pile has the paper's cost structure (:data:`PILE_ACCEPTANCE`).

    Reads only the ground truth (``scene.support``), the detection and the settling
    record, never a decision maker's result.

    Parameters
    ----------
    scene : object with ``support`` (n, n) bool and ``detectable``
        ``support[i, j]``: box i supports box j.
    settle_displacement, settle_rotation : sequence of float, optional
        Per box, how far (m) and how much (degrees) it moved while settling.

    Returns
    -------
    dict
        ``accepted`` and the quantities tested: ``largest_cost``,
        ``random_mse_r5``, ``all_detected``, ``at_rest``.

    Examples
    --------
    A tower of 7: costs 6..0; random's expected MSE over the sets of 5 is 6.

    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> tower = SimpleNamespace(support=np.triu(np.ones((7, 7), bool), 1), detectable=range(7))
    >>> r = pile_acceptance(tower)
    >>> r["largest_cost"], round(r["random_mse_r5"], 3), r["accepted"]
    (6, 6.0, False)
    """

    def random_expected_mse(sub):  # the random maker's closed form (prsr.experiments.metrics)
        c = true_costs(sub).astype(np.float64)
        return float(np.mean((c - c.min()) ** 2))

    support = np.asarray(scene.support, dtype=bool)
    n = support.shape[0]
    rule = PILE_ACCEPTANCE
    largest = int(true_costs(support).max())
    r5 = [random_expected_mse(support[np.ix_(s, s)]) for s in itertools.combinations(range(n), 5)]
    mse5 = float(np.mean(r5)) if r5 else float("nan")
    detected = len(np.asarray(scene.detectable)) == n
    at_rest = _at_rest(
        [0.0] if settle_displacement is None else settle_displacement,
        [0.0] if settle_rotation is None else settle_rotation,
    )
    lo, hi = rule["random_mse_r5"]
    return {
        "accepted": bool(
            largest >= rule["min_largest_cost"] and lo <= mse5 <= hi and detected and at_rest
        ),
        "largest_cost": largest,
        "random_mse_r5": mse5,
        "all_detected": bool(detected),
        "at_rest": bool(at_rest),
    }


def _at_rest(displacement, rotation) -> bool:
    rule = PILE_ACCEPTANCE
    return bool(
        float(np.max(displacement)) <= rule["max_settle_displacement"]
        and float(np.max(rotation)) <= rule["max_settle_rotation_deg"]
    )


@seed_alias
def pile_scene(boxes, random_state=0, **options):
    """Settle, scan (with :data:`PILE_SENSOR` unless overridden) and label a pile.

    Parameters
    ----------
    boxes : sequence of Box
    random_state : int or numpy.random.Generator, default 0
        Seed of the sensor noise, as in :func:`prsr.sim.simulate_configuration`
        (``seed=`` is a deprecated alias).
    **options
        Simulator options.

    Returns
    -------
    prsr.sim.SimulatedScene
    """
    return simulate_configuration(
        boxes, random_state=random_state, **{**PILE_CONTAINER, **PILE_SENSOR, **options}
    )


@seed_alias
def accepted_piles(random_state=0, count: int = 5, max_candidates: int = 80, **options) -> list:
    """The first ``count`` piles of a seeded candidate stream that pass :func:`pile_acceptance`.

    Candidate k is :func:`random_pile` of ``derive_seed(seed, 4, k)``; the sensor noise
    of its scan is seeded by the same number.  Candidates are tried in order, so the
    piles are fixed by the seed alone, before anything is evaluated on them.

    Parameters
    ----------
    random_state : int or numpy.random.Generator, default 0
        The seed: an int, or a Generator from which one int is drawn
        (``integers(2**63)``).  ``seed=`` is a deprecated alias.
    count : int, default 5
    max_candidates : int, default 80
    **options
        Simulator options for :func:`pile_scene`.

    Returns
    -------
    list of (int, SimulatedScene, dict)
        Candidate number, the scene, and its :func:`pile_acceptance` record; the
        records of the rejected candidates are not returned but counted in the
        last record's ``candidates_tried``.
    """
    seed = recorded_seed(random_state)
    count = check_positive_int(count, "count")
    max_candidates = check_positive_int(max_candidates, "max_candidates")
    out = []
    for k in range(max_candidates):
        s = derive_seed(seed, 4, k) % 2**63
        try:
            boxes = random_pile(s)
            # settling alone first: a pile that does not stay as drawn is not scanned
            rest = settle(boxes, **PILE_CONTAINER)
            if not _at_rest(rest.displacement, rest.rotation):
                continue
            scene = pile_scene(boxes, random_state=s, **options)
        except (SimulationError, InvalidInputError):  # unstable or overlapping draws
            continue
        d = scene.diagnostics
        record = pile_acceptance(scene, d.get("settle_displacement"), d.get("settle_rotation"))
        if record["accepted"]:
            record["candidates_tried"] = k + 1
            out.append((k, scene, record))
            if len(out) == count:
                return out
    raise InvalidInputError(
        f"only {len(out)} of {max_candidates} candidate piles passed the acceptance rule; "
        f"raise max_candidates (count={count})."
    )
