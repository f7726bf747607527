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
import math

import numpy as np

from .._validation import check_positive_int, check_random_state, recorded_seed, seed_alias
from ..exceptions import InvalidInputError, SimulationError
from ..scene.geometry import Box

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

#: The four carton sizes (m) and masses (kg) of the paper's pile (as the rebuilt one's).
PILE_BOX_TYPES = (
    ((0.60, 0.40, 0.40), 10.0),
    ((0.40, 0.30, 0.30), 5.0),
    ((0.50, 0.35, 0.25), 6.0),
    ((0.30, 0.25, 0.20), 3.0),
)

#: The mock-up container of the rebuilt pile (width, height, length in m).
PILE_CONTAINER = {"width": 2.0, "height": 1.3, "length": 1.5}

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

_RECIPES = ("lean", "step", "ramp")
_GAP = 0.004  # spawn clearance above a support, m


def _rotation(euler_zyx_deg):
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("zyx", euler_zyx_deg, degrees=True)


def _make(kind: int, rotation, centre) -> Box:
    size, mass = PILE_BOX_TYPES[kind]
    return Box(
        size=size,
        position=tuple(float(v) for v in centre),
        orientation=tuple(rotation.as_quat()),
        mass=mass,
    )


def _corners(kind: int, rotation) -> np.ndarray:
    half = np.asarray(PILE_BOX_TYPES[kind][0]) / 2
    signs = np.array(list(itertools.product([-1, 1], repeat=3)))
    return rotation.apply(signs * half)


def _on_top(kind, rotation, x, back, top) -> Box:
    """A carton at x, its back ``back`` metres before the back wall, just above height ``top``."""
    c = _corners(kind, rotation)
    y = PILE_CONTAINER["length"] - back - c[:, 1].max()
    return _make(kind, rotation, (x, y, top + _GAP - c[:, 2].min()))


def _leaning(kind, side_x, toward: int, y, angle, base_height) -> Box:
    """A carton standing on end on the floor, its top leaning on a vertical face at x = side_x.

    ``toward`` is -1 when the face is on the carton's -x side.
    """
    # on end: its longest side vertical, then tilted about y towards the face
    for sign in (1, -1):
        rot = _rotation((0.0, sign * (90.0 - angle), 0.0))
        c = _corners(kind, rot)
        contact = int(np.argmin(c[:, 0]) if toward < 0 else np.argmax(c[:, 0]))
        if c[contact, 2] > 0:  # the corner touching the face is a top one: it leans on it
            break
    x = side_x - c[contact, 0] - toward * _GAP
    z = _GAP - c[:, 2].min()
    if z + c[contact, 2] > base_height - 0.02:
        raise SimulationError("the leaning carton reaches above its support")
    return _make(kind, rot, (x, y, z))


def _tilted(kind, x, edge, foot, yaw) -> Box:
    """A carton lying along y: its bottom face on an edge (y, z), its front bottom edge at foot.

    The edge is the front top edge of a higher carton behind; the foot lies on the top
    of a lower carton in front.  The carton's centre lies between the two.
    """
    (y1, z1), (y2, z2) = edge, foot
    length, _, thick = PILE_BOX_TYPES[kind][0]
    reach = math.hypot(y1 - y2, z1 - z2)
    if not length / 2 + 0.03 <= reach <= length - 0.08:
        raise SimulationError("the tilted carton does not fit its two supports")
    pitch = math.degrees(math.atan2(z1 - z2, y1 - y2))
    for sign in (1, -1):
        rot = _rotation((90.0 + yaw, 0.0, sign * pitch))
        axis = rot.apply([1.0, 0.0, 0.0])
        if axis[1] * axis[2] > 0:  # the long axis rises towards the back
            break
    up = np.array([0.0, y1 - y2, z1 - z2]) / reach
    bottom = np.array([x, y2, z2]) + up * (length / 2)  # centre of the bottom face
    normal = rot.apply([0.0, 0.0, 1.0])
    return _make(kind, rot, bottom + normal * (thick / 2 + _GAP))


