"""Removal tests on the *detected* boxes only: a physics check for a decision maker.

:class:`DetectedRemovalCheck` rebuilds a scene from what a detector reported (the
detected boxes' estimated poses and sizes, never the true state), removes each
candidate box in turn and counts how many of the other detected boxes move.  It is
the ``removal_check`` of :class:`prsr.decision.recommended.RecommendedDecisionMaker`.

Estimated undetected boxes (*phantoms*, :func:`prsr.scene.phantoms.phantom_boxes`)
may be added to the rebuilt scene; a phantom that moves counts its weight (how many
cartons it stands for).

Two things make a detected-only scene unlike the container it came from, and the
check handles both:

- **Boxes whose support was not detected** fall in the rebuilt scene whatever is
  removed.  A control run (nothing removed) comes first; the boxes that move in it
  are *held*: they stay in the scene as static bodies, so they neither fall nor
  knock their neighbours over, and they are never blamed on a candidate.
- **Pose and size noise** (a noisy detector): with a noise level given, the scene is
  rebuilt ``samples`` times from poses drawn around the detected ones (Gaussian, the
  detector's standard deviations), overlaps pushed apart first, and the movers are
  averaged over the draws.

The check runs the simulator that also makes the ground truth of the simulated
containers (pybullet, the same contact model): on a real stack its value is an
upper bound until checked against real removals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation

from .._validation import check_positive_int, check_random_state
from ..exceptions import InvalidInputError, SceneError
from ..scene.geometry import Box
from ..scene.options import Container, GroundTruthOptions, PhysicsOptions
from . import _world
from ._checks import as_boxes, separate_boxes
from ._pool import Ahead, run_spread, usable_cores
from ._pybullet import pybullet as p

__all__ = ["DetectedRemovalCheck", "default_workers"]

#: Simulated seconds of each run of the check (it stops early once nothing moves).
CHECK_DURATION = 0.5
#: A phantom that moves by this fraction of the movement thresholds in the control run
#: is held (a detected box: by the thresholds themselves).
PHANTOM_HOLD = 0.5
#: Pose draws per check when the detector is noisy.
NOISY_SAMPLES = 3


def _check_level(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidInputError(f"{name} must be a finite number >= 0; got {value!r}.")
    if value < 0:
        raise InvalidInputError(f"{name} must be a finite number >= 0; got {value!r}.")
    return float(value)


@dataclass(frozen=True)
class DetectedRemovalCheck:
    """How many detected boxes move when each candidate is removed, in a rebuilt scene.

    Parameters
    ----------
    container, physics, ground_truth : option objects, optional
        The container, the simulation settings and the movement thresholds
        (``position_threshold`` m, ``rotation_threshold`` degrees) of
        :func:`prsr.sim.removal_test`; defaults of :mod:`prsr.sim`.
    duration : float > 0, default :data:`CHECK_DURATION`
        Simulated seconds of each run (with early stop once nothing moves).
    pos_noise, yaw_noise, size_noise : float >= 0, default 0
        The detector's standard deviations (m, degrees, m).  All zero: one
        rebuilt scene from the detected poses.
    samples : int >= 1, default :data:`NOISY_SAMPLES`
        Pose draws when any noise level is above zero.
    workers : int >= 1, default 1
        Processes that run the candidates' removals (after the control run, which
        they all start from): 1 runs them here one after the other; more hands all
        but every ``workers``-th to as many worker processes (a pool kept for later
        calls).  The numbers are the same either way.  :func:`prsr.policies.recommended`
        uses two where two cores are free.

    Examples
    --------
    A tower of two detected boxes and a box beside it: removing the bottom box of
    the tower moves one box; removing the top one or the lone box moves none.

    >>> from prsr import Box
    >>> boxes = [Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2)), Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.6)),
    ...          Box((0.4, 0.4, 0.4), (0.6, 2.0, 0.2))]
    >>> DetectedRemovalCheck()(boxes, [0, 1, 2]).tolist()
    [1.0, 0.0, 0.0]
    """

    container: Container = field(default_factory=Container)
    physics: PhysicsOptions = field(default_factory=PhysicsOptions)
    ground_truth: GroundTruthOptions = field(default_factory=GroundTruthOptions)
    duration: float = CHECK_DURATION
    pos_noise: float = 0.0
    yaw_noise: float = 0.0
    size_noise: float = 0.0
    samples: int = NOISY_SAMPLES
    workers: int = 1

    def __post_init__(self):
        for name, cls in (
            ("container", Container),
            ("physics", PhysicsOptions),
            ("ground_truth", GroundTruthOptions),
        ):
            if not isinstance(getattr(self, name), cls):
                raise InvalidInputError(
                    f"{name} must be a prsr.sim.{cls.__name__}; got "
                    f"{type(getattr(self, name)).__name__}."
                )
        duration = _check_level("duration", self.duration)
        if duration <= 0:
            raise InvalidInputError(f"duration must be > 0 seconds; got {self.duration!r}.")
        object.__setattr__(self, "duration", duration)
        for name in ("pos_noise", "yaw_noise", "size_noise"):
            object.__setattr__(self, name, _check_level(name, getattr(self, name)))
        object.__setattr__(self, "samples", check_positive_int(self.samples, "samples"))
        try:
            workers = check_positive_int(self.workers, "workers")
        except InvalidInputError as err:
            raise InvalidInputError(
                f"{err} They are the processes of the removal runs: use 1 to run them in "
                "this process."
            ) from None
        object.__setattr__(self, "workers", workers)

    @property
    def is_noisy(self) -> bool:
        """Whether the rebuilt scenes are drawn around the detected poses."""
        return self.pos_noise > 0 or self.yaw_noise > 0 or self.size_noise > 0

    def __call__(
        self, boxes, candidates, *, random_state=None, phantoms=(), phantom_weights=None
    ) -> np.ndarray:
        """Mean number of detected boxes (and phantoms, weighted) moved by removing each candidate.

        Parameters
        ----------
        boxes : sequence of prsr.Box
            The detected boxes (estimated poses and sizes).
        candidates : sequence of int
            Indices into ``boxes`` of the boxes to test.
        random_state : None, int or numpy.random.Generator
            Seed of the pose draws (read only when the check is noisy).
        phantoms : sequence of prsr.Box, default ()
            Estimated undetected boxes (:func:`prsr.scene.phantoms.phantom_boxes`),
            put into the rebuilt scene beside the detected ones (at their given
            poses, also under noise); held like them when they move in the control run.
        phantom_weights : array_like of float, optional
            What a moving phantom counts (:func:`prsr.scene.phantoms.carton_counts`);
            default 1 each.

        Returns
        -------
        ndarray of float, shape (len(candidates),)
            Boxes that move beyond the thresholds when the candidate is removed and
            did not move in the control run (held), averaged over the pose draws;
            a phantom counts its weight.
        """
        return self._checked(*self._scene(boxes, phantoms, phantom_weights), candidates,
                             random_state)  # fmt: skip

    def _checked(self, boxes, ghosts, counts, candidates, random_state) -> np.ndarray:
        """:meth:`__call__` on a scene already checked by :meth:`_scene`."""
        idx = _candidates(candidates, len(boxes))
        if not self.is_noisy:
            return self._movers(boxes + ghosts, idx, counts, len(boxes))
        rng = check_random_state(random_state)
        draws = [
            self._movers(self._drawn(boxes, rng, ghosts), idx, counts, len(boxes))
            for _ in range(int(self.samples))
        ]
        return np.mean(draws, axis=0)

    def start(self, boxes, *, phantoms=(), phantom_weights=None):
        """The check of these boxes, its control run begun at once where it can be.

        The control run (nothing removed) does not depend on the candidates, and
        every candidate's run starts from its end poses.  Noise-free and with
        ``workers`` > 1, it goes to a worker process now, so that the caller can
        work meanwhile (the decision maker samples its posterior); otherwise it runs
        when the candidates come.  The numbers are those of :meth:`__call__` either way.

        Parameters
        ----------
        boxes, phantoms, phantom_weights
            As :meth:`__call__`.

        Returns
        -------
        callable
            ``check(candidates, random_state=None)`` -> the movers of :meth:`__call__`.

        Examples
        --------
        >>> from prsr import Box
        >>> tower = [Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2)), Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.6))]
        >>> DetectedRemovalCheck(workers=2).start(tower)([0, 1]).tolist()
        [1.0, 0.0]
        """
        boxes, ghosts, counts = self._scene(boxes, phantoms, phantom_weights)
        if self.is_noisy or self.workers <= 1:
            return lambda candidates, random_state=None: self._checked(
                boxes, ghosts, counts, candidates, random_state
            )
        scene = boxes + ghosts
        control = Ahead(_control_run, (self, scene, len(boxes)), int(self.workers))

        def check(candidates, random_state=None):  # noise-free: random_state unread
            idx = _candidates(candidates, len(boxes))
            return self._movers(scene, idx, counts, len(boxes), control.result())

        return check

    @staticmethod
    def _scene(boxes, phantoms, phantom_weights):
        """The checked boxes, the phantoms, and what each counts when it moves."""
        boxes = as_boxes(boxes)
        ghosts = as_boxes(phantoms) if len(phantoms) else []
        if phantom_weights is None:
            weights = np.ones(len(ghosts))
        else:
            weights = np.asarray(phantom_weights, dtype=np.float64).reshape(-1)
            if (
                weights.shape != (len(ghosts),)
                or not np.all(np.isfinite(weights))
                or np.any(weights < 0)
            ):
                raise InvalidInputError(
                    f"phantom_weights must be one finite number >= 0 per phantom "
                    f"({len(ghosts)}); got {np.asarray(phantom_weights).tolist()!r}."
                )
        return boxes, ghosts, np.concatenate([np.ones(len(boxes)), weights])

    def _drawn(self, boxes: list[Box], rng: np.random.Generator, ghosts: list[Box]) -> list[Box]:
        out = []
        for b in boxes:
            dpos = rng.normal(0.0, 1.0, 3) * self.pos_noise
            dyaw = math.radians(rng.normal(0.0, 1.0) * self.yaw_noise)
            dsize = rng.normal(0.0, 1.0, 3) * self.size_noise
            turned = Rotation.from_rotvec([0.0, 0.0, dyaw]) * Rotation.from_quat(b.orientation)
            q = turned.as_quat()
            out.append(
                Box(
                    size=np.maximum(np.asarray(b.size) + dsize, 0.01),
                    position=np.asarray(b.position) + dpos,
                    orientation=q / np.linalg.norm(q),
                    mass=b.mass,
                )
            )
        out += ghosts
        try:  # a detector's poses may interpenetrate; pybullet would push them apart violently
            out, _ = separate_boxes(out, self.container, self.physics.max_separation)
        except SceneError:
            pass  # too deep to be pose noise: simulate as given, the control run holds them
        return out

    def _run(self, boxes: list[Box], removed: int | None, held: np.ndarray):
        """One run: (end poses, displacement (m), rotation (degrees)) of every box; the
        end poses only for the control run (``removed`` None), which alone uses them.

        The removed box is left out (its rows are zeros); held boxes are static.
        """
        physics = self.physics
        kept = [k for k in range(len(boxes)) if k != removed]
        with _world.physics_client() as cid:
            walls = _world.add_container(cid, self.container, ground=True)
            ids = _world.add_boxes(cid, [boxes[k] for k in kept], physics)
            _world.configure(cid, physics, walls + ids)
            for k, body in zip(kept, ids, strict=True):
                if held[k]:
                    p.changeDynamics(body, -1, mass=0.0, physicsClientId=cid)
            start_pos, start_quat = _world.read_poses(cid, ids)
            _world.step_for(cid, ids, self.duration, physics, stop_when_settled=True)
            pos, quat = _world.read_poses(cid, ids)
        disp, rot = np.zeros(len(boxes)), np.zeros(len(boxes))
        disp[kept] = np.linalg.norm(pos - start_pos, axis=1)
        rot[kept] = _world.rotation_angles(start_quat, quat)
        if removed is not None:
            return None, disp, rot
        ends = [b.moved(position=x, orientation=q) for b, x, q in zip(boxes, pos, quat)]
        return ends, disp, rot

    def _movers(
        self, boxes: list[Box], candidates: np.ndarray, counts: np.ndarray, n_detected: int,
        control=None,
    ) -> np.ndarray:  # fmt: skip
        """The candidates' movers; ``control``: the control run's result if already run."""
        ends, held = self._control(boxes, n_detected) if control is None else control
        start = [b if h else e for b, e, h in zip(boxes, ends, held, strict=True)]
        return self._counted(start, candidates, counts, held)

    def _control(self, boxes: list[Box], n_detected: int) -> tuple[list[Box], np.ndarray]:
        """The control run (nothing removed): its end poses, and the boxes it holds."""
        gt = self.ground_truth
        # what moves with nothing removed is held (static, at its detected pose); under
        # pose noise a box also settles onto its neighbours by up to the noise, so the
        # hold thresholds widen by three standard deviations
        ends, disp, rot = self._run(boxes, None, np.zeros(len(boxes), dtype=bool))
        held = (disp > gt.position_threshold + 3.0 * self.pos_noise) | (
            rot > gt.rotation_threshold + 3.0 * self.yaw_noise
        )
        # a phantom is a guess that may creep (resting on a corner, say) by less than the
        # thresholds in the control run and on past them in every later run, blamed on
        # every candidate alike: phantoms are held from a fraction of the thresholds
        ghost = np.arange(len(boxes)) >= n_detected
        held |= ghost & (
            (disp > PHANTOM_HOLD * gt.position_threshold)
            | (rot > PHANTOM_HOLD * gt.rotation_threshold)
        )
        return ends, held

    def _counted(self, start: list[Box], candidates, counts, held) -> np.ndarray:
        """What each candidate's removal run from ``start`` moves, ``held`` boxes static
        and never counted, weighted by ``counts``."""
        gt = self.ground_truth
        runs = [(self, start, int(c), held) for c in candidates]
        out = []
        for disp, rot in run_spread(_removal_run, runs, int(self.workers)):
            moved = (disp > gt.position_threshold) | (rot > gt.rotation_threshold)
            out.append(float(counts[moved & ~held].sum()))
        return np.array(out, dtype=np.float64)

    def with_options(self, **changes) -> DetectedRemovalCheck:
        """A copy with some fields changed."""
        return replace(self, **changes)


def default_workers() -> int:
    """Processes for the check's removal runs by default: two where two cores are free."""
    return min(2, usable_cores())


def _candidates(candidates, n: int) -> np.ndarray:
    """The candidates as an index array into ``n`` boxes, or an error."""
    idx = np.asarray(candidates).reshape(-1)
    if idx.size and (not np.issubdtype(idx.dtype, np.integer) or idx.min() < 0 or idx.max() >= n):
        raise InvalidInputError(
            f"candidates must be indices in [0, {n - 1}] for {n} boxes; "
            f"got {np.asarray(candidates).tolist()!r}."
        )
    return idx


def _control_run(task) -> tuple:
    """The control run's end poses and held boxes (here or in a worker)."""
    check, boxes, n_detected = task
    return check._control(boxes, n_detected)


def _removal_run(task) -> tuple:
    """(displacement, rotation) of one candidate's removal run (here or in a worker)."""
    check, start, removed, held = task
    _, disp, rot = check._run(start, removed, held)
    return disp, rot
