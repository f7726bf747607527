"""A learned removal risk: how many boxes move when one detected box is taken out.

The support classifier (:mod:`prsr.learning.classifier`) rates pairs of *detected* boxes;
in whole containers most of the boxes a removal knocks over were never detected, or were
pushed by a falling neighbour rather than supported (``docs/decisions.md``).  The removal
risk model learns the number of boxes of the whole container that move when box j is
removed, from what the robot has at that step: the detected boxes, the point cloud, and
what the recommended maker already computed for j (its expected cost :math:`C_j`, its
unseen load :math:`u_j`, the movers :math:`m_j` of the physics check on the detected
boxes).  The labels are removal tests on the true state of simulated containers
(``benchmarks/train_removal_risk.py``).

Per-box features (:data:`RISK_FEATURES`, :func:`removal_features`), all from the
detected boxes and the cloud:

- where the box is: its top below the highest detected top, the number of detected tops
  above its own, its bottom's height, its own height, its tilt from upright, how far
  behind the front-most detected face it lies, its distance to the nearest side wall;
- what touches it: detected boxes resting on its top, detected neighbours beside it
  (within :data:`CONTACT_GAP`) whose centre lies above its own, the largest tilt among
  them;
- what nobody detected: the cloud points above its footprint, behind it and beside it
  that no detected box explains (log counts);
- what the decision maker computed: :math:`C_j`, :math:`u_j`, :math:`m_j` (NaN where
  the check did not test it; the model takes missing values natively).

The model is scikit-learn's :class:`~sklearn.ensemble.HistGradientBoostingRegressor`
with the Poisson loss (a count with a log link), seeded.
"""

from __future__ import annotations

import functools
import importlib.resources
from pathlib import Path

import numpy as np
from sklearn.ensemble import HistGradientBoostingRegressor

from .._files import atomic_target
from ..exceptions import InvalidInputError, ModelFileError
from ..scene import check_boxes, check_points
from ..scene.points import DEFAULT_BOUNDS, check_bounds, in_any_box, interior_mask
from ._skops import sio
from .model_file import read_trusted

__all__ = [
    "RISK_FEATURES",
    "fit_removal_risk",
    "load_default_removal_risk",
    "load_removal_risk",
    "removal_features",
    "save_removal_risk",
]

#: File name of the shipped removal risk inside ``prsr/data``.
DEFAULT_RISK_NAME = "removal_risk.skops"
RISK_FORMAT = "prsr.RemovalRisk"
#: Types a removal risk file may hold beyond those skops trusts by default (the only one
#: a fitted HistGradientBoostingRegressor needs).
RISK_TRUSTED = frozenset({"sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor"})

#: Column names of :func:`removal_features`, in order.
RISK_FEATURES = (
    "top_gap",
    "tops_above",
    "bottom",
    "height",
    "tilt_deg",
    "depth_behind_front",
    "wall_distance",
    "resting_on_top",
    "higher_neighbours",
    "neighbour_tilt_deg",
    "log_points_above",
    "log_points_behind",
    "log_points_beside",
    "expected_cost",
    "unseen_load",
    "check_movers",
)
#: Horizontal gap (m) within which two detected boxes count as touching.
CONTACT_GAP = 0.03
#: Points within this (m) of a detected box are explained by it.
POINT_MARGIN = 0.03
#: Width (m) of the shells behind and beside a box in which unexplained points count.
SHELL = 0.1
#: Points this close (m) to the back wall or the ceiling are the container's.
WALL_MARGIN = 0.1


def _tilt_degrees(boxes) -> np.ndarray:
    # the angle between the vertical and the box's nearest axis
    up = np.array([np.max(np.abs(b.rotation[2, :])) for b in boxes])
    return np.degrees(np.arccos(np.clip(up, -1.0, 1.0)))


def _per_box(values, n: int, name: str) -> np.ndarray:
    if values is None:
        return np.full(n, np.nan)
    out = np.asarray(values, dtype=np.float64)
    if out.shape != (n,):
        raise InvalidInputError(
            f"{name} must hold one number per box ({n}); got shape {out.shape}."
        )
    return out


