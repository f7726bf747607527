"""Pair features for learning support relations (the paper's Section III.A, Eq. 2-7).

For every ordered pair (X, Y) of detected boxes the feature vector is

.. math::

    F_{X,Y} = [\\,dcc,\\; BB_X - BB_Y,\\; F_{DBAF}(X),\\; F_{DBAF}(Y)\\,] \\in \\mathbb{R}^{19}

with ``dcc`` the distance between the centroids, ``BB`` the axis-aligned bounding
box ``[xmin, ymin, zmin, xmax, ymax, zmax]`` of the (possibly rotated) cuboid and
``F_DBAF`` the distance-based activation function of the scene's point cloud at
six interest points, the centroid moved by +/- ``d`` along each world axis:

.. math::

    f(cp) = \\frac{Z}{N} \\sum_{k=1}^{N} \\exp\\left(-\\frac{\\|cp - p_k\\|^2}{2\\sigma^2}\\right)

Normaliser ``Z``. Eq. 2 prints :math:`Z = (2\\pi\\sigma)^{-3/2}`, not the Gaussian's
:math:`(2\\pi\\sigma^2)^{-3/2}`.  For a fixed ``sigma`` both only rescale the six
DBAF features by one constant, which the classifier's standardisation removes, so
the choice does not change any prediction.  prsr uses the Gaussian's by default
(``normaliser="density"``: ``f`` is then the kernel density estimate of the cloud
at ``cp``, in points per cubic metre divided by N) and offers the printed one as
``normaliser="paper"``.  A saved classifier records which one it was trained with.

An empty cloud (N = 0) is allowed: its DBAF is defined as 0 (the sum is empty),
so the features of a pair then carry only the geometry of the two boxes.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np

from .._validation import float_array
from ..exceptions import InvalidInputError
from ..scene.geometry import Box, box_arrays
from ..scene.points import check_points

#: Accepted values of the ``normaliser`` argument.
NORMALISERS = ("density", "paper")

#: Default feature parameters (the paper's d = 1 m, sigma = 0.5).
DEFAULT_FEATURE_PARAMS = {"d": 1.0, "sigma": 0.5, "normaliser": "density"}

#: Order of the six interest points of a box: centroid +/- d along x, y, z (Fig. 3).
INTEREST_POINTS = ("+x", "-x", "+y", "-y", "+z", "-z")

#: Names of the 19 columns of a pair feature vector F[X, Y] (Eq. 6).
FEATURE_NAMES = (
    "dcc",
    *(f"bb_{c}_{m}" for m in ("min", "max") for c in "xyz"),
    *(f"dbaf_x_{p}" for p in INTEREST_POINTS),
    *(f"dbaf_y_{p}" for p in INTEREST_POINTS),
)

NUM_FEATURES = len(FEATURE_NAMES)

#: Version of the feature definition: what the columns of :data:`FEATURE_NAMES` mean and
#: how they are computed.  Bump it whenever a change alters the features of a pair, so
#: that model files trained on the old ones are refused instead of mispredicting.
FEATURE_SET_VERSION = 1

# Above this many elements the points are processed in chunks (bounded memory).
_CHUNK_ELEMENTS = 1 << 22
# Largest |exponent| of the separable fast path; beyond it float64 exp could overflow.
_MAX_LINEAR_EXPONENT = 600.0


def check_feature_params(d=1.0, sigma=0.5, normaliser="density") -> dict:
    """Validate the DBAF parameters and return them as a plain dict.

    >>> check_feature_params(1, 0.5)
    {'d': 1.0, 'sigma': 0.5, 'normaliser': 'density'}
    """
    for name, value in (("d", d), ("sigma", sigma)):
        if (
            isinstance(value, bool)
            or not isinstance(value, numbers.Real)
            or not math.isfinite(value)
            or value <= 0
        ):
            raise InvalidInputError(
                f"{name} must be a positive finite number (metres); got {value!r}. "
                f"The paper uses d = 1.0 and sigma = 0.5."
            )
    if normaliser not in NORMALISERS:
        raise InvalidInputError(
            f"normaliser must be one of {NORMALISERS}; got {normaliser!r}. 'density' is the "
            "Gaussian's (2 pi sigma^2)^(3/2), 'paper' the (2 pi sigma)^(3/2) printed in Eq. 2."
        )
    return {"d": float(d), "sigma": float(sigma), "normaliser": str(normaliser)}


def _normalising_constant(sigma: float, normaliser: str) -> float:
    if normaliser == "density":
        return (2.0 * math.pi * sigma * sigma) ** -1.5
    return (2.0 * math.pi * sigma) ** -1.5


def _gaussian_sums(sources, points, sigma, weights=None):
    """``sum_k exp(-|s - p_k|^2 / (2 sigma^2)) w_k`` for every source s, points in chunks.

    Without ``weights`` the sum is plain, shape (m,); with (N, c) weights it is (m, c).
    """
    shape = (len(sources),) if weights is None else (len(sources), weights.shape[1])
    sums = np.zeros(shape)
    step = max(1, _CHUNK_ELEMENTS // max(1, len(sources)))
    sq_s = np.einsum("ij,ij->i", sources, sources)
    for k in range(0, len(points), step):
        p = points[k : k + step]
        g = sq_s[:, None] + np.einsum("ij,ij->i", p, p)[None] - 2.0 * (sources @ p.T)
        np.maximum(g, 0.0, out=g)  # rounding can make tiny squared distances negative
        g *= -0.5 / (sigma * sigma)
        np.exp(g, out=g)
        sums += g.sum(axis=1) if weights is None else g @ weights[k : k + step]
    return sums


def _dbaf_direct(centres, points, d, sigma):
    """Sum over points of the Gaussian at each interest point, one exp per pair."""
    offsets = np.zeros((6, 3))
    for a in range(3):
        offsets[2 * a, a] = d
        offsets[2 * a + 1, a] = -d
    cps = (centres[:, None, :] + offsets[None]).reshape(-1, 3)
    return _gaussian_sums(cps, points, sigma).reshape(-1, 6)


def _dbaf_separable(centres, points, d, sigma):
    """Same sums with one exp per (box, point) pair instead of six.

    ``|c + s d e_a - p|^2 = |c - p|^2 + 2 s d (c_a - p_a) + d^2``: the Gaussian at
    an interest point factors into the Gaussian at the centroid times a term that
    splits into a box part and a point part, so the six sums per box are one
    matrix product.  Coordinates are already centred on the cloud.
    """
    inv = 1.0 / (sigma * sigma)
    u = points * (d * inv)  # (N, 3)
    weights = np.exp(np.concatenate([u, -u], axis=1))  # columns +x, +y, +z, -x, -y, -z
    sums = _gaussian_sums(centres, points, sigma, weights)
    v = centres * (d * inv)
    sums *= np.exp(-np.concatenate([v, -v], axis=1) - 0.5 * d * d * inv)
    return sums[:, [0, 3, 1, 4, 2, 5]]


def dbaf(centres, points, *, d=1.0, sigma=0.5, normaliser="density") -> np.ndarray:
    """DBAF feature vectors (Eq. 2-3) of points of interest around given centroids.

    Parameters
    ----------
    centres : array_like of shape (n, 3)
        Centroids of the boxes (world frame, metres).
    points : array_like of shape (N, 3)
        The scene's point cloud; N = 0 is allowed and gives zeros.
    d : float, default 1.0
        Offset of the interest points from the centroid along each world axis.
    sigma : float, default 0.5
        Width of the Gaussian.
    normaliser : {"density", "paper"}, default "density"
        The Gaussian's :math:`(2\\pi\\sigma^2)^{-3/2}` or Eq. 2's printed
        :math:`(2\\pi\\sigma)^{-3/2}` (see the module docstring).

    Returns
    -------
    F : ndarray of shape (n, 6)
        ``F[i]`` = [f(c+d e_x), f(c-d e_x), f(c+d e_y), f(c-d e_y), f(c+d e_z), f(c-d e_z)].

    References
    ----------
    .. [1] R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal,
       "Probabilistic Relational Scene Representation and Decision Making Under
       Incomplete Information for Robotic Manipulation Tasks", ICRA 2014, Eq. 2-3.

    Examples
    --------
    One point at the centroid: every interest point lies d = 1 away from it.

    >>> f = dbaf([[0, 0, 0]], [[0, 0, 0]], d=1.0, sigma=1.0)
    >>> bool(np.allclose(f, np.exp(-0.5) / (2 * np.pi) ** 1.5))
    True
    """
    params = check_feature_params(d, sigma, normaliser)
    d, sigma = params["d"], params["sigma"]
    centres = float_array(centres, "centres must be an (n, 3) array of box centres")
    if centres.size and (centres.ndim > 2 or centres.shape[-1:] != (3,)):
        raise InvalidInputError(
            f"centres must be an (n, 3) array of box centres; got shape {centres.shape}."
        )
    centres = centres.reshape(-1, 3)
    points = check_points(points)
    n, num_points = len(centres), len(points)
    if n == 0 or num_points == 0:
        return np.zeros((n, 6))
    # Centring on the cloud keeps the exponents of the separable path small.
    origin = points.mean(axis=0)
    p = points - origin
    c = centres - origin
    reach = max(np.abs(p).max(), np.abs(c).max()) * d / (sigma * sigma)
    if reach < _MAX_LINEAR_EXPONENT:
        sums = _dbaf_separable(c, p, d, sigma)
    else:
        sums = _dbaf_direct(c, p, d, sigma)
    return sums * (_normalising_constant(sigma, params["normaliser"]) / num_points)


def pair_features(
    boxes: Sequence[Box],
    points,
    *,
    d: float = 1.0,
    sigma: float = 0.5,
    normaliser: str = "density",
) -> np.ndarray:
    """Feature vectors F[X, Y] of all ordered pairs of boxes (Eq. 2-7).

    Parameters
    ----------
    boxes : sequence of prsr.Box, length n
        The detected boxes.
    points : array_like of shape (N, 3)
        The scene's point cloud (world frame, metres); may be empty (DBAF = 0).
    d, sigma, normaliser
        DBAF parameters, see :func:`dbaf`.

    Returns
    -------
    F : ndarray of shape (n, n, 19)
        ``F[i, j]`` is the feature vector of the question "does box i support box
        j": ``[dcc, BB_i - BB_j (6), DBAF(i) (6), DBAF(j) (6)]``, columns named
        by :data:`FEATURE_NAMES`.  Diagonal entries follow the same formula and
        mean nothing; take the off-diagonal pairs with :func:`ordered_pairs`.

    References
    ----------
    .. [1] Mojtahedzadeh et al., ICRA 2014, Section III.A, Eq. 2-7.

    Examples
    --------
    Two unit cubes side by side, no points:

    >>> from prsr import Box
    >>> a = Box(size=(1, 1, 1), position=(0, 0, 0.5))
    >>> b = Box(size=(1, 1, 1), position=(1, 0, 0.5))
    >>> F = pair_features([a, b], [])
    >>> F.shape
    (2, 2, 19)
    >>> F[0, 1, :7].tolist()
    [1.0, -1.0, 0.0, 0.0, -1.0, 0.0, 0.0]
    """
    centres, aabbs = box_arrays(boxes)
    n = len(centres)
    f_dbaf = dbaf(centres, points, d=d, sigma=sigma, normaliser=normaliser)
    F = np.empty((n, n, NUM_FEATURES))
    diff = centres[:, None, :] - centres[None, :, :]
    F[:, :, 0] = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    F[:, :, 1:7] = aabbs[:, None, :] - aabbs[None, :, :]
    F[:, :, 7:13] = f_dbaf[:, None, :]
    F[:, :, 13:19] = f_dbaf[None, :, :]
    return F


def ordered_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of the n (n - 1) ordered pairs i != j, row-major.

    >>> rows, cols = ordered_pairs(3)
    >>> list(zip(rows.tolist(), cols.tolist()))
    [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)]
    """
    rows, cols = np.nonzero(~np.eye(int(n), dtype=bool))
    return rows, cols
