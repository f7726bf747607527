"""Cuboid boxes: size, pose and axis-aligned bounding box.

Conventions (shared with :mod:`prsr.sim`): world frame in metres, z up.
``size`` holds the full extents along the box's own axes, ``position`` its
centre and ``orientation`` a unit quaternion in pybullet's (x, y, z, w) order.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from .._validation import is_positive_number
from ..exceptions import InvalidInputError, SceneWarning

_QUAT_TOL = 1e-6

#: No carton in a shipping container is longer than this (metres: the inside of a 40-ft
#: ISO container is 12.03 m long); a longer box is a mark of millimetres or centimetres.
MAX_BOX_EXTENT = 12.1


def _vector(value, name: str, length: int) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(f"Box {name} must be {length} numbers; got {value!r}.") from None
    if arr.shape != (length,):
        raise InvalidInputError(f"Box {name} must be {length} numbers; got {value!r}.")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"Box {name} must be finite; got {value!r}.")
    return tuple(float(v) for v in arr)


def quaternion_matrix(q) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion in (x, y, z, w) order.

    >>> quaternion_matrix((0, 0, 0, 1))
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    x, y, z, w = (float(v) for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation by ``yaw`` radians about +z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


@dataclass(frozen=True)
class Box:
    """An immutable cuboid box.

    Parameters
    ----------
    size : (3,) floats
        Full extents (sx, sy, sz) in metres along the box's own axes; positive.
    position : (3,) floats
        Centre of the box in the world frame.
    orientation : (4,) floats, default (0, 0, 0, 1)
        Unit quaternion (qx, qy, qz, qw), pybullet's order.
    mass : float, default 1.0
        Mass in kg (used by the simulator only).

    Examples
    --------
    >>> b = Box(size=(0.6, 0.4, 0.4), position=(0.0, 1.0, 0.2))
    >>> b.aabb
    array([-0.3,  0.8,  0. ,  0.3,  1.2,  0.4])
    """

    size: tuple[float, float, float]
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    mass: float = 1.0
    _rotation: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        size = _vector(self.size, "size", 3)
        if min(size) <= 0:
            raise InvalidInputError(f"Box size must be positive along every axis; got {size}.")
        position = _vector(self.position, "position", 3)
        q = _vector(self.orientation, "orientation", 4)
        norm = math.sqrt(sum(v * v for v in q))
        if abs(norm - 1.0) > _QUAT_TOL:
            raise InvalidInputError(
                f"Box orientation must be a unit quaternion (x, y, z, w); got {q} with norm "
                f"{norm:.6g}. Normalise it first (q / |q|)."
            )
        if not is_positive_number(self.mass):
            raise InvalidInputError(f"Box mass must be a positive number; got {self.mass!r}.")
        mass = float(self.mass)
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "orientation", q)
        object.__setattr__(self, "mass", mass)
        rot = quaternion_matrix(q)
        rot.setflags(write=False)
        object.__setattr__(self, "_rotation", rot)

    @property
    def rotation(self) -> np.ndarray:
        """Rotation matrix (3, 3): columns are the box axes in the world frame."""
        return self._rotation

    @property
    def corners(self) -> np.ndarray:
        """The eight corners, shape (8, 3), in the world frame."""
        half = 0.5 * np.asarray(self.size)
        signs = np.array(
            [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float
        )
        return np.asarray(self.position) + (signs * half) @ self._rotation.T

    @property
    def half_extents_world(self) -> np.ndarray:
        """Half extents of the axis-aligned bounding box, shape (3,)."""
        return 0.5 * np.abs(self._rotation) @ np.asarray(self.size)

    @property
    def aabb(self) -> np.ndarray:
        """Axis-aligned bounding box [xmin, ymin, zmin, xmax, ymax, zmax] (the paper's Eq. 4)."""
        c = np.asarray(self.position)
        h = self.half_extents_world
        return np.concatenate([c - h, c + h])

    @property
    def volume(self) -> float:
        """Volume in cubic metres."""
        return float(np.prod(self.size))

    def moved(self, position=None, orientation=None) -> Box:
        """A copy with a new pose (size and mass kept)."""
        return Box(
            size=self.size,
            position=self.position if position is None else position,
            orientation=self.orientation if orientation is None else orientation,
            mass=self.mass,
        )

    def to_dict(self) -> dict:
        """Plain-JSON form: ``{"size": [...], "position": [...], "orientation": [...], "mass"}``."""
        return {
            "size": list(self.size),
            "position": list(self.position),
            "orientation": list(self.orientation),
            "mass": self.mass,
        }


def box_list(boxes) -> list:
    """``boxes`` as a list if it is a sequence (of anything: the items are checked where
    they are used), else InvalidInputError."""
    if isinstance(boxes, (str, bytes)) or not isinstance(boxes, Iterable):
        raise InvalidInputError(f"boxes must be a sequence of prsr.Box; got {boxes!r:.60}.")
    return list(boxes)


def box_arrays(boxes) -> tuple[np.ndarray, np.ndarray]:
    """Centroids (n, 3) and axis-aligned bounding boxes (n, 6) of a sequence of boxes."""
    boxes = box_list(boxes)
    if not boxes:
        return np.zeros((0, 3)), np.zeros((0, 6))
    for k, b in enumerate(boxes):
        if not isinstance(b, Box):
            raise InvalidInputError(
                f"boxes[{k}] must be a prsr.Box; got {type(b).__name__}. "
                "Build one with prsr.Box(size=..., position=..., orientation=...)."
            )
    centres = np.array([b.position for b in boxes], dtype=np.float64)
    aabbs = np.array([b.aabb for b in boxes], dtype=np.float64)
    return centres, aabbs


def obb_penetration(a: Box, b: Box) -> tuple[float, np.ndarray]:
    """Penetration depth of two oriented boxes and the unit axis pushing b away from a.

    Separating-axis test over the 15 candidate axes (the three face normals of
    each box and their nine cross products): the depth is the smallest overlap of
    the two projections.  A negative depth means the boxes are apart, by at least
    that gap.  The simulator refuses, and ``prsr decide`` reports, overlaps by
    this depth.

    Parameters
    ----------
    a, b : Box

    Returns
    -------
    depth : float
        Metres; > 0 when the boxes interpenetrate.
    axis : ndarray of shape (3,)
        Unit vector along which moving ``b`` by ``depth`` separates the two.

    Examples
    --------
    Two unit cubes whose centres are 0.9 m apart along x overlap by 0.1 m:

    >>> depth, axis = obb_penetration(Box((1, 1, 1), (0, 0, 0.5)), Box((1, 1, 1), (0.9, 0, 0.5)))
    >>> round(depth, 12), axis.tolist()
    (0.1, [1.0, 0.0, 0.0])
    """
    ra, rb = a.rotation, b.rotation
    ha, hb = 0.5 * np.asarray(a.size), 0.5 * np.asarray(b.size)
    d = np.asarray(b.position) - np.asarray(a.position)
    axes = [ra[:, i] for i in range(3)] + [rb[:, i] for i in range(3)]
    for i in range(3):
        for j in range(3):
            c = np.cross(ra[:, i], rb[:, j])
            norm = np.linalg.norm(c)
            if norm > 1e-6:
                axes.append(c / norm)
    axes = np.array(axes)
    proj_a = np.abs(axes @ ra) @ ha
    proj_b = np.abs(axes @ rb) @ hb
    dist = axes @ d
    overlap = proj_a + proj_b - np.abs(dist)
    k = int(np.argmin(overlap))
    direction = axes[k] if dist[k] >= 0 else -axes[k]
    return float(overlap[k]), direction


def overlapping_pairs(boxes, tol: float = 0.0) -> list[tuple[int, int, float, np.ndarray]]:
    """Pairs of boxes that interpenetrate by more than ``tol`` metres.

    Axis-aligned bounding boxes prune the pairs; the depth is then the exact one of
    :func:`obb_penetration`.

    Parameters
    ----------
    boxes : sequence of Box
    tol : float, default 0
        Pairs whose penetration depth is at most this are left out.

    Returns
    -------
    list of (i, j, depth, axis)
        ``i < j`` index ``boxes``; ``depth`` and ``axis`` as in :func:`obb_penetration`.

    Examples
    --------
    >>> boxes = [Box((1, 1, 1), (0, 0, 0.5)), Box((1, 1, 1), (0, 0, 1.47)),
    ...          Box((1, 1, 1), (3, 0, 0.5))]
    >>> [(i, j, round(d, 12)) for i, j, d, _ in overlapping_pairs(boxes)]
    [(0, 1, 0.03)]
    """
    boxes = list(boxes)
    if len(boxes) < 2:
        return []
    aabbs = np.array([b.aabb for b in boxes])
    lo, hi = aabbs[:, :3], aabbs[:, 3:]
    touching = np.all(
        (lo[:, None, :] < hi[None, :, :] - tol) & (lo[None, :, :] < hi[:, None, :] - tol), axis=2
    )
    out = []
    for i, j in zip(*np.nonzero(np.triu(touching, 1)), strict=True):
        depth, axis = obb_penetration(boxes[i], boxes[j])
        if depth > tol:
            out.append((int(i), int(j), depth, axis))
    return out


#: What :func:`oversized` adds: the way out of a scene in millimetres or centimetres.
METRES_HINT = (
    "Are the sizes and positions in millimetres or centimetres? prsr reads metres "
    "(divide by 1000 or 100; docs/schema.md)."
)


def oversized(boxes, name=None) -> str | None:
    """What is wrong with boxes longer than :data:`MAX_BOX_EXTENT`, or None if none is.

    ``name(k)`` names box k in the text (default ``boxes[k]``).

    >>> oversized([Box((600, 400, 400), (0, 2000, 200))])  # doctest: +NORMALIZE_WHITESPACE
    "boxes[0] is 600 m long (size [600.0, 400.0, 400.0]), longer than any shipping
    container's inside (12.1 m)."
    """
    huge = [k for k, b in enumerate(boxes) if max(b.size) > MAX_BOX_EXTENT]
    if not huge:
        return None
    size = [round(float(v), 4) for v in boxes[huge[0]].size]
    label = name(huge[0]) if name is not None else f"boxes[{huge[0]}]"
    return (
        f"{label} is {max(size):.4g} m long (size {size}"
        + (f"; {len(huge)} boxes are over {MAX_BOX_EXTENT:g} m" if len(huge) > 1 else "")
        + f"), longer than any shipping container's inside ({MAX_BOX_EXTENT:g} m)."
    )


def warn_oversized(boxes) -> None:
    """Warn (:class:`~prsr.exceptions.SceneWarning`) if a box is longer than :data:`MAX_BOX_EXTENT`.

    Such a box is a mark of sizes in millimetres or centimetres: the features, the
    cloud's evidence and the physics all read metres.  Called where the geometry is
    first read (:func:`prsr.support_probabilities`, the recommended maker's
    ``decide``), so that one decision warns once; ``prsr decide`` refuses such a scene
    unless told ``--allow-outside``.
    """
    message = oversized(boxes)
    if message is not None:
        warnings.warn(
            f"{message} {METRES_HINT} The decision's features are out of range.",
            SceneWarning,
            stacklevel=3,  # the caller of the public function that checked
        )


#: Metres two boxes may interpenetrate (separating-axis depth) before a scene is suspect;
#: registered poses overlap by a centimetre or two.
OVERLAP_TOLERANCE = 0.02

#: The makers' ``choose`` warns of an overlap deeper than this share of the smaller box's
#: shortest side: registration errors of 2 cm and 5 degrees (one draw) overlapped cartons by
#: 5.4 cm (the registered pile of ``tests/decision/test_recommended_out_of_range.py``); one box
#: detected twice, or poses from two frames, overlap by far more.
OVERLAP_WARN_SHARE = 0.25


def warn_overlapping(boxes) -> None:
    """Warn (:class:`~prsr.exceptions.SceneWarning`) if two boxes interpenetrate by more
    than :data:`OVERLAP_WARN_SHARE` of the smaller one's shortest side, naming the deepest.

    Rigid cartons cannot: the mark of one box detected twice, or of poses from two
    frames.  Called by the makers' ``choose``, where a user's boxes first arrive, so
    that one decision warns once.  ``prsr decide`` is stricter: it refuses overlaps past
    :data:`OVERLAP_TOLERANCE` unless told ``--allow-overlap``.

    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     twice = [Box((0.4, 0.4, 0.4), (0, 2, 0.2)), Box((0.4, 0.4, 0.4), (0.05, 2, 0.2))]
    ...     warn_overlapping(twice)
    >>> print(caught[0].message)  # doctest: +ELLIPSIS
    boxes[0] and boxes[1] interpenetrate by 35.0 cm, more than a quarter of the smaller...
    """
    pairs = [
        (i, j, depth)
        for i, j, depth, _ in overlapping_pairs(boxes, OVERLAP_TOLERANCE)
        if depth > OVERLAP_WARN_SHARE * min(min(boxes[i].size), min(boxes[j].size))
    ]
    if pairs:
        i, j, depth = max(pairs, key=lambda t: t[2])
        more = f"; {len(pairs)} pairs do" if len(pairs) > 1 else ""
        warnings.warn(
            f"boxes[{i}] and boxes[{j}] interpenetrate by {100 * depth:.1f} cm, more than a "
            f"quarter of the smaller box's shortest side{more}: one box detected twice, or "
            "poses from two frames? The decision goes on; fix the poses (prsr decide refuses "
            f"overlaps past {100 * OVERLAP_TOLERANCE:g} cm unless told --allow-overlap).",
            SceneWarning,
            stacklevel=3,  # the caller of the public function that checked
        )


def check_boxes(boxes) -> list[Box]:
    """The detected boxes as a non-empty list of :class:`Box`, or InvalidInputError.

    >>> len(check_boxes([Box((0.4, 0.4, 0.4), (0, 1, 0.2))]))
    1
    """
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
