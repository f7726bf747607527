"""Is a scene like the data the support classifier was trained on? (private)

A classifier learned on simulated containers of a few carton types, scanned by
one sensor, has no reason to be right about cartons of other sizes, piles of
tilted boxes or clouds of another density.  :func:`training_domain` reads what a
model file records about its training data (``metadata_["box_types"]`` and the
simulator settings in ``metadata_["data"]["params"]``, written by ``prsr train``)
and :func:`domain_warnings` names what in a scene lies outside it:

``box_size``
    a box whose sorted extents differ from those of every training box type by
    more than :data:`SIZE_RTOL` (relative) in some extent;
``tilt``
    more than :data:`TILTED_FRACTION` of the boxes (and at least two) tilted more
    than :data:`TILT_DEGREES` from lying flat.  Training scenes do hold tilted
    boxes, leaning on others after settling (up to 52 degrees), but never more
    than a third of a scene's boxes (``benchmarks/measure_domain.py``);
``cloud_density``
    a cloud whose angular point spacing, seen from the training sensor's position,
    is more than :data:`DENSITY_FACTOR` times finer or coarser than the training
    sensor's pixel pitch (:func:`angular_spacing_ratio`; about 10x the points per
    area at 1.6x finer), or a cloud of fewer than :data:`MIN_POINTS` points;
``cloud_duplicates``
    at least :data:`DUPLICATE_FRACTION` of the points repeat another point exactly
    (a sensor that writes its pixels without a return as one fixed point, often
    (0, 0, 0), or a cloud merged with itself); they count as surfaces in the
    density features.  Simulated scans hold no such points;
``cloud_empty``
    no cloud: the features then carry only the box geometry, which the model
    never saw alone;
``unknown_domain``
    the model's metadata do not record its training data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

#: A box matches a training type when every sorted extent is within this fraction.
SIZE_RTOL = 0.10
#: A box tilts when its most vertical axis is further than this from world z (degrees).
TILT_DEGREES = 10.0
#: Warn when more than this fraction of the boxes tilt (training scenes: at most 1/3).
TILTED_FRACTION = 0.5
#: Warn when the angular spacing is this many times finer or coarser than training.
DENSITY_FACTOR = 1.6
#: Fewer points than this are too few to judge a cloud's density.
MIN_POINTS = 10
#: Warn when at least this fraction of the queried points repeats another point exactly.
DUPLICATE_FRACTION = 0.05
# Points whose nearest-neighbour spacing is measured (evenly spread over the cloud).
_QUERY_POINTS = 5000
# Neighbours looked at for the nearest distinct one (a point repeated more often
# than this is left out of the spacing).
_NEIGHBOURS = 8


@dataclass(frozen=True)
class TrainingDomain:
    """What a classifier's training data covered.

    Attributes
    ----------
    box_sizes : tuple of tuple of float
        Sorted full extents (m) of each training box type.
    camera_position : ndarray of shape (3,)
        Position of the training sensor (world frame, m).
    pixel_pitch : float
        Angle between neighbouring rays of the training sensor (radians): the mean
        over the two image axes of field of view / pixels.
    """

    box_sizes: tuple
    camera_position: np.ndarray
    pixel_pitch: float


@dataclass(frozen=True)
class DomainWarning:
    """One way in which a scene lies outside the training data.

    Attributes
    ----------
    kind : str
        ``"box_size"``, ``"tilt"``, ``"cloud_density"``, ``"cloud_duplicates"``,
        ``"cloud_empty"`` or ``"unknown_domain"``.
    boxes : tuple of int
        Indices of the boxes concerned (empty for the cloud).
    message : str
        One line for a person: what was found, what the training data held.
    """

    kind: str
    boxes: tuple
    message: str


def training_domain(metadata) -> TrainingDomain | None:
    """The training domain recorded in a classifier's ``metadata_``, or None.

    Parameters
    ----------
    metadata : dict or None
        A loaded model's ``metadata_`` (:func:`prsr.classifier.load_classifier`):
        ``box_types`` as ``[sx, sy, sz, mass]`` rows and the simulator's settings
        under ``data.params`` (``sensor.camera_position``, ``fov``,
        ``resolution``).

    Returns
    -------
    TrainingDomain or None
        None when the metadata lack the box types or the sensor settings.

    Examples
    --------
    >>> meta = {"box_types": [[0.6, 0.4, 0.4, 10.0]], "data": {"params": {"sensor": {
    ...     "camera_position": [0, -0.3, 1.2], "fov": [57, 43], "resolution": [160, 120]}}}}
    >>> d = training_domain(meta)
    >>> d.box_sizes, round(d.pixel_pitch * 1000, 2)
    (((0.4, 0.4, 0.6),), 6.24)
    """
    if not isinstance(metadata, dict):
        return None
    try:
        types = tuple(tuple(sorted(float(v) for v in row[:3])) for row in metadata["box_types"])
        sensor = metadata["data"]["params"]["sensor"]
        camera = np.asarray(sensor["camera_position"], dtype=np.float64).reshape(3)
        fov = np.radians(np.asarray(sensor["fov"], dtype=np.float64).reshape(2))
        res = np.asarray(sensor["resolution"], dtype=np.float64).reshape(2)
    except (KeyError, TypeError, ValueError, IndexError):
        return None
    if not types or not np.all(res > 0) or not np.all(np.isfinite(camera)):
        return None
    return TrainingDomain(
        box_sizes=types, camera_position=camera, pixel_pitch=float(np.mean(fov / res))
    )


def box_tilts(boxes) -> np.ndarray:
    """Angle (degrees) between each box's most vertical axis and world z; 0 = lying flat.

    >>> from prsr import Box
    >>> from prsr.geometry import yaw_quaternion
    >>> box_tilts([Box((1, 1, 1), (0, 0, 0.5), yaw_quaternion(0.3))]).round(6).tolist()
    [0.0]
    """
    if len(boxes) == 0:
        return np.zeros(0)
    up = np.array([np.abs(np.asarray(b.rotation)[2, :]).max() for b in boxes])
    return np.degrees(np.arccos(np.clip(up, 0.0, 1.0)))


def angular_spacing_ratio(points, domain: TrainingDomain) -> float:
    """Median nearest-neighbour spacing of the cloud, as an angle from the training
    sensor, over the training sensor's pixel pitch.

    About 1 for a cloud scanned like the training data (0.96-1.01 measured on
    simulated training scenes); above 1 for a sparser cloud, below for a denser
    one (the spacing scales with 1 / sqrt(points per area)).  The spacing is to the
    nearest *distinct* point: exact repeats of a point are not spacing.  NaN with
    fewer than 2 distinct points.  Up to 5000 evenly spread points are queried
    against the whole cloud (scipy's cKDTree).
    """
    return _spacing(points, domain)[0]


def _spacing(points, domain: TrainingDomain) -> tuple[float, float, np.ndarray | None]:
    """(:func:`angular_spacing_ratio`, the fraction of the queried points that repeat
    another point exactly, the most repeated of those or None)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) < 2:
        return float("nan"), 0.0, None
    query = pts[:: max(1, len(pts) // _QUERY_POINTS)]
    dist, _ = cKDTree(pts).query(query, k=min(_NEIGHBOURS, len(pts)))
    dist = dist[:, 1:]  # the first neighbour is the point itself (or a repeat of it)
    repeated = dist[:, 0] == 0
    distinct = (dist > 0) & np.isfinite(dist)
    has = distinct.any(axis=1)
    example = None
    if repeated.any():
        values, counts = np.unique(query[repeated], axis=0, return_counts=True)
        example = values[int(np.argmax(counts))]
    if 2 * has.sum() < len(query):  # most points repeated more than _NEIGHBOURS times
        unique = np.unique(pts, axis=0)
        ratio = _spacing(unique, domain)[0] if len(unique) < len(pts) else float("nan")
        return ratio, float(repeated.mean()), example
    nearest = dist[has, distinct[has].argmax(axis=1)]
    rng = np.linalg.norm(query[has] - domain.camera_position, axis=1)
    ok = rng > 0
    ratio = float(np.median(nearest[ok] / rng[ok]) / domain.pixel_pitch) if ok.any() else np.nan
    return ratio, float(repeated.mean()), example


def _names(indices, ids) -> str:
    names = [str(ids[k]) for k in indices]
    return ", ".join(names[:8]) + (f" and {len(names) - 8} more" if len(names) > 8 else "")


def domain_warnings(boxes, points, domain: TrainingDomain | None, ids=None) -> list:
    """What in a scene lies outside the classifier's training data.

    Parameters
    ----------
    boxes : sequence of prsr.Box
        The detected boxes.
    points : array_like of shape (N, 3) or None
        The cloud the features are computed from (None or empty: no cloud).
    domain : TrainingDomain or None
        From :func:`training_domain`; None gives one ``unknown_domain`` warning.
    ids : sequence of str, optional
        Box names used in the messages (default: the indices).

    Returns
    -------
    list of DomainWarning
        Empty when the scene is like the training data.

    Examples
    --------
    >>> from prsr import Box
    >>> d = TrainingDomain(((0.4, 0.4, 0.6),), np.array([0, -0.3, 1.2]), 0.0062)
    >>> [w.kind for w in domain_warnings([Box((0.5, 0.5, 0.5), (0, 2, 0.25))], None, d)]
    ['box_size', 'cloud_empty']
    """
    boxes = list(boxes)
    ids = list(range(len(boxes))) if ids is None else list(ids)
    if domain is None:
        return [
            DomainWarning(
                "unknown_domain",
                (),
                "the classifier's metadata do not record its training box types and sensor; "
                "nothing was checked against its training data",
            )
        ]
    out = []
    types = np.array(domain.box_sizes)
    odd = []
    for k, b in enumerate(boxes):
        size = np.sort(np.asarray(b.size, dtype=np.float64))
        if not np.any(np.all(np.abs(size - types) <= SIZE_RTOL * types, axis=1)):
            odd.append(k)
    if odd:
        out.append(
            DomainWarning(
                "box_size",
                tuple(odd),
                f"{len(odd)} of {len(boxes)} boxes ({_names(odd, ids)}) are unlike the "
                f"training box types {[list(t) for t in domain.box_sizes]} m (no type within "
                f"{SIZE_RTOL:.0%} in every extent): their support probabilities are extrapolated",
            )
        )
    tilts = box_tilts(boxes)
    tilted = np.flatnonzero(tilts > TILT_DEGREES)
    if len(tilted) >= 2 and len(tilted) > TILTED_FRACTION * len(boxes):
        out.append(
            DomainWarning(
                "tilt",
                tuple(int(k) for k in tilted),
                f"{len(tilted)} of {len(boxes)} boxes ({_names(tilted, ids)}) tilt more than "
                f"{TILT_DEGREES:g} degrees from lying flat (up to {tilts.max():.0f}); in the "
                "training scenes at most a third of the boxes did: the support probabilities "
                "are extrapolated",
            )
        )
    pts = np.zeros((0, 3)) if points is None else np.asarray(points, dtype=np.float64)
    pts = pts.reshape(-1, 3)
    if len(pts) == 0:
        out.append(
            DomainWarning(
                "cloud_empty",
                (),
                "no point cloud: the features carry only the box geometry, and the classifier "
                "was trained on scanned clouds",
            )
        )
    elif len(pts) < MIN_POINTS:
        out.append(
            DomainWarning(
                "cloud_density",
                (),
                f"the cloud has only {len(pts)} point{'s' * (len(pts) != 1)}; the training "
                "clouds had thousands "
                "(one per sensor pixel)",
            )
        )
    else:
        ratio, repeated, example = _spacing(pts, domain)
        if repeated >= DUPLICATE_FRACTION:
            out.append(
                DomainWarning(
                    "cloud_duplicates",
                    (),
                    f"{repeated:.0%} of the cloud's points repeat another point exactly (the "
                    f"most often {[round(float(v), 4) for v in example]}): a sensor's pixels "
                    "without a return written as one point? They count as surfaces in the "
                    "density features; drop them (or write them as NaN)",
                )
            )
        if np.isnan(ratio):
            out.append(
                DomainWarning(
                    "cloud_density",
                    (),
                    "the cloud's points coincide: fewer than two distinct points, so its "
                    "density cannot be judged; the training clouds had thousands",
                )
            )
        elif not (1.0 / DENSITY_FACTOR <= ratio <= DENSITY_FACTOR):
            word = "sparser" if ratio > 1 else "denser"
            out.append(
                DomainWarning(
                    "cloud_density",
                    (),
                    f"the cloud is {word} than the training clouds: its points lie "
                    f"{ratio:.2f}x the training sensor's spacing apart, seen from its position "
                    f"{domain.camera_position.tolist()} (accepted {1 / DENSITY_FACTOR:.2f}-"
                    f"{DENSITY_FACTOR:.2f}x; about {ratio**-2:.2g}x the points per area); "
                    "check the units and the frame, or expect extrapolated probabilities",
                )
            )
    return out
