"""Phantom boxes: estimated undetected boxes, fitted to the cloud points no detected box explains.

A detector that misses boxes leaves their surfaces in the point cloud.  The sensor
sits at the door (y = 0) and looks along +y: it sees the front faces and the tops of
the boxes, never what lies behind a front face.  :func:`phantom_boxes` turns those
unexplained points into axis-aligned boxes that a physics check can put into a scene
rebuilt from the detected boxes (:class:`prsr.sim.detected.DetectedRemovalCheck`):

1. **Unexplained points**: points inside the container's interior (``margin`` from
   the side walls, ``wall_margin`` from the back wall and the ceiling,
   ``floor_margin`` above the floor) that lie in no detected box grown by ``margin``.
2. **Clusters**: connected components of the occupied cells of a voxel grid
   (``voxel`` m cells, 26-neighbourhood, :func:`scipy.ndimage.label`); clusters of
   fewer than ``min_points`` points are noise.
3. **One box per cluster**: the points' bounding box, with the unseen depth filled in
   (``depth="median"``: at least the median depth of the detected boxes behind the
   front face; ``"back"``: up to the back wall, cut at the first detected box) and the
   bottom extended down to what it rests on (the highest detected box or phantom
   top beneath its footprint, else the floor).  Where it would cut into a detected
   box it is trimmed on the side of least overlap.
4. **Split into cartons**: a box wider or taller than the detected boxes' median
   extent is split into a grid of ``round(extent / median)`` cells per axis (x and z),
   and every phantom is shrunk by ``gap`` on each side so that neighbours do not
   touch.  Boxes narrower or lower than ``min_extent`` (a side face seen edge-on)
   are dropped.  With ``depth="back"`` the phantom is not split in depth either: it
   stands for the cartons the front one hides, counted by volume.

Phantoms are guesses: they stand for the surfaces the cloud shows, not for known
boxes.  :func:`carton_counts` says how many cartons each one stands for (its
volume over the detected boxes' median volume, rounded, at least 1), the weight a
removal check gives a phantom that moves.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from scipy import ndimage

from .._validation import check_flag
from ..exceptions import InvalidInputError
from .geometry import Box, check_boxes
from .points import DEFAULT_BOUNDS, check_bounds, check_points, in_any_box, interior_mask

__all__ = ["PHANTOM_DEFAULTS", "carton_counts", "check_phantom_options", "phantom_boxes"]

#: Default options of :func:`phantom_boxes` (metres, points).
PHANTOM_DEFAULTS = {
    "margin": 0.03,
    "wall_margin": 0.1,
    "floor_margin": 0.03,
    "voxel": 0.05,
    "min_points": 15,
    "gap": 0.005,
    "min_extent": 0.1,
    "split": True,
    "depth": "median",
}
#: Extent (x, y, z) and mass of a carton when there is no detected box to learn from.
DEFAULT_CARTON = ((0.6, 0.4, 0.4), 10.0)
#: Overlap (m) below which a phantom and a detected box count as touching, not cutting.
_TOUCH = 1e-3


def check_phantom_options(**options) -> dict:
    """The options of :func:`phantom_boxes`, checked, with the defaults filled in.

    Raises :class:`prsr.InvalidInputError` naming the option for an unknown one or a
    bad value.

    >>> check_phantom_options(voxel=0.04)["voxel"]
    0.04
    """
    unknown = sorted(set(options) - set(PHANTOM_DEFAULTS))
    if unknown:
        raise InvalidInputError(
            f"unknown phantom option(s) {unknown}; the options are {sorted(PHANTOM_DEFAULTS)}."
        )
    out = {**PHANTOM_DEFAULTS, **options}
    for name in ("margin", "wall_margin", "floor_margin", "voxel", "gap", "min_extent"):
        v = out[name]
        ok = isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or v < 0 or (name == "voxel" and v <= 0):
            need = "> 0" if name == "voxel" else ">= 0"
            raise InvalidInputError(
                f"phantom option {name} must be a finite number {need} (metres); got {v!r}."
            )
        out[name] = float(v)
    v = out["min_points"]
    if not isinstance(v, numbers.Integral) or isinstance(v, bool) or v < 1:
        raise InvalidInputError(f"phantom option min_points must be an integer >= 1; got {v!r}.")
    out["min_points"] = int(v)
    if out["depth"] not in ("median", "back"):
        raise InvalidInputError(
            f"phantom option depth must be 'median' or 'back'; got {out['depth']!r}."
        )
    out["split"] = check_flag(out["split"], "phantom option split")
    return out


def _clusters(points: np.ndarray, voxel: float, min_points: int) -> list[np.ndarray]:
    cells = np.floor((points - points.min(axis=0)) / voxel).astype(np.int64)
    grid = np.zeros(tuple(cells.max(axis=0) + 1), dtype=bool)
    grid[tuple(cells.T)] = True
    labels, _ = ndimage.label(grid, structure=np.ones((3, 3, 3), dtype=bool))
    per_point = labels[tuple(cells.T)]
    out = []
    for lab in np.unique(per_point):
        members = points[per_point == lab]
        if len(members) >= min_points:
            out.append(members)
    return out


def _overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-axis overlap (m) of two AABBs [lo(3), hi(3)]; negative where apart."""
    return np.minimum(a[3:], b[3:]) - np.maximum(a[:3], b[:3])