def removal_features(
    boxes,
    points,
    *,
    bounds=DEFAULT_BOUNDS,
    expected_costs=None,
    unseen=None,
    movers=None,
) -> np.ndarray:
    """The features of :data:`RISK_FEATURES` for every detected box.

    Parameters
    ----------
    boxes : sequence of prsr.Box, length n
        The detected boxes.
    points : array_like of shape (N, 3)
        The scene's point cloud.
    bounds : sequence of 6 floats, default :data:`prsr.scene.points.DEFAULT_BOUNDS`
        The container's interior.
    expected_costs, unseen, movers : array_like of shape (n,), optional
        The recommended maker's :math:`C`, :math:`u` and the check's movers (NaN where
        untested); None: NaN for all.

    Returns
    -------
    ndarray of shape (n, len(RISK_FEATURES))

    Examples
    --------
    A tower of two boxes: the bottom one has one box resting on its top, the top one none.

    >>> from prsr import Box
    >>> tower = [Box((0.4, 0.4, 0.4), (0, 1, 0.2)), Box((0.4, 0.4, 0.4), (0, 1, 0.6))]
    >>> X = removal_features(tower, np.zeros((0, 3)))
    >>> X[:, RISK_FEATURES.index("resting_on_top")].tolist()
    [1.0, 0.0]
    """
    boxes = check_boxes(boxes)
    pts = check_points(points)
    lo_hi = check_bounds(bounds)
    n = len(boxes)
    a = np.array([b.aabb for b in boxes]).reshape(n, 6)
    X = np.zeros((n, len(RISK_FEATURES)))
    tops, bottoms = a[:, 5], a[:, 2]
    X[:, 0] = tops.max() - tops
    X[:, 1] = (tops[None, :] > tops[:, None] + 0.01).sum(axis=1)
    X[:, 2] = bottoms
    X[:, 3] = tops - bottoms
    tilt = _tilt_degrees(boxes)
    X[:, 4] = tilt
    X[:, 5] = a[:, 1] - a[:, 1].min()
    X[:, 6] = np.minimum(a[:, 0] - lo_hi[0], lo_hi[3] - a[:, 3])
    # horizontal gaps between the boxes' footprints (negative: overlapping)
    gx = np.maximum(a[None, :, 0] - a[:, None, 3], a[:, None, 0] - a[None, :, 3])
    gy = np.maximum(a[None, :, 1] - a[:, None, 4], a[:, None, 1] - a[None, :, 4])
    over = (gx < -CONTACT_GAP) & (gy < -CONTACT_GAP)
    resting = over & (np.abs(bottoms[None, :] - tops[:, None]) < 0.05)
    near = (np.maximum(gx, gy) < CONTACT_GAP) & ~over
    centres = 0.5 * (bottoms + tops)
    higher = near & (centres[None, :] > centres[:, None])
    np.fill_diagonal(resting, False)
    np.fill_diagonal(higher, False)
    X[:, 7] = resting.sum(axis=1)
    X[:, 8] = higher.sum(axis=1)
    touching = resting | higher
    X[:, 9] = np.where(touching.any(axis=1), np.where(touching, tilt[None, :], 0.0).max(axis=1), 0)
    pts = pts[interior_mask(pts, lo_hi, POINT_MARGIN, WALL_MARGIN)]
    free = pts[~in_any_box(pts, boxes, POINT_MARGIN)] if len(pts) else pts
    for j in range(n):
        x0, y0, z0, x1, y1, z1 = a[j]
        inx = (free[:, 0] > x0) & (free[:, 0] < x1)
        iny = (free[:, 1] > y0 - POINT_MARGIN) & (free[:, 1] < y1)
        band = (free[:, 2] > z0 + 0.05) & (free[:, 2] < z1 + 0.3)
        above = inx & iny & (free[:, 2] > z1)
        behind = inx & band & (free[:, 1] >= y1) & (free[:, 1] < y1 + SHELL)
        side = iny & band & ~inx & (free[:, 0] > x0 - SHELL) & (free[:, 0] < x1 + SHELL)
        X[j, 10:13] = np.log1p([above.sum(), behind.sum(), side.sum()])
    X[:, 13] = _per_box(expected_costs, n, "expected_costs")
    X[:, 14] = _per_box(unseen, n, "unseen")
    X[:, 15] = _per_box(movers, n, "movers")
    return X


def fit_removal_risk(X, y, *, random_state=0, **params):
    """Fit the removal risk (Poisson gradient boosting) to features and moved counts.

    Returns the fitted :class:`~sklearn.ensemble.HistGradientBoostingRegressor`.

    ``params`` override the defaults (``max_iter=300, learning_rate=0.05,
    max_leaf_nodes=15, min_samples_leaf=40, l2_regularization=1.0``).
    """
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != len(RISK_FEATURES) or len(y) != len(X):
        raise InvalidInputError(
            f"X must be (rows, {len(RISK_FEATURES)}) features of removal_features and y one "
            f"moved count per row; got X {X.shape}, y {y.shape}."
        )
    if np.any(y < 0) or not np.all(np.isfinite(y)):
        raise InvalidInputError("y must hold the non-negative moved counts of removal tests.")
    options = dict(
        loss="poisson",
        max_iter=300,
        learning_rate=0.05,
        max_leaf_nodes=15,
        min_samples_leaf=40,
        l2_regularization=1.0,
        random_state=random_state,
    )
    options.update(params)
    return HistGradientBoostingRegressor(**options).fit(X, y)


def save_removal_risk(model, path, *, metadata: dict | None = None) -> None:
    """Write a fitted removal risk (:func:`fit_removal_risk`) to a skops file, atomically."""
    content = {
        "format": RISK_FORMAT,
        "features": list(RISK_FEATURES),
        "model": model,
        "metadata": dict(metadata or {}),
    }
    with atomic_target(Path(path), suffix=".skops") as tmp:
        sio.dump(content, tmp)


def load_removal_risk(path):
    """Read a removal risk file written by :func:`save_removal_risk`.

    Raises
    ------
    ModelFileError
        The file is not a removal risk file, names types outside :data:`RISK_TRUSTED`
        and those skops trusts, or was written for other features.
    """
    content = read_trusted(
        path,
        RISK_TRUSTED,
        kind="removal risk file",
        writer="prsr.learning.removal_risk.save_removal_risk",
        missing="Fit one with `python benchmarks/train_removal_risk.py fit --out PATH`.",
    )
    if not isinstance(content, dict) or content.get("format") != RISK_FORMAT:
        raise ModelFileError(f"{path!r} is not a prsr removal risk file.")
    if content.get("features") != list(RISK_FEATURES):
        raise ModelFileError(
            f"{path!r} was fitted on other features ({content.get('features')}); refit it "
            "with benchmarks/train_removal_risk.py fit."
        )
    return content["model"]


@functools.lru_cache(maxsize=1)
def load_default_removal_risk():
    """The removal risk shipped with prsr (``prsr/data/removal_risk.skops``)."""
    ref = importlib.resources.files("prsr") / "data" / DEFAULT_RISK_NAME
    with importlib.resources.as_file(ref) as path:
        return load_removal_risk(str(path))
