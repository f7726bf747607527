"""Boxes detected at earlier steps of an unloading that the cloud still shows in place.

A detector that misses a box in one scan may report it in the next: the scene changed,
and so did the light and the occlusions.  An unloading robot keeps what it detected.
:class:`DetectionMemory` remembers every box detected so far and, at each step, recalls
those that no current detection covers and that the current point cloud still shows
where they were: at least half as many points on their surface (within
``surface_tolerance``) as when they were last detected, and hardly more inside them
(a box that fell or slid leaves its old place empty, or another surface seen through it),
and that do not cut into a box detected now or recalled before them (deeper than the
2 cm overlap tolerance of :func:`prsr.scene.geometry.warn_overlapping`): a box detected
again at another size, or moved by more than a quarter of its extent, while the cloud
still covers its old place, would otherwise come back as a *ghost* beside itself.  The
chosen box is forgotten once it is taken out.

The recalled boxes are context for a decision (support, unseen load, the removal check's
scene), not candidates: the robot grasps what it detects now, at its current pose
(:meth:`prsr.decision.recommended.RecommendedDecisionMaker.decide`'s ``choosable``).

It needs nothing the robot lacks: its own detections, its own choices and the cloud.
"""

from __future__ import annotations

import numpy as np

from ..scene.geometry import OVERLAP_TOLERANCE, Box, obb_penetration
from ..scene.points import box_frame

__all__ = ["DetectionMemory", "surface_counts"]

#: Points within this of a box's faces count as its surface (metres).
SURFACE_TOLERANCE = 0.015


def surface_counts(box: Box, points: np.ndarray, tolerance: float = SURFACE_TOLERANCE):
    """(points within ``tolerance`` of the box's faces, points deeper than 2 ``tolerance``
    inside it).

    >>> b = Box((0.4, 0.4, 0.4), (0.0, 0.0, 0.2))
    >>> surface_counts(b, np.array([[0.0, -0.2, 0.2], [0.0, 0.0, 0.2], [0.0, 0.0, 0.5]]))
    (1, 1)
    """
    if len(points) == 0:
        return 0, 0
    half = 0.5 * np.asarray(box.size)
    q = np.abs(box_frame(points, box))
    grown = np.all(q <= half + tolerance, axis=1)
    inner = np.all(q <= half - tolerance, axis=1)
    deep = np.all(q <= half - 2 * tolerance, axis=1)
    return int(np.sum(grown & ~inner)), int(np.sum(deep))


def _same(a: Box, b: Box) -> bool:
    """Two detections of one box: centres closer than a quarter of the smaller extent."""
    gap = np.linalg.norm(np.subtract(a.position, b.position))
    return bool(gap < 0.25 * min(min(a.size), min(b.size)))


def _cuts_into(box: Box, others) -> bool:
    """Whether ``box`` interpenetrates one of ``others`` deeper than the overlap tolerance:
    the bounding boxes prune the pairs as in :func:`prsr.scene.geometry.overlapping_pairs`
    (exact: the separating-axis depth is at most their overlap on each world axis), then
    :func:`~prsr.scene.geometry.obb_penetration` (0.3 ms a pair).

    >>> a = Box((1, 1, 1), (0, 0, 0.5))
    >>> _cuts_into(a, [Box((1, 1, 1), (0, 0, 1.47))]), _cuts_into(a, [Box((1, 1, 1), (3, 0, 0.5))])
    (True, False)
    """
    if not others:
        return False
    tol, lo, hi = OVERLAP_TOLERANCE, box.aabb[:3], box.aabb[3:]
    aabbs = np.array([o.aabb for o in others])
    near = np.all((lo < aabbs[:, 3:] - tol) & (aabbs[:, :3] < hi - tol), axis=1)
    return any(obb_penetration(box, others[k])[0] > tol for k in np.flatnonzero(near))


class DetectionMemory:
    """What an unloading robot detected so far (see the module's docstring).

    Parameters
    ----------
    surface_tolerance : float, default 0.015
        Points within this of a remembered box's faces count as its surface.
    keep_fraction : float, default 0.5
        A remembered box is recalled while its surface holds at least this share of the
        points it held when last detected (and at least ``min_points``).
    min_points : int, default 15
        Fewest surface points for a recall (the loop's visibility threshold).

    Examples
    --------
    >>> from prsr import Box
    >>> a, b = Box((0.4, 0.4, 0.4), (0, 0, 0.2)), Box((0.4, 0.4, 0.4), (0, 1, 0.2))
    >>> front = np.c_[np.linspace(-0.15, 0.15, 20), np.full(20, -0.2), np.full(20, 0.2)]
    >>> cloud = np.r_[front, front + [0, 1, 0]]  # the front faces of a and b
    >>> memory = DetectionMemory()
    >>> memory.recall([a, b], cloud)  # the first scan: nothing remembered yet
    []
    >>> memory.recall([a], cloud) == [b]  # b missed, still in place
    True
    >>> memory.recall([a], cloud[:20])  # b gone from the cloud
    []
    """

    def __init__(self, surface_tolerance=SURFACE_TOLERANCE, keep_fraction=0.5, min_points=15):
        self.surface_tolerance = float(surface_tolerance)
        self.keep_fraction = float(keep_fraction)
        self.min_points = int(min_points)
        self._boxes: list[tuple[Box, int, int]] = []  # (box, surface, deep when last detected)

    def recall(self, detected, points) -> list[Box]:
        """The remembered boxes to add to ``detected`` for this step's decision; then
        remembers ``detected`` (with their surface points) in their place."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        recalled, kept = [], []
        for box, seen, inside in self._boxes:  # the latest detections first
            others = [*detected, *recalled]
            if any(_same(box, d) for d in detected) or _cuts_into(box, others):
                continue
            surface, deep = surface_counts(box, points, self.surface_tolerance)
            enough = surface >= max(self.min_points, self.keep_fraction * seen)
            if enough and deep <= inside + 0.05 * seen + 2:  # the sensor's noise reaches in
                recalled.append(box)
                kept.append((box, seen, inside))
        fresh = [(d, *surface_counts(d, points, self.surface_tolerance)) for d in detected]
        self._boxes = fresh + kept
        return recalled

    def forget(self, box: Box) -> None:
        """Drop ``box`` (taken out) from the memory."""
        self._boxes = [entry for entry in self._boxes if not _same(entry[0], box)]
