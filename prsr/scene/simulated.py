"""Simulated scenes as data: :class:`SimulatedScene`, its file, and seeds of sub-streams.

Pure numpy (no pybullet): the simulator in :mod:`prsr.sim` makes these scenes; learning,
experiments and a user reading a data set need only this module.
"""

from __future__ import annotations

import io
import json
import numbers
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._files import numpy_load_reason
from ..exceptions import InvalidInputError
from .geometry import Box
from .simulation_options import SimulationOptions, with_labeller

__all__ = [
    "SCENE_FORMAT",
    "SCENE_FORMAT_VERSION",
    "SimulatedScene",
    "derive_seed",
    "write_bytes",
]

SCENE_FORMAT = "prsr.sim.scene"
SCENE_FORMAT_VERSION = 1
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


def derive_seed(seed: int, *keys: int) -> int:
    """A seed for a sub-stream (attempt, scene index, ...) of ``seed``, via numpy's SeedSequence.

    >>> derive_seed(0, 1) == derive_seed(0, 1) != derive_seed(0, 2)
    True
    >>> derive_seed(2.5, 1)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: derive_seed takes integers >= 0 ...; got seed=2.5.
    """
    for name, value in (("seed", seed), *((f"keys[{k}]", v) for k, v in enumerate(keys))):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
            raise InvalidInputError(
                f"derive_seed takes integers >= 0 (a seed, then keys); got {name}={value!r}."
            )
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
        return write_bytes(path, self._npz_bytes())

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
            why = numpy_load_reason(exc, "an .npz archive")
            raise InvalidInputError(f"cannot read scene file {path}: {why}") from None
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


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to a temporary name next to ``path`` and rename it over ``path``."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
    os.replace(tmp, path)
    return path
