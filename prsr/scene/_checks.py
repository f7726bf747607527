"""Sanity checks of a user's scene and cloud before deciding: frame, units, overlaps (private).

A scene file gives poses in the container frame of :mod:`prsr.sim` (metres; x
across the container, y from the door, y = 0, inward; z up with the floor top at
z = 0; quaternions (x, y, z, w)).  Nothing in a file says whether it really is in
that frame, so these checks look for the marks a wrong frame or unit leaves:

- a box longer than any shipping container
  (:data:`prsr.scene.geometry.MAX_BOX_EXTENT`; sizes in millimetres or
  centimetres?), below the floor or in front of the door, or (with
  the scene's ``frame``) through a wall or the roof: an error naming the box
  (``allow_outside`` opts out);
- two boxes that interpenetrate by more than :data:`OVERLAP_TOLERANCE`: an error
  naming the pair and the depth (``allow_overlap`` opts out); every overlap
  deeper than :data:`OVERLAP_REPORT` is reported;
- quaternions that look like (w, x, y, z): a warning;
- no box within :data:`FLOATING_HEIGHT` of the floor: a warning;
- a cloud of which fewer than :data:`MIN_NEAR_FRACTION` of the points lie near a
  box or inside the container: a warning (wrong units or frame?);
- no cloud, or an empty one: a warning that the decision rests on geometry only.

Warnings are returned as text, for the report and stderr; errors raise
:class:`~prsr.exceptions.SceneError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._validation import check_flag
from ..exceptions import SceneError
from .geometry import METRES_HINT, OVERLAP_TOLERANCE, overlapping_pairs, oversized
from .points import box_frame

#: Metres a box's bounding box may poke below the floor, in front of the door or
#: (with a ``frame``) through a wall or the roof: registration error.
FRAME_TOLERANCE = 0.05

#: Overlaps deeper than this (metres) are listed in the report; shallower ones are
#: boxes that touch.
OVERLAP_REPORT = 1e-3

#: Warn when the lowest box's bottom is higher than this above the floor (metres).
FLOATING_HEIGHT = 1.0

#: A cloud point is *near* the scene within this distance (m) of a box, or inside
#: the container grown by it.
NEAR_DISTANCE = 0.1

#: Warn when fewer than this fraction of the cloud's points are near the scene.
MIN_NEAR_FRACTION = 0.2

#: Without a ``frame``, the container is taken at least this wide and high (metres; the
#: inside of a 20-ft ISO container, the simulator's default) and as deep as the boxes reach.
DEFAULT_WIDTH, DEFAULT_HEIGHT = 2.35, 2.39

#: The near fraction is estimated on at most this many points (every k-th).
MAX_CHECKED_POINTS = 50_000

_GEOMETRY_ONLY = (
    "the DBAF features see no points (they are 0), so the support probabilities and the "
    "decision rest on the boxes' geometry only (centroid distances and bounding boxes)"
)
NO_CLOUD_WARNING = (
    f"no point cloud given: {_GEOMETRY_ONLY}; pass --points CLOUD for the density features."
)


@dataclass(frozen=True)
class InputCheck:
    """What the checks of a scene and its cloud found, for the ``input`` field of the report.

    Attributes
    ----------
    num_points : int or None
        Points used by the features (after dropping non-finite rows); None when
        no cloud was read (``--probabilities``).
    dropped_points : int
        Rows of the cloud dropped for a NaN or infinite coordinate.
    overlaps : tuple of (id, id, depth)
        Pairs of boxes that interpenetrate by more than :data:`OVERLAP_REPORT`
        metres, deepest first.
    warnings : tuple of str
    """

    num_points: int | None = None
    dropped_points: int = 0
    overlaps: tuple = ()
    warnings: tuple = field(default_factory=tuple)

    def to_dict(self) -> dict:
        """JSON form: ``{"points", "dropped_points", "overlaps", "warnings"}``.

        >>> InputCheck(10, 2, (("A", "B", 0.0123456),), ("w",)).to_dict()["overlaps"]
        [{'boxes': ['A', 'B'], 'depth': 0.012346}]
        """
        return {
            "points": self.num_points,
            "dropped_points": int(self.dropped_points),
            "overlaps": [
                {"boxes": [a, b], "depth": round(float(d), 6)} for a, b, d in self.overlaps
            ],
            "warnings": list(self.warnings),
        }


def _cm(x: float) -> str:
    return f"{100 * x:.1f} cm"


def _name(scene, k: int) -> str:
    return f"box {scene.ids[k]!r} (boxes[{k}])"


def container_bounds(frame) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper interior bounds (x, y, z); inf where the ``frame`` gives no size.

    The floor (z = 0) and the door plane (y = 0) bound every scene.

    >>> lo, hi = container_bounds({"width": 2.0, "height": 2.5})
    >>> lo.tolist(), hi.tolist()
    ([-1.0, 0.0, 0.0], [1.0, inf, 2.5])
    """
    frame = frame or {}
    w = frame.get("width", math.inf)
    lo = np.array([-w / 2, 0.0, 0.0])
    hi = np.array([w / 2, frame.get("length", math.inf), frame.get("height", math.inf)])
    return lo, hi


