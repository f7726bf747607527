"""The recipes of :mod:`prsr.sim.piles`: the poses of a pile of 7 cartons drawn from a seed.

:func:`random_pile` places two cartons on the floor against the back wall with a gap,
a third bridging them, and four more from one recipe (``"lean"``, ``"step"`` or
``"ramp"``; see :mod:`prsr.sim.piles`).  The poses are unsettled: physics, sensor and
labels come in :func:`prsr.sim.piles.pile_scene`.  Kept apart from the acceptance rule
and the candidate stream so that each file reads as one piece.

Frame: as :mod:`prsr.sim` (x across, y from the door to the back wall, z up).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial.transform import Rotation

from .._validation import check_random_state
from ..exceptions import SimulationError
from ..scene.geometry import Box

__all__ = ["PILE_BOX_TYPES", "PILE_CONTAINER", "random_pile"]

#: The four carton sizes (m) and masses (kg) of the paper's pile (as the rebuilt one's).
PILE_BOX_TYPES = (
    ((0.60, 0.40, 0.40), 10.0),
    ((0.40, 0.30, 0.30), 5.0),
    ((0.50, 0.35, 0.25), 6.0),
    ((0.30, 0.25, 0.20), 3.0),
)

#: The mock-up container of the rebuilt pile (width, height, length in m).
PILE_CONTAINER = {"width": 2.0, "height": 1.3, "length": 1.5}


_RECIPES = ("lean", "step", "ramp")
_GAP = 0.004  # spawn clearance above a support, m


def _rotation(euler_zyx_deg):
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


def _spanning_cartons(runs, dz: float) -> list[tuple[int, float, float]]:
    """The long carton kinds (0, 2) that can lie tilted across a horizontal gap of
    ``runs`` = (shortest, longest) run at height difference ``dz``, each with the range
    (lo, hi) of lengths along the carton from its foot to the edge it rests on."""
    options = []
    for kind in (0, 2):
        long_side = PILE_BOX_TYPES[kind][0][0]
        lo = max(long_side / 2 + 0.05, math.hypot(runs[0], dz))
        hi = min(long_side - 0.1, math.hypot(runs[1], dz))
        if lo < hi:
            options.append((kind, lo, hi))
    return options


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
        options = _spanning_cartons(runs, dz)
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
        options = _spanning_cartons(runs, dz)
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
