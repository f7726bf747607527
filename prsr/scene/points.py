"""Point clouds: the one check of an (N, 3) cloud of x, y, z coordinates in metres, and
the two masks that find the points no detected box explains (the container's own
surfaces dropped first)."""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInputError

__all__ = [
    "DEFAULT_BOUNDS",
    "box_frame",
    "check_bounds",
    "check_points",
    "in_any_box",
    "interior_mask",
]

#: Interior (xmin, ymin, zmin, xmax, ymax, zmax) of the simulator's default container
#: (:class:`prsr.sim.Container`): its walls and ceiling are in the cloud too.
DEFAULT_BOUNDS = (-1.175, 0.0, 0.0, 1.175, 4.0, 2.39)


def check_points(points, name: str = "points") -> np.ndarray:
    """Return the point cloud as a float64 (N, 3) array, or raise InvalidInputError.

    An empty input (``[]`` or shape (0, 3)) gives shape (0, 3).

    >>> check_points([[0, 0, 1]]).shape
    (1, 3)
    """
    if points is None:
        raise InvalidInputError(
            f"{name} must be an (N, 3) array of x, y, z coordinates in metres; got None. With "
            "no cloud, pass an empty one, np.zeros((0, 3)) (the density features are then 0)."
        )
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(
            f"{name} must be an (N, 3) array of x, y, z coordinates in metres; could not "
            f"convert a {type(points).__name__} to floats."
        ) from None
    if arr.size == 0:
        return np.zeros((0, 3))
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidInputError(
            f"{name} must be an (N, 3) array of x, y, z coordinates in metres; got shape "
            f"{arr.shape}. Reshape a flat array with points.reshape(-1, 3)."
        )
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InvalidInputError(
            f"{name} must be finite; {name}[{k}] = {arr[k].tolist()} ({int(bad.sum())} of "
            f"{len(arr)} rows bad). Drop them first, e.g. points[np.isfinite(points).all(axis=1)]."
        )
    return arr


def check_bounds(bounds) -> np.ndarray:
    """A container interior (xmin, ymin, zmin, xmax, ymax, zmax) as a float64 (6,) array,
    or raise InvalidInputError.

    >>> check_bounds(DEFAULT_BOUNDS)[3]
    np.float64(1.175)
    """
    lo_hi = np.asarray(bounds, dtype=np.float64)
    if lo_hi.shape != (6,) or not np.all(np.isfinite(lo_hi)) or np.any(lo_hi[3:] <= lo_hi[:3]):
        raise InvalidInputError(
            f"bounds must be 6 finite numbers (xmin, ymin, zmin, xmax, ymax, zmax) with each "
            f"max above its min; got {bounds!r}. Pass container.bounds."
        )
    return lo_hi


def interior_mask(
    points: np.ndarray, lo_hi: np.ndarray, margin: float, wall_margin: float, floor_margin=None
) -> np.ndarray:
    """Points off the container's surfaces: more than ``margin`` from the side walls,
    ``wall_margin`` from the back wall and the ceiling and, with ``floor_margin``
    given, that much above the floor (``lo_hi`` from :func:`check_bounds`).

    >>> interior_mask(np.array([[0, 1, 1], [1.17, 1, 1]]), check_bounds(DEFAULT_BOUNDS),
    ...               0.03, 0.1).tolist()
    [True, False]
    """
    inside = (
        (points[:, 0] > lo_hi[0] + margin)
        & (points[:, 0] < lo_hi[3] - margin)
        & (points[:, 1] < lo_hi[4] - wall_margin)
        & (points[:, 2] < lo_hi[5] - wall_margin)
    )
    if floor_margin is not None:
        inside &= points[:, 2] > lo_hi[2] + floor_margin
    return inside


def box_frame(points: np.ndarray, box) -> np.ndarray:
    """``points`` (N, 3) in ``box``'s own frame: its centre at the origin, its edges along
    the axes (so that the box is ``|x| <= box.size / 2``).

    >>> from prsr import Box
    >>> box_frame(np.array([[1.0, 2.0, 0.5]]), Box((0.4, 0.4, 0.4), (1, 2, 0.2))).round(6).tolist()
    [[0.0, 0.0, 0.3]]
    """
    return (points - np.asarray(box.position)) @ box.rotation


def in_any_box(points: np.ndarray, boxes, margin: float) -> np.ndarray:
    """Points inside at least one of ``boxes`` (prsr.Box) grown by ``margin`` on every side.

    >>> from prsr import Box
    >>> in_any_box(np.array([[0, 0, 0.21], [0, 0, 0.3]]), [Box((0.4, 0.4, 0.4), (0, 0, 0))],
    ...            0.02).tolist()
    [True, False]
    """
    out = np.zeros(len(points), dtype=bool)
    for b in boxes:
        out |= np.all(np.abs(box_frame(points, b)) <= 0.5 * np.asarray(b.size) + margin, axis=1)
    return out