def _trim(aabb: np.ndarray, obstacle: np.ndarray) -> np.ndarray | None:
    """``aabb`` cut back so that it no longer enters ``obstacle`` (None: nothing left)."""
    best, best_volume = None, 0.0
    for axis in range(3):
        for side in (0, 1):  # keep the part below (side 0) or above (side 1) the obstacle
            cut = aabb.copy()
            if side == 0:
                cut[axis + 3] = min(cut[axis + 3], obstacle[axis])
            else:
                cut[axis] = max(cut[axis], obstacle[axis + 3])
            ext = cut[3:] - cut[:3]
            volume = float(np.prod(ext)) if np.all(ext > 0) else 0.0
            if volume > best_volume:
                best, best_volume = cut, volume
    return best


def _support_top(aabb: np.ndarray, others: list[np.ndarray], margin: float) -> float:
    """Height of the highest top beneath ``aabb``'s footprint and below its bottom."""
    top = 0.0
    for o in others:
        under = _overlap(aabb, o)
        if under[0] > margin and under[1] > margin and o[5] <= aabb[2] + margin:
            top = max(top, float(o[5]))
    return top


def _split(aabb: np.ndarray, typical: np.ndarray) -> list[np.ndarray]:
    ext = aabb[3:] - aabb[:3]
    n = [max(1, round(ext[k] / typical[k])) for k in range(3)]
    n[1] = 1  # the depth is a guess already: one phantom deep
    edges = [np.linspace(aabb[k], aabb[k + 3], n[k] + 1) for k in range(3)]
    out = []
    for i in range(n[0]):
        for j in range(n[2]):
            lo = np.array([edges[0][i], edges[1][0], edges[2][j]])
            hi = np.array([edges[0][i + 1], edges[1][1], edges[2][j + 1]])
            out.append(np.concatenate([lo, hi]))
    return out