_LOWER = ("left wall (x = -width/2)", "door plane (y = 0)", "floor (z = 0)")
_UPPER = ("right wall (x = +width/2)", "back wall (y = length)", "roof (z = height)")


def _outside(boxes, frame, tol: float) -> list[tuple[int, float, str]]:
    """(box, excess, face) of boxes poking through a face of the container by more than tol."""
    lo, hi = container_bounds(frame)
    out = []
    for k, b in enumerate(boxes):
        a = b.aabb
        excess = np.concatenate([lo - a[:3], a[3:] - hi])
        f = int(np.argmax(excess))
        if excess[f] > tol:
            out.append((k, float(excess[f]), (_LOWER + _UPPER)[f]))
    return out


#: What a box outside the floor or the door plane may mean (after "are" or "Are").
ANOTHER_FRAME = (
    "the poses in another frame (a camera's, y down)? prsr's frame: x across, y from the "
    "door inward, z up, floor at z = 0, metres (docs/schema.md)."
)


def wxyz_reading(q) -> str:
    """What an orientation that looks like (w, x, y, z) says, and the (x, y, z, w) it means."""
    x, y, z, w = q
    return (
        f"orientation {[round(v, 4) for v in (x, y, z, w)]} read as (x, y, z, w) turns the box "
        "upside down about x; did you give w, x, y, z? prsr expects (x, y, z, w), here "
        f"[{y:.4g}, {z:.4g}, {w:.4g}, {x:.4g}]."
    )


def _looks_wxyz(q) -> bool:
    """True for (x, y, z, w) that turn a box upside down about x, but read as (w, x, y, z)
    are a yaw of less than ~50 degrees with little tilt."""
    x, y, z, _ = q
    return abs(x) > 0.9 and abs(y) < 0.1 and abs(z) < 0.1


def _wxyz_suspects(boxes) -> list[int]:
    """Boxes whose orientation looks like (w, x, y, z), when that is the likely reading.

    A half turn about x (w ~ 0, x ~ 1) is how a (w, x, y, z) identity reads; nobody
    writes an upright box that way, so one such box suffices.  A turn of 130-170
    degrees about x can be a real box leaning on another (pybullet writes those), so
    those count only when they are at least half the boxes.
    """
    weak = [k for k, b in enumerate(boxes) if _looks_wxyz(b.orientation)]
    strong = [k for k in weak if abs(boxes[k].orientation[3]) < 0.1]
    return weak if strong or 2 * len(weak) >= len(boxes) else []