def random_pile(random_state=None) -> list[Box]:
    """Draw the poses of a pile of 7 cartons of the four :data:`PILE_BOX_TYPES` (unsettled).

    Parameters
    ----------
    random_state : None, int or numpy.random.Generator

    Returns
    -------
    list of Box, length 7
        Floor cartons first; poses just above their supports (settle them with
        :func:`pile_scene`).

    Raises
    ------
    SimulationError
        The draw does not fit the container (rare; draw again).

    Examples
    --------
    >>> boxes = random_pile(0)
    >>> len(boxes), all(b.aabb[2] > -1e-9 for b in boxes)
    (7, True)
    """
    rng = check_random_state(random_state)
    w, h, length = PILE_CONTAINER["width"], PILE_CONTAINER["height"], PILE_CONTAINER["length"]
    recipe = _RECIPES[int(rng.integers(len(_RECIPES)))]

    # the floor cartons stand long side along y, leaving room at the front of their tops
    # the largest floor cartons leave room for a tilted carton's back before the bridge
    base = 0 if recipe in ("step", "ramp") else int(rng.choice([0, 1]))
    by, bx, bz = PILE_BOX_TYPES[base][0]
    turned = _rotation((90.0 + rng.normal(0.0, 2.0), 0.0, 0.0))
    bridge = int(rng.choice([0, 2]))
    span = PILE_BOX_TYPES[bridge][0][0]
    gap = rng.uniform(0.05, min(0.2, span - 0.3))
    centre = rng.uniform(-0.2, 0.2)
    back = length - by / 2 - 0.01 - rng.uniform(0.0, 0.03)
    left = _make(base, turned, (centre - gap / 2 - bx / 2 - 0.005, back, bz / 2 + _GAP))
    right = _make(base, turned, (centre + gap / 2 + bx / 2 + 0.005, back, bz / 2 + _GAP))
    boxes = [left, right]
    yaw = rng.normal(0.0, 4.0)
    top = bz + _GAP
    boxes.append(
        _on_top(
            bridge,
            _rotation((yaw, 0, 0)),
            centre + rng.normal(0, 0.02),
            0.01 + rng.uniform(0.0, 0.03),
            top,
        )
    )
    top = boxes[-1].aabb[5]
    lowest = min(t[0][2] for t in PILE_BOX_TYPES)
    stacked = 3 if recipe == "lean" and top + 3 * lowest < h - 0.03 else 2
    for left_to_stack in range(stacked, 0, -1):
        room = h - 0.03 - top - (left_to_stack - 1) * lowest
        kinds = [k for k in range(4) if PILE_BOX_TYPES[k][0][2] < room]
        if not kinds:
            raise SimulationError("no carton fits under the roof")
        kind = int(rng.choice(kinds))
        boxes.append(
            _on_top(
                kind,
                _rotation((rng.normal(0.0, 6.0), 0, 0)),
                centre + rng.normal(0, 0.03),
                0.01 + abs(rng.normal(0, 0.03)),
                top,
            )
        )
        top = boxes[-1].aabb[5]
    # the side of the leaning carton: where the container leaves more room
    lean_side = 1 if centre <= 0 else -1
    tilt_on = boxes[0] if lean_side > 0 else boxes[1]
    if recipe == "step":
        # a lower carton in front of one floor carton, and a carton tilted across the two
        # lower by 8-20 cm: the tilted carton lies at a slope it keeps (about 10-25 degrees)
        lower = [k for k in range(4) if 0.08 <= bz - PILE_BOX_TYPES[k][0][2] <= 0.2]
        front = int(rng.choice(lower))
        fy, _, fz = PILE_BOX_TYPES[front][0]  # turned: its long side along y
        f_gap = rng.uniform(0.03, 0.08)
        base_front = tilt_on.aabb[1]
        fxc = tilt_on.position[0] + rng.normal(0, 0.03)
        f = _make(
            front,
            _rotation((90.0 + rng.normal(0, 3.0), 0, 0)),
            (fxc, base_front - f_gap - fy / 2, fz / 2 + _GAP),
        )
        boxes.append(f)
        # the tilted carton's foot on the lower carton's top, its centre between the supports
        dz = bz - fz
        runs = (base_front - f.aabb[4] + 0.03, base_front - f.aabb[1] - 0.05)
        options = []
        for kind in (0, 2):
            long_side = PILE_BOX_TYPES[kind][0][0]
            lo = max(long_side / 2 + 0.05, math.hypot(runs[0], dz))
            hi = min(long_side - 0.1, math.hypot(runs[1], dz))
            if lo < hi:
                options.append((kind, lo, hi))
        if not options:
            raise SimulationError("no carton lies across the two supports")
        kind, lo, hi = options[int(rng.integers(len(options)))]
        run = math.sqrt(rng.uniform(lo, hi) ** 2 - dz**2)
        boxes.append(
            _tilted(
                kind,
                fxc + rng.normal(0, 0.02),
                (base_front, bz),
                (base_front - run, fz),
                rng.normal(0, 3),
            )
        )
    if recipe == "lean" and stacked == 2:
        loose = int(rng.integers(4))
        _, ly, lz = PILE_BOX_TYPES[loose][0]
        boxes.append(
            _make(
                loose,
                _rotation((rng.normal(0, 8.0), 0, 0)),
                (
                    centre + rng.uniform(-0.4, 0.4),
                    back - by / 2 - rng.uniform(0.05, 0.2) - ly / 2,
                    lz / 2 + _GAP,
                ),
            )
        )
    if recipe == "ramp":
        # a carton tilted from the bridge's front top edge down to a floor carton's top
        bridge_box, on = boxes[2], tilt_on
        edge = (bridge_box.aabb[1], bridge_box.aabb[5])
        lo_x = max(on.aabb[0], bridge_box.aabb[0])
        hi_x = min(on.aabb[3], bridge_box.aabb[3])
        dz = edge[1] - bz
        runs = (0.05, edge[0] - on.aabb[1] - 0.04)
        options = []
        for kind in (0, 2):
            long_side = PILE_BOX_TYPES[kind][0][0]
            lo = max(long_side / 2 + 0.05, math.hypot(runs[0], dz))
            hi = min(long_side - 0.1, math.hypot(runs[1], dz))
            if lo < hi:
                options.append((kind, lo, hi))
        if not options or hi_x - lo_x < 0.1:
            raise SimulationError("no carton leans from the bridge onto a floor carton")
        kind, lo, hi = options[int(rng.integers(len(options)))]
        run = math.sqrt(rng.uniform(lo, hi) ** 2 - dz**2)
        boxes.append(
            _tilted(
                kind,
                (lo_x + hi_x) / 2 + rng.normal(0, 0.01),
                edge,
                (edge[0] - run, bz),
                rng.normal(0, 3),
            )
        )
    if recipe in ("lean", "ramp"):
        side = boxes[1] if lean_side > 0 else boxes[0]
        face = side.aabb[3] if lean_side > 0 else side.aabb[0]
        kind = 3  # the smallest carton, on end
        boxes.append(
            _leaning(
                kind,
                face,
                -lean_side,
                side.position[1] + rng.normal(0, 0.03),
                rng.uniform(36.0, 44.0),  # from vertical: stable on its floor corner
                bz,
            )
        )
    for k, b in enumerate(boxes):
        lo, hi = b.aabb[:3], b.aabb[3:]
        if lo[0] < -w / 2 or hi[0] > w / 2 or lo[1] < 0 or hi[1] > length or hi[2] > h:
            raise SimulationError(f"carton {k} of the draw ({recipe}) leaves the container")
    if len(boxes) != 7:
        raise SimulationError(f"the draw made {len(boxes)} cartons, not 7")
    return boxes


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
    from ..scene.support import true_costs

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
    from .scene import simulate_configuration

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
    from .physics import settle
    from .scene import derive_seed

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
