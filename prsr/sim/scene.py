"""Simulated container scenes: random stacks, given configurations, and their files."""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

from .._validation import check_positive_int, check_random_state
from ..exceptions import InvalidInputError, SimulationError
from ..geometry import Box, yaw_quaternion
from ._checks import as_boxes
from ._options import Container, LayoutOptions, SimulationOptions, make_options, with_labeller
from .physics import _ground_truth, _prepare, _settle
from .sensor import _scan

SCENE_FORMAT = "prsr.sim.scene"
SCENE_FORMAT_VERSION = 1
_CONFIG_GROUPS = ("container", "physics", "sensor", "ground_truth")
_SCENE_ARRAYS = (
    "format",
    "format_version",
    "seed",
    "kind",
    "params_json",
    "diagnostics_json",
    "box_size",
    "box_position",
    "box_orientation",
    "box_mass",
    "points",
    "point_box",
    "support",
    "displacement",
    "rotation",
    "separation",
)


def versions() -> dict:
    """Versions of prsr, pybullet and numpy (recorded in every scene and data set file)."""
    from .. import __version__

    return {
        "prsr": __version__,
        "pybullet": metadata.version("pybullet"),
        "numpy": np.__version__,
    }


def derive_seed(seed: int, *keys: int) -> int:
    """A seed for a sub-stream (attempt, scene index, ...) of ``seed``, via numpy's SeedSequence.

    >>> derive_seed(0, 1) == derive_seed(0, 1) != derive_seed(0, 2)
    True
    """
    state = np.random.SeedSequence([int(seed), *(int(k) for k in keys)]).generate_state(2)
    return int(state[0]) << 32 | int(state[1])


