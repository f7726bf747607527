"""Simulated container scenes: random stacks, given configurations, and their files."""

from __future__ import annotations

import math
from collections.abc import Sequence
from importlib import metadata

import numpy as np

from .. import __version__
from .._validation import check_flag, check_random_state, recorded_seed, seed_alias
from ..exceptions import SimulationError
from ..scene.geometry import Box, yaw_quaternion
from ..scene.options import Container, LayoutOptions
from ..scene.simulated import SimulatedScene, derive_seed
from ..scene.simulation_options import make_options
from ._checks import as_boxes
from .labels import label_boxes
from .physics import prepare_boxes, settle_boxes
from .sensor import scan_boxes

_CONFIG_GROUPS = ("container", "physics", "sensor", "ground_truth")


def versions() -> dict:
    """Versions of prsr, pybullet and numpy (recorded in every scene and data set file)."""

    return {
        "prsr": __version__,
        "pybullet": metadata.version("pybullet"),
        "numpy": np.__version__,
    }


def _quat_mul(a, b) -> tuple[float, float, float, float]:
    """Hamilton product a * b of (x, y, z, w) quaternions (b applied first)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


_EXTRA_CANDIDATES = 200
_S = math.sqrt(0.5)
_TIPS = ((_S, 0.0, 0.0, _S), (0.0, _S, 0.0, _S))  # 90 degrees about x, about y


def draw_layout(rng: np.random.Generator, container: Container, layout: LayoutOptions) -> list[Box]:
    """Spawn poses of a random stack against the back wall; no two spawn volumes overlap.

    Each carton is given a type, a face up and a yaw, then dropped at the lowest of
    ``placement_candidates`` random spots: its bounding box goes ``spawn_gap``
    above the highest bounding box already placed under its footprint, and its
    centre must lie over one of the boxes at that height (or the floor).  When none
    of these spots has room below the roof, spots anywhere along the container are
    tried; a carton that fits nowhere, or is wider than the container the way it was
    drawn, is left out (the caller checks the count).
    """
    w, length, h = container.width, container.length, container.height
    margin = 0.005
    n = int(rng.integers(layout.min_boxes, layout.max_boxes + 1))
    placed = np.zeros((0, 6))
    boxes: list[Box] = []
    for _ in range(n):
        size, mass = layout.box_types[int(rng.integers(len(layout.box_types)))]
        q = (0.0, 0.0, 0.0, 1.0)
        if rng.random() < layout.tip_probability:
            q = _TIPS[int(rng.integers(2))]
        yaw = 0.5 * math.pi * int(rng.integers(2)) + rng.normal(0.0, layout.yaw_jitter)
        q = _quat_mul(yaw_quaternion(yaw), q)
        probe = Box(size=size, position=(0.0, 0.0, 0.0), orientation=q, mass=mass)
        half = probe.half_extents_world
        if 2 * (half[0] + margin) > w:
            continue  # wider than the container this way round: left out
        best = None
        # when no spot near the back wall has room below the roof, look further forward
        for c in range(layout.placement_candidates + _EXTRA_CANDIDATES):
            if best is not None and c >= layout.placement_candidates:
                break
            x = rng.uniform(-w / 2 + half[0] + margin, w / 2 - half[0] - margin)
            if c < layout.placement_candidates:
                depth = abs(rng.normal(0.0, layout.depth_scale))
            else:
                depth = rng.uniform(0.0, length)
            y = max(length - half[1] - margin - depth, half[1] + margin)
            under = (
                (placed[:, 0] < x + half[0])
                & (placed[:, 3] > x - half[0])
                & (placed[:, 1] < y + half[1])
                & (placed[:, 4] > y - half[1])
            )
            top = placed[under, 5].max() if under.any() else 0.0
            if top + layout.spawn_gap + 2 * half[2] > h - margin:
                continue
            # the centre must lie over a box whose top is the resting height, else
            # the carton topples and tumbles out of the door
            rests = (
                under
                & (placed[:, 5] > top - 0.01)
                & (placed[:, 0] < x)
                & (placed[:, 3] > x)
                & (placed[:, 1] < y)
                & (placed[:, 4] > y)
            )
            if top > 0.0 and not rests.any():
                continue
            z0 = top + layout.spawn_gap
            if best is None or z0 < best[2]:
                best = (x, y, z0)
        if best is None:
            continue
        box = probe.moved(position=(best[0], best[1], best[2] + half[2]))
        boxes.append(box)
        placed = np.vstack([placed, box.aabb])
    return boxes


def _build_scene(boxes, separation, seed, opts, kind, diagnostics, sensor_rng) -> SimulatedScene:
    gt = label_boxes(boxes, opts)
    points, point_box = scan_boxes(boxes, opts.container, opts.sensor, sensor_rng)
    diagnostics = dict(diagnostics)
    diagnostics.update(
        control_max_displacement=float(gt.control_displacement.max(initial=0.0)),
        control_max_rotation=float(gt.control_rotation.max(initial=0.0)),
        versions=versions(),
    )
    return SimulatedScene(
        boxes=tuple(boxes),
        points=points,
        point_box=point_box,
        support=gt.support,
        displacement=gt.displacement,
        rotation=gt.rotation,
        separation=np.asarray(separation, dtype=np.float64),
        seed=int(seed),
        params=opts.to_dict(),
        kind=kind,
        diagnostics=diagnostics,
    )


@seed_alias
def generate_scene(random_state, **options) -> SimulatedScene:
    """A random stack of cartons in the container, settled, scanned and labelled.

    The layout (:class:`LayoutOptions`) is drawn from ``random_state``, settled under
    gravity (:class:`PhysicsOptions`), labelled by removal tests
    (:class:`GroundTruthOptions`) and scanned from the door (:class:`SensorOptions`).
    A draw that does not settle, loses a carton out of the container or fails the
    control test is redrawn from a seed derived from (``seed``, attempt), up to
    ``max_attempts`` times.  The same seed and options give bit-identical scenes.

    Parameters
    ----------
    random_state : int or numpy.random.Generator
        The scene's seed: a non-negative int, used and recorded as
        :attr:`SimulatedScene.seed`, or a Generator, from which one int is drawn
        (``integers(2**63)``) and used and recorded in the same way.  ``seed=`` is
        a deprecated alias.
    **options
        Fields of :class:`Container`, :class:`LayoutOptions`, :class:`PhysicsOptions`,
        :class:`SensorOptions`, :class:`GroundTruthOptions` as keywords, or whole
        objects as ``container=``, ``layout=``, ``physics=``, ``sensor=``,
        ``ground_truth=``.

    Returns
    -------
    SimulatedScene

    Raises
    ------
    InvalidInputError
        Unknown or invalid option (the message lists the valid ones).
    SimulationError
        No valid scene within ``max_attempts`` draws.

    References
    ----------
    Mojtahedzadeh et al., ICRA 2014, Section V: 200 simulated configurations of 30 to
    40 boxes of two sizes, scanned by a simulated 3D range sensor.

    Examples
    --------
    >>> s = generate_scene(0, min_boxes=3, max_boxes=3, resolution=(40, 30))
    >>> s.n, s.support.shape
    (3, (3, 3))
    """
    seed = recorded_seed(random_state)
    opts = make_options(options, where="generate_scene")
    errors, fits = [], []  # fits: the cartons placed by draws that placed too few
    for attempt in range(opts.layout.max_attempts):
        layout_rng = check_random_state(derive_seed(seed, attempt, 0))
        boxes = draw_layout(layout_rng, opts.container, opts.layout)
        if len(boxes) < opts.layout.min_boxes:
            errors.append(f"attempt {attempt}: only {len(boxes)} boxes fit")
            fits.append(len(boxes))
            continue
        try:
            settled = settle_boxes(boxes, opts)
            # cartons that fell out of the door lie on the ground below the floor:
            # take them away, as the ground truth is about the container's contents
            fell = {int(k) for k in settled.outside if settled.boxes[k].aabb[5] < 0.0}
            stuck = [int(k) for k in settled.outside if int(k) not in fell]
            if stuck:
                raise SimulationError(f"boxes {stuck} ended partly outside the container")
            kept = [b for k, b in enumerate(settled.boxes) if k not in fell]
            if len(kept) < opts.layout.min_boxes:
                raise SimulationError(
                    f"{len(fell)} boxes fell out of the door, leaving {len(kept)} < min_boxes"
                )
            diagnostics = {
                "attempt": attempt,
                "settle_time": settled.simulated_time,
                "fell_out": len(fell),
                "rejected": list(errors),
            }
            return _build_scene(
                kept,
                np.zeros(len(kept)),
                seed,
                opts,
                "random",
                diagnostics,
                check_random_state(derive_seed(seed, attempt, 1)),
            )
        except SimulationError as exc:
            errors.append(f"attempt {attempt}: {exc}")
    hint = (
        f" At most {max(fits)} of the {opts.layout.min_boxes} cartons asked for fit in a draw: "
        "ask for fewer (min_boxes; on the command line --boxes or --min-boxes) or a larger "
        "container."
        if len(fits) == len(errors)
        else " Another seed, or more max_attempts, may find one."
    )
    raise SimulationError(
        f"generate_scene(random_state={seed}) found no valid scene in max_attempts="
        f"{opts.layout.max_attempts} draws: " + "; ".join(errors) + "." + hint
    )


@seed_alias
def simulate_configuration(
    boxes: Sequence[Box], *, random_state=0, settle: bool = True, **options
) -> SimulatedScene:
    """Settle, scan and label a given configuration (e.g. boxes registered from a real scan).

    Parameters
    ----------
    boxes : sequence of Box (or dicts in ``Box.to_dict`` form)
        Boxes inside the container (frame: see :class:`Container`).
    random_state : int or numpy.random.Generator, default 0
        Seed of the sensor noise: an int, recorded as :attr:`SimulatedScene.seed`,
        or a Generator, from which one int is drawn (``integers(2**63)``) and
        recorded.  ``seed=`` is a deprecated alias.
    settle : bool, default True
        Let the boxes settle under gravity first (registered poses float or
        interpenetrate slightly); with False they must already be at rest.
    **options
        Fields of :class:`Container`, :class:`PhysicsOptions`, :class:`SensorOptions`
        and :class:`GroundTruthOptions`; ``separate=True`` pushes interpenetrating
        boxes apart (reported in :attr:`SimulatedScene.separation`) instead of
        refusing them.

    Returns
    -------
    SimulatedScene

    Raises
    ------
    SceneError
        A box outside the container or two boxes overlapping beyond
        ``overlap_tolerance``; the message names the boxes.
    SimulationError
        The boxes do not settle, fall out of the container, or the control test moves.

    Examples
    --------
    >>> from prsr import Box
    >>> tower = [Box((0.4, 0.4, 0.4), (0.0, 2.5, 0.2)), Box((0.4, 0.4, 0.4), (0.0, 2.5, 0.6))]
    >>> simulate_configuration(tower, resolution=(40, 30)).support
    array([[False,  True],
           [False, False]])
    """
    seed = recorded_seed(random_state)
    settle = check_flag(settle, "settle")
    opts = make_options(options, _CONFIG_GROUPS, where="simulate_configuration")
    boxes, separation = prepare_boxes(as_boxes(boxes), opts.container, opts.physics)
    diagnostics = {"attempt": 0, "settle_time": 0.0}
    if settle:
        settled = settle_boxes(boxes, opts)
        if settled.outside.size:
            raise SimulationError(
                f"boxes {settled.outside.tolist()} fell out of the container while settling; "
                "the configuration is not stable inside it."
            )
        boxes = settled.boxes
        diagnostics.update(
            settle_time=settled.simulated_time,
            settle_max_displacement=float(settled.displacement.max()),
            # per box, in input order: how far the given poses were from rest
            settle_displacement=[float(v) for v in settled.displacement],
            settle_rotation=[float(v) for v in settled.rotation],
        )
    return _build_scene(
        boxes, separation, seed, opts, "given", diagnostics, check_random_state(seed)
    )
