"""Settling boxes under gravity and removal tests (:mod:`prsr.sim.labels` turns them into
the ground truth of support).

Each function runs in its own fresh pybullet world (see :mod:`prsr.sim._world`),
so the tests of one scene are independent of each other and of what ran before.

References
----------
R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal, "Probabilistic
Relational Scene Representation and Decision Making Under Incomplete Information
for Robotic Manipulation Tasks", ICRA 2014, Section III (support relation) and V.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import check_flag
from ..exceptions import InvalidInputError, SimulationError
from ..scene.geometry import Box
from ..scene.options import Container, PhysicsOptions
from ..scene.simulation_options import SimulationOptions, make_options
from . import _world
from ._checks import as_boxes, check_configuration, separate_boxes

_PHYSICS_GROUPS = ("container", "physics")
#: Option groups of the functions that label support (removal tests, ground truth).
GROUND_TRUTH_GROUPS = ("container", "physics", "ground_truth")


@dataclass(frozen=True, eq=False)
class SettleResult:
    """Outcome of :func:`settle`.

    Attributes
    ----------
    boxes : list of Box
        The settled boxes, in input order.
    displacement : ndarray of shape (n,)
        How far (m) each box's centre moved while settling (after any separation).
    rotation : ndarray of shape (n,)
        How far (degrees) each box turned while settling.
    separation : ndarray of shape (n,)
        How far (m) ``separate=True`` pushed each box before settling (zeros otherwise).
    simulated_time : float
        Simulated seconds until the settled test passed.
    outside : ndarray of int
        Indices of boxes that ended outside the container (fell out of the door).
    """

    boxes: list
    displacement: np.ndarray
    rotation: np.ndarray
    separation: np.ndarray
    simulated_time: float
    outside: np.ndarray


@dataclass(frozen=True, eq=False)
class RemovalResult:
    """Outcome of a removal test (:func:`removal_test`, :func:`remove_box`).

    Attributes
    ----------
    removed : tuple of int
        Indices (into the input list) of the removed boxes; empty for a control test.
    kept : ndarray of int
        Indices of the boxes left in the world, in input order.
    boxes : list of Box
        Final poses of the kept boxes.
    displacement, rotation : ndarray of shape (len(kept),)
        How far (m) each kept box's centre moved and how far (degrees) it turned.
    moved : ndarray of bool, shape (len(kept),)
        Displacement or rotation above the ground-truth thresholds.
    simulated_time : float
        Simulated seconds after the removal.
    settled : bool
        Whether the final state passes the settled test (always True for
        :func:`remove_box` unless ``require_settled=False``; checked at the end of
        the fixed duration for :func:`removal_test`).
    """

    removed: tuple
    kept: np.ndarray
    boxes: list
    displacement: np.ndarray
    rotation: np.ndarray
    moved: np.ndarray
    simulated_time: float
    settled: bool


def prepare_boxes(boxes, container: Container, physics: PhysicsOptions):
    boxes = as_boxes(boxes)
    if physics.separate:
        moved_boxes, separation = separate_boxes(boxes, container, physics.max_separation)
        return moved_boxes, separation
    check_configuration(boxes, container, physics.overlap_tolerance)
    return boxes, np.zeros(len(boxes))


def _outside(boxes: list[Box], container: Container, tol: float) -> np.ndarray:
    bounds = np.asarray(container.bounds)
    aabbs = np.array([b.aabb for b in boxes]).reshape(-1, 6)
    out = np.any(aabbs[:, :3] < bounds[:3] - tol, axis=1) | np.any(
        aabbs[:, 3:] > bounds[3:] + tol, axis=1
    )
    return np.flatnonzero(out)


def _posed(boxes: list[Box], pos: np.ndarray, quat: np.ndarray) -> list[Box]:
    return [b.moved(position=x, orientation=q) for b, x, q in zip(boxes, pos, quat, strict=True)]


def settle_boxes(boxes: list[Box], opts: SimulationOptions) -> SettleResult:
    physics = opts.physics
    with _world.physics_client() as cid:
        walls = _world.add_container(cid, opts.container, ground=True)
        ids = _world.add_boxes(cid, boxes, physics)
        _world.configure(cid, physics, walls + ids)
        start_pos, start_quat = _world.read_poses(cid, ids)
        ok, steps = _world.step_until_settled(cid, ids, physics)
        pos, quat = _world.read_poses(cid, ids)
    if not ok:
        raise SimulationError(
            f"the {len(boxes)} boxes did not settle within max_settle_time="
            f"{physics.max_settle_time} s (settled test: speeds below linear_tol="
            f"{physics.linear_tol} m/s and angular_tol={physics.angular_tol} rad/s for "
            f"{physics.settle_steps} steps). Raise max_settle_time or check the configuration."
        )
    settled = _posed(boxes, pos, quat)
    return SettleResult(
        boxes=settled,
        displacement=np.linalg.norm(pos - start_pos, axis=1),
        rotation=_world.rotation_angles(start_quat, quat),
        separation=np.zeros(len(boxes)),
        simulated_time=steps * physics.time_step,
        outside=_outside(settled, opts.container, physics.overlap_tolerance),
    )


def settle(boxes: Sequence[Box], **options) -> SettleResult:
    """Let boxes come to rest under gravity in the container.

    Parameters
    ----------
    boxes : sequence of Box
        Boxes inside the container (see :class:`prsr.sim.Container` for the frame).
        They must not interpenetrate each other or the walls by more than
        ``overlap_tolerance``, unless ``separate=True``.
    **options
        Fields of :class:`Container` and :class:`PhysicsOptions` (or ``container=``,
        ``physics=`` objects).

    Returns
    -------
    SettleResult

    Raises
    ------
    SceneError
        Bad configuration (the message names the box and the problem).
    SimulationError
        The boxes did not pass the settled test within ``max_settle_time``.

    Examples
    --------
    >>> from prsr import Box
    >>> r = settle([Box(size=(0.4, 0.4, 0.4), position=(0.0, 2.0, 0.25))])
    >>> round(r.boxes[0].position[2], 2)  # dropped 5 cm onto the floor
    0.2
    """
    opts = make_options(options, _PHYSICS_GROUPS, where="settle")
    boxes, separation = prepare_boxes(boxes, opts.container, opts.physics)
    result = settle_boxes(boxes, opts)
    return SettleResult(
        boxes=result.boxes,
        displacement=result.displacement,
        rotation=result.rotation,
        separation=separation,
        simulated_time=result.simulated_time,
        outside=result.outside,
    )


def run_removal(
    boxes: list[Box],
    removed: tuple,
    opts: SimulationOptions,
    *,
    until_settled: bool,
    early_stop: bool | None = None,
    require_settled: bool = True,
) -> RemovalResult:
    physics, gt = opts.physics, opts.ground_truth
    kept = np.array([k for k in range(len(boxes)) if k not in removed], dtype=np.int64)
    kept_boxes = [boxes[k] for k in kept]
    with _world.physics_client() as cid:
        walls = _world.add_container(cid, opts.container, ground=True)
        ids = _world.add_boxes(cid, kept_boxes, physics)
        _world.configure(cid, physics, walls + ids)
        start_pos, start_quat = _world.read_poses(cid, ids)
        if until_settled:
            ok, steps = _world.step_until_settled(cid, ids, physics)
            if not ok and require_settled:
                raise SimulationError(
                    f"after removing boxes {list(removed)} the rest did not settle within "
                    f"max_settle_time={physics.max_settle_time} s."
                )
        else:
            steps, ok = _world.step_for(
                cid,
                ids,
                gt.duration,
                physics,
                stop_when_settled=gt.early_stop if early_stop is None else early_stop,
            )
        pos, quat = _world.read_poses(cid, ids)
    disp = np.linalg.norm(pos - start_pos, axis=1)
    rot = _world.rotation_angles(start_quat, quat)
    return RemovalResult(
        removed=removed,
        kept=kept,
        boxes=_posed(kept_boxes, pos, quat),
        displacement=disp,
        rotation=rot,
        moved=(disp > gt.position_threshold) | (rot > gt.rotation_threshold),
        simulated_time=steps * physics.time_step,
        settled=bool(ok),
    )


def _removed_indices(remove, n: int) -> tuple:
    if remove is None:
        return ()
    items = [remove] if np.ndim(remove) == 0 else list(np.asarray(remove).ravel())
    out = []
    for r in items:
        if isinstance(r, (bool, np.bool_)) or not isinstance(r, (int, np.integer)):
            raise InvalidInputError(f"remove must hold box indices (ints); got {remove!r}.")
        if not 0 <= int(r) < n:
            raise InvalidInputError(
                f"remove must hold indices in [0, {n - 1}] for {n} boxes; got {int(r)}."
            )
        out.append(int(r))
    return tuple(sorted(set(out)))


def removal_test(boxes: Sequence[Box], remove=None, **options) -> RemovalResult:
    """Remove some boxes from a resting state and simulate the rest for T seconds.

    The paper's removal test: box Y is supported by X when removing X makes Y
    move.  A fresh world is built from the given poses (at rest), the removed
    boxes left out, and the others simulated for ``duration`` seconds.

    Parameters
    ----------
    boxes : sequence of Box
        A resting configuration (e.g. :attr:`SimulatedScene.boxes`).
    remove : int, sequence of int or None
        Indices of the boxes to remove; None runs the control test.
    **options
        Fields of :class:`Container`, :class:`PhysicsOptions` and
        :class:`GroundTruthOptions`.

    Returns
    -------
    RemovalResult

    Examples
    --------
    >>> from prsr import Box
    >>> tower = [Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2)), Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.6))]
    >>> removal_test(tower, remove=0).moved  # the top box falls
    array([ True])
    """
    opts = make_options(options, GROUND_TRUTH_GROUPS, where="removal_test")
    boxes, _ = prepare_boxes(boxes, opts.container, opts.physics)
    return run_removal(boxes, _removed_indices(remove, len(boxes)), opts, until_settled=False)


def remove_box(
    boxes: Sequence[Box], index, *, require_settled: bool = True, **options
) -> RemovalResult:
    """Remove box(es) ``index`` and let the rest settle: one step of unloading.

    Unlike :func:`removal_test` the simulation runs until the settled test passes,
    so :attr:`RemovalResult.boxes` is a resting state that can be scanned again.

    Parameters
    ----------
    boxes : sequence of Box
        A resting configuration.
    index : int or sequence of int
        The box(es) to take out.
    require_settled : bool, default True
        When the rest has not settled within ``max_settle_time``: True raises
        :class:`~prsr.exceptions.SimulationError`; False returns the state reached
        then, with ``settled=False`` (a robot waits so long, then goes on).
    **options
        Fields of :class:`Container`, :class:`PhysicsOptions` and
        :class:`GroundTruthOptions` (its thresholds define ``moved``).

    Returns
    -------
    RemovalResult

    Examples
    --------
    >>> from prsr import Box
    >>> pair = [Box((0.4, 0.4, 0.4), (-0.5, 2.0, 0.2)), Box((0.4, 0.4, 0.4), (0.5, 2.0, 0.2))]
    >>> r = remove_box(pair, 0)
    >>> r.kept, r.moved
    (array([1]), array([False]))
    """
    require_settled = check_flag(require_settled, "require_settled")
    opts = make_options(options, GROUND_TRUTH_GROUPS, where="remove_box")
    boxes, _ = prepare_boxes(boxes, opts.container, opts.physics)
    removed = _removed_indices(index, len(boxes))
    if not removed:
        raise InvalidInputError("remove_box needs at least one box index; got none.")
    return run_removal(boxes, removed, opts, until_settled=True, require_settled=require_settled)