@dataclass(frozen=True, eq=False)
class SimulatedScene:
    """A settled container scene, its scan and its ground-truth support relations.

    Attributes
    ----------
    boxes : tuple of Box
        Settled poses, n boxes.
    points : ndarray of shape (N, 3)
        The sensor's point cloud (world frame, metres).
    point_box : ndarray of int, shape (N,)
        Index of the box each point hit; -1 for the container (floor, walls).
    support : ndarray of bool, shape (n, n)
        ``support[i, j]``: box i supports box j, by the rule of :attr:`labeller`.
    displacement, rotation : ndarray of shape (n, n)
        How far (m) box j moved, and turned (degrees), when box i was removed (NaN
        rows: box i was not removal-tested, see :class:`prsr.sim.GroundTruth`).
    separation : ndarray of shape (n,)
        How far (m) ``separate=True`` pushed each given box (zeros otherwise).
    seed : int
        The seed that made the scene (with ``params``, it makes it again).
    params : dict
        Every option, as :meth:`SimulationOptions.to_dict` gives them.
    kind : str
        ``"random"`` (:func:`generate_scene`) or ``"given"`` (:func:`simulate_configuration`).
    diagnostics : dict
        Attempts used, simulated settling time, control-test motion, versions.
    """

    boxes: tuple
    points: np.ndarray
    point_box: np.ndarray
    support: np.ndarray
    displacement: np.ndarray
    rotation: np.ndarray
    separation: np.ndarray
    seed: int
    params: dict
    kind: str = "random"
    diagnostics: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of boxes."""
        return len(self.boxes)

    @property
    def labeller(self) -> str:
        """The rule that labelled ``support`` (``params["ground_truth"]["labeller"]``)."""
        return str(self.params["ground_truth"]["labeller"])

    @property
    def options(self) -> SimulationOptions:
        """The options that made the scene, as objects."""
        return SimulationOptions.from_dict(self.params)

    @property
    def detectable(self) -> np.ndarray:
        """Sorted indices of the boxes with at least ``min_points`` points (the paper's C)."""
        min_points = int(self.params["sensor"]["min_points"])
        counts = np.bincount(self.point_box[self.point_box >= 0], minlength=self.n)
        return np.flatnonzero(counts >= min_points)

    def to_npz(self, path) -> Path:
        """Write the scene to a ``.npz`` file (format in ``docs/simulation.md``); returns the path.

        The file is written to a temporary name and renamed, so a reader never sees a
        half-written file.
        """
        return _write_bytes(path, self._npz_bytes())

    def _npz_bytes(self) -> bytes:
        """The content of the ``.npz`` file (made where the scene was made, e.g. on a
        cluster worker, and written where the caller's files are)."""
        arrays = {
            "format": np.array(SCENE_FORMAT),
            "format_version": np.array(SCENE_FORMAT_VERSION),
            "seed": np.array(self.seed, dtype=np.uint64),
            "kind": np.array(self.kind),
            "params_json": np.array(json.dumps(self.params, sort_keys=True)),
            "diagnostics_json": np.array(json.dumps(self.diagnostics, sort_keys=True)),
            "box_size": np.array([b.size for b in self.boxes]).reshape(-1, 3),
            "box_position": np.array([b.position for b in self.boxes]).reshape(-1, 3),
            "box_orientation": np.array([b.orientation for b in self.boxes]).reshape(-1, 4),
            "box_mass": np.array([b.mass for b in self.boxes]),
            "points": self.points,
            "point_box": self.point_box,
            "support": self.support,
            "displacement": self.displacement,
            "rotation": self.rotation,
            "separation": self.separation,
        }
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        return buffer.getvalue()

    @classmethod
    def from_npz(cls, path) -> SimulatedScene:
        """Read a scene written by :meth:`to_npz`.

        Raises :class:`InvalidInputError` when the file is not a prsr scene file or
        was written by a newer format version.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise InvalidInputError(f"cannot read scene file {path}: {exc}") from None
        if str(arrays.get("format", "")) != SCENE_FORMAT:
            raise InvalidInputError(f"{path} is not a prsr scene file (no format={SCENE_FORMAT}).")
        version = int(arrays["format_version"])
        if version > SCENE_FORMAT_VERSION:
            raise InvalidInputError(
                f"{path} has scene format version {version}; this prsr reads up to "
                f"{SCENE_FORMAT_VERSION}. Upgrade prsr."
            )
        missing = sorted(set(_SCENE_ARRAYS) - set(arrays))
        if missing:
            raise InvalidInputError(f"scene file {path} lacks the array(s) {missing}.")
        boxes = tuple(
            Box(size=s, position=x, orientation=q, mass=m)
            for s, x, q, m in zip(
                arrays["box_size"],
                arrays["box_position"],
                arrays["box_orientation"],
                arrays["box_mass"],
                strict=True,
            )
        )
        return cls(
            boxes=boxes,
            points=arrays["points"],
            point_box=arrays["point_box"],
            support=arrays["support"],
            displacement=arrays["displacement"],
            rotation=arrays["rotation"],
            separation=arrays["separation"],
            seed=int(arrays["seed"]),
            params=with_labeller(json.loads(str(arrays["params_json"]))),
            kind=str(arrays["kind"]),
            diagnostics=json.loads(str(arrays["diagnostics_json"])),
        )


def _write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to a temporary name next to ``path`` and rename it over ``path``."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
    os.replace(tmp, path)
    return path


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
    tried; a carton that fits nowhere is left out (the caller checks the count).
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
    gt = _ground_truth(boxes, opts)
    points, point_box = _scan(boxes, opts.container, opts.sensor, sensor_rng)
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


def generate_scene(seed: int, **options) -> SimulatedScene:
    """A random stack of cartons in the container, settled, scanned and labelled.

    The layout (:class:`LayoutOptions`) is drawn from ``seed``, settled under
    gravity (:class:`PhysicsOptions`), labelled by removal tests
    (:class:`GroundTruthOptions`) and scanned from the door (:class:`SensorOptions`).
    A draw that does not settle, loses a carton out of the container or fails the
    control test is redrawn from a seed derived from (``seed``, attempt), up to
    ``max_attempts`` times.  The same seed and options give bit-identical scenes.

    Parameters
    ----------
    seed : int
        Non-negative seed.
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
    seed = check_positive_int(seed, "seed", minimum=0)
    opts = make_options(options, where="generate_scene")
    errors = []
    for attempt in range(opts.layout.max_attempts):
        layout_rng = check_random_state(derive_seed(seed, attempt, 0))
        boxes = draw_layout(layout_rng, opts.container, opts.layout)
        if len(boxes) < opts.layout.min_boxes:
            errors.append(f"attempt {attempt}: only {len(boxes)} boxes fit")
            continue
        try:
            settled = _settle(boxes, opts)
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
    raise SimulationError(
        f"generate_scene(seed={seed}) found no valid scene in max_attempts="
        f"{opts.layout.max_attempts} draws: " + "; ".join(errors)
    )


def simulate_configuration(
    boxes: Sequence[Box], *, seed: int = 0, settle: bool = True, **options
) -> SimulatedScene:
    """Settle, scan and label a given configuration (e.g. boxes registered from a real scan).

    Parameters
    ----------
    boxes : sequence of Box (or dicts in ``Box.to_dict`` form)
        Boxes inside the container (frame: see :class:`Container`).
    seed : int, default 0
        Seed of the sensor noise.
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
    seed = check_positive_int(seed, "seed", minimum=0)
    if not isinstance(settle, bool):
        raise InvalidInputError(f"settle must be True or False; got {settle!r}.")
    opts = make_options(options, _CONFIG_GROUPS, where="simulate_configuration")
    boxes, separation = _prepare(as_boxes(boxes), opts.container, opts.physics)
    diagnostics = {"attempt": 0, "settle_time": 0.0}
    if settle:
        settled = _settle(boxes, opts)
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