def phantom_boxes(boxes, points, *, bounds=DEFAULT_BOUNDS, **options) -> list[Box]:
    """Estimated undetected boxes from the cloud points that no detected box explains.

    See the module's docstring for the construction.  Pure geometry: the same
    boxes and points always give the same phantoms.

    Parameters
    ----------
    boxes : sequence of prsr.Box
        The detected boxes (may be empty).
    points : array_like of shape (N, 3)
        The scene's point cloud (container surfaces included).
    bounds : sequence of 6 floats, default :data:`DEFAULT_BOUNDS`
        The container's interior (xmin, ymin, zmin, xmax, ymax, zmax).
    **options
        ``margin``, ``wall_margin``, ``floor_margin``, ``voxel``, ``min_points``,
        ``gap``, ``min_extent``, ``split``, ``depth`` (:data:`PHANTOM_DEFAULTS`).

    Returns
    -------
    list of prsr.Box
        Axis-aligned phantoms, lowest first; their mass is the detected boxes'
        median density times their volume.

    Examples
    --------
    A detected box on the floor with a 0.4 m cube's front face and top seen above it
    (points of a box nobody detected): one phantom, resting on the detected box.

    >>> from prsr import Box
    >>> low = Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2))
    >>> g = np.linspace(-0.18, 0.18, 10)
    >>> face = [(x, 1.8, 0.42 + z + 0.18) for x in g for z in g]
    >>> top = [(x, 1.82 + y + 0.18, 0.8) for x in g for y in g]
    >>> [ph] = phantom_boxes([low], np.array(face + top))
    >>> np.round(ph.aabb, 2).tolist()
    [-0.18, 1.8, 0.4, 0.18, 2.2, 0.8]
    >>> phantom_boxes([low], np.empty((0, 3)))
    []
    """
    boxes = list(check_boxes(boxes)) if len(boxes) else []
    pts = check_points(points)
    opt = check_phantom_options(**options)
    lo_hi = check_bounds(bounds)
    margin = opt["margin"]
    pts = pts[interior_mask(pts, lo_hi, margin, opt["wall_margin"], opt["floor_margin"])]
    if len(pts):
        pts = pts[~in_any_box(pts, boxes, margin)]
    if len(pts) < opt["min_points"]:
        return []
    if boxes:
        aabbs = [np.asarray(b.aabb) for b in boxes]
        typical = np.median([a[3:] - a[:3] for a in aabbs], axis=0)
        density = float(np.median([b.mass / b.volume for b in boxes]))
    else:
        aabbs = []
        typical = np.array(DEFAULT_CARTON[0])
        density = DEFAULT_CARTON[1] / float(np.prod(typical))
    fitted = []
    for members in _clusters(pts, opt["voxel"], opt["min_points"]):
        a = np.concatenate([members.min(axis=0), members.max(axis=0)])
        back = lo_hi[4] if opt["depth"] == "back" else a[1] + typical[1]
        a[4] = min(max(a[4], back), lo_hi[4])
        fitted.append(a)
    fitted.sort(key=lambda a: (a[2], a[0], a[1]))  # lowest first: they rest on each other
    placed: list[np.ndarray] = []
    for a in fitted:
        a[2] = min(a[2], _support_top(a, aabbs + placed, margin))
        for o in aabbs + placed:
            if a is not None and np.all(_overlap(a, o) > _TOUCH):
                a = _trim(a, o)
        if a is None or np.any(a[3:] - a[:3] < 2 * opt["gap"] + _TOUCH):
            continue
        if a[3] - a[0] < opt["min_extent"] or a[5] - a[2] < opt["min_extent"]:
            continue  # a side face seen edge-on, or noise: no carton
        placed.append(a)
    out = []
    for a in placed:
        for cell in _split(a, typical) if opt["split"] else [a]:
            lo, hi = cell[:3] + opt["gap"], cell[3:] - opt["gap"]
            lo[2] = cell[2] + _TOUCH  # resting, not floating: a drop would move it
            size = hi - lo
            if np.any(size <= 0):
                continue
            out.append(
                Box(
                    size=tuple(size),
                    position=tuple(0.5 * (lo + hi)),
                    mass=density * float(np.prod(size)),
                )
            )
    return out


def carton_counts(phantoms, boxes) -> np.ndarray:
    """How many cartons each phantom stands for: its volume over the detected boxes' median.

    The ratio is rounded to the nearest integer, at least 1 (a phantom is an undetected
    carton, or several; the seen part of one is still one), as :func:`prsr.decision.
    evidence.unseen_load` counts unseen boxes.  With no detected box the carton of
    :data:`DEFAULT_CARTON` is the unit.

    >>> from prsr import Box
    >>> carton = Box((0.4, 0.4, 0.4), (0, 2, 0.2))
    >>> carton_counts([Box((0.78, 0.39, 0.4), (0, 2, 0.6)), Box((0.1, 0.4, 0.2), (1, 2, 0.1))],
    ...               [carton]).tolist()
    [2.0, 1.0]
    """
    phantoms = list(check_boxes(phantoms)) if len(phantoms) else []
    boxes = list(check_boxes(boxes)) if len(boxes) else []
    unit = (
        float(np.median([b.volume for b in boxes])) if boxes else float(np.prod(DEFAULT_CARTON[0]))
    )
    return np.array(
        [max(1.0, math.floor(ph.volume / unit + 0.5)) for ph in phantoms], dtype=np.float64
    )