def check_scene(
    scene,
    *,
    allow_outside: bool = False,
    allow_overlap: bool = False,
    overlap_tolerance: float = OVERLAP_TOLERANCE,
    source: str | None = None,
) -> tuple[tuple, list[str]]:
    """Check a scene's boxes for the marks of a wrong frame and for overlaps.

    Parameters
    ----------
    scene : prsr.io.Scene
    allow_outside : bool, default False
        Turn the error for a box outside the container, or longer than any
        container (:data:`prsr.scene.geometry.MAX_BOX_EXTENT`), into a warning.
    allow_overlap : bool, default False
        Turn the error for boxes that interpenetrate by more than
        ``overlap_tolerance`` into a warning.
    overlap_tolerance : float
        Metres.
    source : str, optional
        File name prefixed to error messages.

    Returns
    -------
    overlaps : tuple of (id, id, depth)
        Deepest first; depths over :data:`OVERLAP_REPORT`.
    warnings : list of str

    Raises
    ------
    SceneError
        For the first box longer than any container, the first box outside the
        container, or the deepest overlap past the tolerance; the message names the
        box(es) and the opt-out.

    Examples
    --------
    >>> from prsr.io import Scene
    >>> from prsr.geometry import Box
    >>> s = Scene(ids=("A", "B"), boxes=(Box((1, 1, 1), (0, 1, 0.5)), Box((1, 1, 1), (0, 1, 1.49))))
    >>> overlaps, warnings = check_scene(s)
    >>> [(a, b, round(d, 9)) for a, b, d in overlaps]
    [('A', 'B', 0.01)]
    >>> check_scene(s, overlap_tolerance=0.005)
    Traceback (most recent call last):
    ...
    prsr.exceptions.SceneError: box 'A' (boxes[0]) and box 'B' (boxes[1]) interpenetrate by \
1.0 cm, more than the tolerance of 0.5 cm (separating-axis depth of the oriented boxes). \
Fix the poses, or pass --allow-overlap (allow_overlap=True) to decide anyway.
    """
    allow_outside = check_flag(allow_outside, "allow_outside")
    allow_overlap = check_flag(allow_overlap, "allow_overlap")
    prefix = f"{source}: " if source else ""
    warnings: list[str] = []

    message = oversized(scene.boxes, lambda k: _name(scene, k))
    if message is not None:
        if not allow_outside:
            raise SceneError(
                f"{prefix}{message} {METRES_HINT} Fix the boxes, or pass --allow-outside "
                "(allow_outside=True) to decide anyway."
            )
        warnings.append(f"{message} Allowed by --allow-outside.")

    outside = _outside(scene.boxes, scene.frame, FRAME_TOLERANCE)
    if outside:
        k, excess, face = outside[0]
        b = scene.boxes[k]
        frame_hint = (
            f" Are {ANOTHER_FRAME}"
            if face.startswith(("floor", "door"))
            else " Is the scene's frame right?"
        )
        message = (
            f"{_name(scene, k)} pokes {_cm(excess)} through the container's {face} (position "
            f"{[round(v, 3) for v in b.position]}, tolerance {_cm(FRAME_TOLERANCE)}"
            + (f"; {len(outside)} boxes are outside" if len(outside) > 1 else "")
            + ")."
        )
        if not allow_outside:
            raise SceneError(
                f"{prefix}{message}{frame_hint} Fix the poses, or pass --allow-outside "
                "(allow_outside=True) to decide anyway."
            )
        warnings.append(f"{message} Allowed by --allow-outside.")

    pairs = sorted(overlapping_pairs(scene.boxes, OVERLAP_REPORT), key=lambda t: -t[2])
    overlaps = tuple((scene.ids[i], scene.ids[j], float(d)) for i, j, d, _ in pairs)
    if pairs:
        i, j, depth, _ = pairs[0]
        what = f"{_name(scene, i)} and {_name(scene, j)} interpenetrate by {_cm(depth)}" + (
            f"; {len(pairs)} pairs overlap" if len(pairs) > 1 else ""
        )
        if depth > overlap_tolerance and not allow_overlap:
            raise SceneError(
                f"{prefix}{what}, more than the tolerance of {_cm(overlap_tolerance)} "
                "(separating-axis depth of the oriented boxes). Fix the poses, or pass "
                "--allow-overlap (allow_overlap=True) to decide anyway."
            )
        warnings.append(f"boxes overlap: {what} (the report's input.overlaps lists them).")

    wxyz = _wxyz_suspects(scene.boxes)
    if wxyz:
        k = wxyz[0]
        more = f" and {len(wxyz) - 1} more" if len(wxyz) > 1 else ""
        warnings.append(f"{_name(scene, k)}{more}: {wxyz_reading(scene.boxes[k].orientation)}")

    lowest = min(b.aabb[2] for b in scene.boxes)
    if lowest > FLOATING_HEIGHT:
        warnings.append(
            f"no box is near the floor: the lowest bottom is at z = {lowest:.2f} m. Fine if the "
            "detected boxes all rest on undetected ones; otherwise are the poses in another "
            "frame (a camera's, y down)? prsr's frame has z up and the floor at z = 0."
        )
    return overlaps, warnings


