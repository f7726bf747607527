"""A simulated range sensor at the container door (ray casting in pybullet)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .._validation import check_random_state, float_array
from ..scene.geometry import Box
from ..scene.options import Container, SensorOptions
from ..scene.simulation_options import make_options
from . import _world
from ._checks import as_boxes
from ._pybullet import pybullet as p

# pybullet's rayTestBatch handles at most this many rays per call reliably
# (a batch of 16384 silently loses one ray).
MAX_RAYS_PER_BATCH = 16383


def camera_frame(sensor: SensorOptions) -> np.ndarray:
    """Rows: the camera's forward, right and up unit vectors in the world frame.

    >>> camera_frame(SensorOptions(camera_pitch=0.0)).round(6) + 0.0  # no -0.0
    array([[0., 1., 0.],
           [1., 0., 0.],
           [0., 0., 1.]])
    """
    yaw, pitch = math.radians(sensor.camera_yaw), math.radians(sensor.camera_pitch)
    forward = np.array(
        [-math.sin(yaw) * math.cos(pitch), math.cos(yaw) * math.cos(pitch), math.sin(pitch)]
    )
    right = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    up = np.cross(right, forward)
    return np.array([forward, right, up])


def ray_directions(sensor: SensorOptions) -> np.ndarray:
    """Unit ray directions (rows * columns, 3) of the pixel centres, row-major from the top."""
    cols, rows = sensor.resolution
    fx = math.tan(math.radians(sensor.fov[0]) / 2)
    fy = math.tan(math.radians(sensor.fov[1]) / 2)
    u = ((np.arange(cols) + 0.5) / cols * 2 - 1) * fx
    v = (1 - (np.arange(rows) + 0.5) / rows * 2) * fy
    uu, vv = np.meshgrid(u, v)
    forward, right, up = camera_frame(sensor)
    d = forward + uu.reshape(-1, 1) * right + vv.reshape(-1, 1) * up
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def kinect_axial_sigma(depth) -> np.ndarray:
    """Axial noise standard deviation (m) of a Kinect at depth ``depth`` (m).

    :math:`\\sigma_z = 0.0012 + 0.0019 (z - 0.4)^2` (Nguyen et al., 2012).

    >>> float(kinect_axial_sigma(0.4))
    0.0012
    """
    z = float_array(depth, "depth must be a number or an array of depths in metres")
    return 0.0012 + 0.0019 * (z - 0.4) ** 2


def kinect_lateral_sigma(depth, incidence, focal_length: float = 585.0) -> np.ndarray:
    """Lateral noise standard deviation (m) of a Kinect (Nguyen et al., 2012).

    :math:`\\sigma_L = (0.8 + 0.035\\,\\theta/(\\pi/2 - \\theta))\\, z / f` with the
    incidence angle :math:`\\theta` (radians, clipped at 80 degrees) and the focal
    length f in pixels.

    >>> round(float(kinect_lateral_sigma(1.0, 0.0)), 6)  # 0.8 px at 1 m
    0.001368
    """
    z = float_array(depth, "depth must be a number or an array of depths in metres")
    theta = float_array(incidence, "incidence must be a number or an array of angles in radians")
    theta = np.clip(theta, 0.0, math.radians(80.0))
    return (0.8 + 0.035 * theta / (math.pi / 2 - theta)) * z / focal_length


def _cast(cid: int, origin: np.ndarray, dirs: np.ndarray, sensor: SensorOptions):
    n = len(dirs)
    start = origin + dirs * sensor.min_range
    end = origin + dirs * sensor.max_range
    body = np.full(n, -1, dtype=np.int64)
    frac = np.ones(n)
    normal = np.zeros((n, 3))
    for a in range(0, n, MAX_RAYS_PER_BATCH):
        b = min(n, a + MAX_RAYS_PER_BATCH)
        hits = p.rayTestBatch(
            np.ascontiguousarray(start[a:b]),
            np.ascontiguousarray(end[a:b]),
            numThreads=sensor.ray_threads,
            physicsClientId=cid,
        )
        if len(hits) != b - a:  # pragma: no cover - guards the batch limit above
            raise RuntimeError(f"rayTestBatch returned {len(hits)} results for {b - a} rays")
        cols = list(zip(*hits, strict=True))
        body[a:b] = cols[0]
        frac[a:b] = cols[2]
        normal[a:b] = cols[4]
    return body, frac, normal


def _exact_entry(origin, dirs, dist, box: Box) -> np.ndarray:
    """Distances along the rays to their exact entry into ``box`` (slab method).

    Bullet's convex ray cast stops within about a millimetre of a box's surface;
    the exact intersection puts noiseless points on the surface.  Rays that miss
    the exact box (grazing hits) keep Bullet's distance.
    """
    rot = box.rotation
    o = (origin - np.asarray(box.position)) @ rot
    d = dirs @ rot
    half = 0.5 * np.asarray(box.size)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / d
        t2 = (half - o) / d
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    ok = (t_near <= t_far) & (t_near > 0) & (np.abs(t_near - dist) < 0.01)
    return np.where(ok, t_near, dist)


def scan(
    boxes: Sequence[Box],
    *,
    random_state=None,
    **options,
) -> tuple[np.ndarray, np.ndarray]:
    """Scan boxes in the container with the simulated range sensor.

    One ray per pixel is cast from the camera (see :class:`SensorOptions`); each
    hit on a box or on the container (floor, walls) gives one point.  With
    ``noise=True`` the Kinect noise model of Nguyen et al. (2012) is applied.

    Parameters
    ----------
    boxes : sequence of Box
        The boxes (held static while scanning).
    random_state : int, numpy Generator or None
        Seed of the sensor noise.
    **options
        Fields of :class:`Container` and :class:`SensorOptions` (or ``container=``,
        ``sensor=`` objects).

    Returns
    -------
    points : ndarray of shape (N, 3)
        Points in the world frame.
    point_box : ndarray of int, shape (N,)
        Index into ``boxes`` of the box each point lies on; -1 for the container.

    References
    ----------
    C. V. Nguyen, S. Izadi, D. Lovell, "Modeling Kinect Sensor Noise for Improved
    3D Reconstruction and Tracking", 3DIMPVT 2012.

    Examples
    --------
    >>> from prsr import Box
    >>> pts, ids = scan([Box((0.6, 0.4, 0.4), (0.0, 2.0, 0.2))], noise=False, resolution=(32, 24))
    >>> sorted(set(ids.tolist()))
    [-1, 0]
    """
    opts = make_options(options, ("container", "sensor"), where="scan")
    boxes = as_boxes(boxes, allow_empty=True)
    return scan_boxes(boxes, opts.container, opts.sensor, check_random_state(random_state))


def scan_boxes(
    boxes: list[Box], container: Container, sensor: SensorOptions, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    origin = np.asarray(sensor.camera_position)
    dirs = ray_directions(sensor)
    with _world.physics_client() as cid:
        walls = _world.add_container(cid, container, ground=False)
        ids = _world.add_boxes(cid, boxes, None)
        body, frac, normal = _cast(cid, origin, dirs, sensor)
    lookup = set(ids) | set(walls)
    hit = (body >= 0) & (frac < 1.0)
    dirs, frac, normal, body = dirs[hit], frac[hit], normal[hit], body[hit]
    dist = sensor.min_range + frac * (sensor.max_range - sensor.min_range)
    # body ids are small consecutive ints: a table maps them to box indices
    table = np.full(max(lookup) + 1, -1, dtype=np.int64)
    table[ids] = np.arange(len(ids))
    point_box = table[body]
    for k, b in enumerate(boxes):
        m = point_box == k
        if m.any():
            dist[m] = _exact_entry(origin, dirs[m], dist[m], b)
    points = origin + dirs * dist[:, None]
    if sensor.noise and len(points):
        forward, right, up = camera_frame(sensor)
        cos_axis = dirs @ forward
        depth = dist * cos_axis
        incidence = np.arccos(np.clip(np.abs(np.sum(dirs * normal, axis=1)), 0.0, 1.0))
        noisy_depth = depth + rng.normal(size=len(depth)) * kinect_axial_sigma(depth)
        points = origin + dirs * (noisy_depth / cos_axis)[:, None]
        lateral = kinect_lateral_sigma(depth, incidence, sensor.noise_focal_length)
        offsets = rng.normal(size=(len(depth), 2)) * lateral[:, None]
        points = points + offsets[:, :1] * right + offsets[:, 1:] * up
    return points, point_box
