"""What the scene says beyond the support probabilities: support that is physically
impossible, and load on a box that no detected box explains (the evidence of
:mod:`prsr.decision.recommended`).

``P[i, j]`` is everywhere the probability that box i supports box j.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..exceptions import InvalidInputError
from ..scene import check_boxes, check_points
from ..scene.points import DEFAULT_BOUNDS, check_bounds, in_any_box, interior_mask

__all__ = ["impossible_support", "unseen_load"]


#: Bottom-over-top tolerance (m) of :func:`impossible_support`: box i counts as lying
#: wholly above box j when i's lowest point is no more than this below j's highest.
ABOVE_TOLERANCE = 0.02
#: Defaults of :func:`unseen_load`.
LOAD_MARGIN = 0.03
LOAD_MIN_POINTS = 15
LOAD_BOX_HEIGHT = 0.4
#: Points this close (m) to the back wall or the ceiling are the container's.
WALL_MARGIN = 0.1
#: A box tilted more than this (degrees, its nearest axis from the vertical) leans.
LEAN_TILT = 5.0


def check_nonnegative(name: str, value, *, integer: bool = False):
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
    tol = check_nonnegative("tol", tol)
    aabbs = np.array([b.aabb for b in boxes])
    out = aabbs[:, None, 2] >= aabbs[None, :, 5] - tol
    np.fill_diagonal(out, False)
    return out


def unseen_load(
    boxes,
    points,
    *,
    margin: float = LOAD_MARGIN,
    min_points: int = LOAD_MIN_POINTS,
    box_height: float = LOAD_BOX_HEIGHT,
    bounds=DEFAULT_BOUNDS,
    sides: float = 0.0,
    below: float = 0.0,
    uphill: float = 0.0,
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

    ``sides`` > 0 (m, an option, 0 by default): one more unseen box for each side face
    (left, right: x) with at least ``min_points`` unexplained points within ``sides``
    outside it, between its bottom and top (``margin`` in from each), over its depth: an
    undetected neighbour touching it, which may fall into the gap.  ``below`` > 0 (m):
    one more for at least ``min_points`` unexplained points within ``below`` under its
    bottom and inside its footprint: an undetected box beneath it, which may move once
    its load is gone (docs/decisions.md, where the undetected boxes that move lie).
    ``uphill`` > 0 (m): for a box tilted more than :data:`LEAN_TILT` degrees, one more
    for at least ``min_points`` unexplained points within ``uphill`` outside the side face
    it leans away from (the face whose outward normal points most against the horizontal
    direction its top is displaced in), over that face: an undetected box of the same
    toppled pile leaning on it, which falls when it is taken out.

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
    sides, below, uphill : float >= 0, default 0 (m)
        Reach of the side, under-box and uphill evidence above; 0 leaves it out.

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
    margin = check_nonnegative("margin", margin)
    min_points = check_nonnegative("min_points", min_points, integer=True)
    box_height = check_nonnegative("box_height", box_height)
    sides = check_nonnegative("sides", sides)
    below = check_nonnegative("below", below)
    uphill = check_nonnegative("uphill", uphill)
    if box_height <= 0:
        raise InvalidInputError(f"box_height must be > 0 metres; got {box_height!r}.")
    lo_hi = check_bounds(bounds)
    load = np.zeros(len(boxes))
    # the sensor's depth noise grows with the square of the distance (about 3 cm at
    # the back wall): the far surfaces get a wider berth than the side walls
    pts = pts[interior_mask(pts, lo_hi, margin, WALL_MARGIN)]
    if not len(pts):
        return load
    free = pts[~in_any_box(pts, boxes, margin)]
    aabbs = np.array([b.aabb for b in boxes])
    xmin, ymin, zmin, xmax, ymax, zmax = (aabbs[:, k, None] for k in range(6))
    x, y, z = free[None, :, 0], free[None, :, 1], free[None, :, 2]
    depth = (y > ymin - margin) & (y < ymax)  # over the box's depth, from the door
    inside = (x > xmin + margin) & (x < xmax - margin) & depth  # its footprint
    above = inside & (z > zmax + margin)
    enough = max(1, min_points)
    # a point is the load of the highest detected box below it: what lies above a
    # stack of detected boxes counts for the top one, and reaches the lower ones
    # through the support model
    carrier = np.argmax(np.where(above, zmax, -np.inf), axis=0)
    carrier[~above.any(axis=0)] = -1
    for j in range(len(boxes)):
        mine = carrier == j
        if int(mine.sum()) >= enough:
            extent = float(free[mine, 2].max() - zmax[j, 0])
            load[j] = max(1.0, math.floor(extent / box_height + 0.5))
    if sides > 0:
        level = (z > zmin + margin) & (z < zmax - margin) & depth
        load += (level & (x < xmin) & (x > xmin - sides)).sum(axis=1) >= enough
        load += (level & (x > xmax) & (x < xmax + sides)).sum(axis=1) >= enough
    if below > 0:
        load += (inside & (z < zmin - margin) & (z > zmin - below)).sum(axis=1) >= enough
    if uphill > 0:
        load += [_leaning_on(b, free, uphill) >= enough for b in boxes]
    return load


def _leaning_on(box, free: np.ndarray, reach: float) -> int:
    """Unexplained points within ``reach`` outside the face a tilted box leans away from."""
    rot = box.rotation
    up = int(np.argmax(np.abs(rot[2])))
    axis = rot[:, up] * np.sign(rot[2, up])
    if math.degrees(math.acos(min(1.0, axis[2]))) <= LEAN_TILT:
        return 0
    lean = np.array([axis[0], axis[1], 0.0])
    faces = [k for k in range(3) if k != up]
    # the outward normal s * rot[:, k] that points most against the lean
    k, s = min(
        ((k, s) for k in faces for s in (1.0, -1.0)), key=lambda ks: ks[1] * rot[:, ks[0]] @ lean
    )
    local = (free - np.asarray(box.position)) @ rot
    half = 0.5 * np.asarray(box.size)
    out = s * local[:, k]
    other = [m for m in range(3) if m != k]
    over = np.all(np.abs(local[:, other]) < half[other], axis=1)
    return int(np.count_nonzero(over & (out > half[k]) & (out < half[k] + reach)))