def _near_fraction(scene, points: np.ndarray) -> float:
    """Fraction of the points within NEAR_DISTANCE of a box or inside the grown container."""
    step = max(1, math.ceil(len(points) / MAX_CHECKED_POINTS))
    p = points[::step]
    lo, hi = container_bounds(scene.frame)
    # Sizes the frame leaves open: a 20-ft container's, or the boxes' extent if larger.
    aabbs = np.array([b.aabb for b in scene.boxes])
    default = np.array([DEFAULT_WIDTH / 2, 0.0, DEFAULT_HEIGHT])
    lo = np.where(np.isfinite(lo), lo, np.minimum(aabbs[:, :3].min(axis=0), -default))
    hi = np.where(np.isfinite(hi), hi, np.maximum(aabbs[:, 3:].max(axis=0), default))
    near = np.all((p >= lo - NEAR_DISTANCE) & (p <= hi + NEAR_DISTANCE), axis=1)
    for b in scene.boxes:
        rest = ~near
        if not rest.any():
            break
        gap = np.maximum(np.abs(box_frame(p[rest], b)) - 0.5 * np.asarray(b.size), 0.0)
        near[rest] = np.einsum("ij,ij->i", gap, gap) <= NEAR_DISTANCE**2
    return float(near.mean())


def check_cloud(scene, points: np.ndarray | None, dropped: int = 0) -> list[str]:
    """Warnings about a scene's cloud: none given, empty, or mostly away from the boxes.

    Parameters
    ----------
    scene : prsr.io.Scene
    points : ndarray of shape (N, 3) or None
        None when no cloud was given.
    dropped : int
        Non-finite rows already dropped (for the message of an empty cloud).

    Returns
    -------
    list of str

    Examples
    --------
    >>> from prsr.io import Scene
    >>> from prsr.geometry import Box
    >>> s = Scene(ids=("A",), boxes=(Box((1, 1, 1), (0, 1, 0.5)),))
    >>> check_cloud(s, np.array([[0.0, 0.5, 1.0], [0.2, 1.5, 0.0]]))
    []
    >>> "millimetres" in check_cloud(s, 1000 * np.array([[0.0, 0.5, 1.0], [0.2, 1.5, 0.0]]))[0]
    True
    """
    if points is None:
        return [NO_CLOUD_WARNING]
    if len(points) == 0:
        why = f" ({dropped} were NaN or infinite and were dropped)" if dropped else ""
        return [f"the point cloud has no points{why}: {_GEOMETRY_ONLY}."]
    fraction = _near_fraction(scene, points)
    if fraction >= MIN_NEAR_FRACTION:
        return []
    aabbs = np.array([b.aabb for b in scene.boxes])
    boxes_lo, boxes_hi = aabbs[:, :3].min(axis=0), aabbs[:, 3:].max(axis=0)
    cloud_span = float(np.ptp(points, axis=0).max())
    scale = cloud_span / max(float((boxes_hi - boxes_lo).max()), 1e-9)
    if scale > 30:
        hint = (
            f"the cloud spans {cloud_span:.4g} m, {scale:.0f} times the boxes: is it in "
            "millimetres (divide by 1000)?"
        )
    else:
        offset = np.median(points, axis=0) - 0.5 * (boxes_lo + boxes_hi)
        hint = (
            f"the cloud's median lies {[round(float(v), 2) for v in offset]} m from the boxes' "
            "centre: is it shifted or in another frame?"
        )
    return [
        f"only {100 * fraction:.0f}% of the {len(points)} cloud points lie within "
        f"{_cm(NEAR_DISTANCE)} of a box or inside the container: wrong units or frame? {hint} "
        "The density features of the decision are then meaningless."
    ]
