"""Point clouds: the one check of an (N, 3) cloud of x, y, z coordinates in metres."""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInputError

__all__ = ["check_points"]


def check_points(points, name: str = "points") -> np.ndarray:
    """Return the point cloud as a float64 (N, 3) array, or raise InvalidInputError.

    An empty input (``[]`` or shape (0, 3)) gives shape (0, 3).

    >>> check_points([[0, 0, 1]]).shape
    (1, 3)
    """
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
            f"{name} must be finite; {name}[{k}] = {arr[k].tolist()} ({int(bad.sum())} bad "
            f"rows in all). Drop them first, e.g. points[np.isfinite(points).all(axis=1)]."
        )
    return arr
