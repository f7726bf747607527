"""Settling boxes under gravity and removal tests: the ground truth of support.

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

from ..exceptions import InvalidInputError, SimulationError
from ..scene.geometry import Box
from ..scene.options import (
    Container,
    PhysicsOptions,
    SimulationOptions,
    make_options,
)
from . import _world
from ._checks import as_boxes, check_configuration, separate_boxes

_PHYSICS_GROUPS = ("container", "physics")
_GT_GROUPS = ("container", "physics", "ground_truth")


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
        :func:`remove_box`; checked at the end of the fixed duration for
        :func:`removal_test`).
    """

    removed: tuple
    kept: np.ndarray
    boxes: list
    displacement: np.ndarray
    rotation: np.ndarray
    moved: np.ndarray
    simulated_time: float
    settled: bool


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """Support relations from removal tests (:func:`support_ground_truth`).

    Attributes
    ----------
    support : ndarray of bool, shape (n, n)
        ``support[i, j]``: removing box i makes box j move (i supports j).
    displacement : ndarray of shape (n, n)
        ``displacement[i, j]``: how far (m) box j moved when box i was removed (0 on the
        diagonal).
    rotation : ndarray of shape (n, n)
        Same, for the rotation in degrees.
    control_displacement, control_rotation : ndarray of shape (n,)
        Motion of each box in the control test (nothing removed).
    labeller : str
        The rule that made ``support`` (:class:`GroundTruthOptions` ``labeller``).
    direct : ndarray of bool, shape (n, n) or None
        ``labeller="contact"``: ``direct[i, j]``, box i directly supports box j
        (``support`` is its transitive closure); None for ``"removal"``.
    load, push : ndarray of shape (n, n) or None
        ``labeller="contact"``: the mean contact force of box i on box j in the
        resting state, upwards (``load``) and sideways (``push``), as fractions of
        box j's weight; None for ``"removal"``.

    With ``labeller="contact"``, ``displacement`` and ``rotation`` hold the removal
    tests that checked sideways contacts; rows of boxes not removal-tested are NaN.
    """

    support: np.ndarray
    displacement: np.ndarray
    rotation: np.ndarray
    control_displacement: np.ndarray
    control_rotation: np.ndarray
    labeller: str = "removal"
    direct: np.ndarray | None = None
    load: np.ndarray | None = None
    push: np.ndarray | None = None


def _prepare(boxes, container: Container, physics: PhysicsOptions):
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


def _settle(boxes: list[Box], opts: SimulationOptions) -> SettleResult:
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
    boxes, separation = _prepare(boxes, opts.container, opts.physics)
    result = _settle(boxes, opts)
    return SettleResult(
        boxes=result.boxes,
        displacement=result.displacement,
        rotation=result.rotation,
        separation=separation,
        simulated_time=result.simulated_time,
        outside=result.outside,
    )


def _removal(
    boxes: list[Box],
    removed: tuple,
    opts: SimulationOptions,
    *,
    until_settled: bool,
    early_stop: bool | None = None,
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
            if not ok:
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
    opts = make_options(options, _GT_GROUPS, where="removal_test")
    boxes, _ = _prepare(boxes, opts.container, opts.physics)
    return _removal(boxes, _removed_indices(remove, len(boxes)), opts, until_settled=False)


def remove_box(boxes: Sequence[Box], index, **options) -> RemovalResult:
    """Remove box(es) ``index`` and let the rest settle: one step of unloading.

    Unlike :func:`removal_test` the simulation runs until the settled test passes,
    so :attr:`RemovalResult.boxes` is a resting state that can be scanned again.

    Parameters
    ----------
    boxes : sequence of Box
        A resting configuration.
    index : int or sequence of int
        The box(es) to take out.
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
    opts = make_options(options, _GT_GROUPS, where="remove_box")
    boxes, _ = _prepare(boxes, opts.container, opts.physics)
    removed = _removed_indices(index, len(boxes))
    if not removed:
        raise InvalidInputError("remove_box needs at least one box index; got none.")
    return _removal(boxes, removed, opts, until_settled=True)


def _ground_truth(boxes: list[Box], opts: SimulationOptions) -> GroundTruth:
    n = len(boxes)
    gt = opts.ground_truth
    if gt.labeller == "contact":
        return _contact_ground_truth(boxes, opts)
    control_d = np.zeros(n)
    control_r = np.zeros(n)
    if gt.control_test:
        # the control always runs the full duration: a slow creep must show
        control = _removal(boxes, (), opts, until_settled=False, early_stop=False)
        control_d, control_r = control.displacement, control.rotation
        bad = (control_d > gt.position_threshold / 2) | (control_r > gt.rotation_threshold / 2)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise _control_failure(k, control_d[k], control_r[k], gt)
    disp = np.zeros((n, n))
    rot = np.zeros((n, n))
    for i in range(n):
        r = _removal(boxes, (i,), opts, until_settled=False)
        disp[i, r.kept] = r.displacement
        rot[i, r.kept] = r.rotation
    support = (disp > gt.position_threshold) | (rot > gt.rotation_threshold)
    np.fill_diagonal(support, False)
    return GroundTruth(support, disp, rot, control_d, control_r, labeller="removal")


def _control_failure(k: int, d: float, r: float, gt) -> SimulationError:
    return SimulationError(
        f"control test failed: with nothing removed, box {k} moved "
        f"{100 * d:.1f} cm / {r:.1f} deg in {gt.duration} s "
        f"(limits: half of position_threshold={gt.position_threshold} m and "
        f"rotation_threshold={gt.rotation_threshold} deg); the state is not at rest."
    )


def _resting_forces(boxes: list[Box], opts: SimulationOptions):
    """Control test and resting contact forces, in one world (nothing removed).

    Returns (force, displacement, rotation): ``force[i, j]`` is the mean contact
    force (N, world frame) of box i on box j over the second half of ``duration``
    (normal force and both friction directions, every other step); displacement and
    rotation are each box's motion over the whole ``duration``.
    """
    physics, gt = opts.physics, opts.ground_truth
    n = len(boxes)
    force = np.zeros((n, n, 3))
    steps = max(1, round(gt.duration / physics.time_step))
    sampled = 0
    with _world.physics_client() as cid:
        walls = _world.add_container(cid, opts.container, ground=True)
        ids = _world.add_boxes(cid, boxes, physics)
        _world.configure(cid, physics, walls + ids)
        index = {body: k for k, body in enumerate(ids)}
        start_pos, start_quat = _world.read_poses(cid, ids)
        for step in range(steps):
            _world.step(cid)
            if step < steps // 2 or (steps - 1 - step) % 2:
                continue
            sampled += 1
            for c in _world.contact_points(cid):
                a, b = index.get(c[1]), index.get(c[2])
                if a is None or b is None:
                    continue  # a wall or the floor
                # c[7] is the normal on b pointing to a; normal and friction act on a
                f = c[9] * np.asarray(c[7]) + c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13])
                force[b, a] += f
                force[a, b] -= f
        pos, quat = _world.read_poses(cid, ids)
    force /= max(sampled, 1)
    disp = np.linalg.norm(pos - start_pos, axis=1)
    return force, disp, _world.rotation_angles(start_quat, quat)


def transitive_closure(relation) -> np.ndarray:
    """Transitive closure of a boolean relation, without the diagonal.

    ``out[i, k]`` is True when a chain i -> ... -> k of ``relation`` exists.

    >>> transitive_closure(np.array([[0, 1, 0], [0, 0, 1], [0, 0, 0]], dtype=bool)).astype(int)
    array([[0, 1, 1],
           [0, 0, 1],
           [0, 0, 0]])
    """
    out = np.asarray(relation, dtype=bool).copy()
    for k in range(len(out)):  # Warshall
        out |= out[:, k : k + 1] & out[k : k + 1, :]
    np.fill_diagonal(out, False)
    return out


def _contact_ground_truth(boxes: list[Box], opts: SimulationOptions) -> GroundTruth:
    n = len(boxes)
    gt = opts.ground_truth
    force, control_d, control_r = _resting_forces(boxes, opts)
    if gt.control_test:
        bad = (control_d > gt.position_threshold / 2) | (control_r > gt.rotation_threshold / 2)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise _control_failure(k, control_d[k], control_r[k], gt)
    weight = np.array([b.mass for b in boxes]) * 9.81
    load = force[..., 2] / weight[None, :]
    push = np.linalg.norm(force[..., :2], axis=2) / weight[None, :]
    direct = load >= gt.support_fraction
    # a sideways push holds a box (one leaning on the pusher) only if the box moves
    # without it.  A box resting on Y that pins Y in place does not support Y: Y
    # carries it (its removal test would call it support: the box released moves).
    lateral = (push >= gt.push_fraction) & ~direct & ~direct.T
    disp = np.full((n, n), np.nan)
    rot = np.full((n, n), np.nan)
    for i in np.flatnonzero(lateral.any(axis=1)):
        r = _removal(boxes, (int(i),), opts, until_settled=False)
        disp[i, r.kept] = r.displacement
        rot[i, r.kept] = r.rotation
        disp[i, i] = rot[i, i] = 0.0
        moved = np.zeros(n, dtype=bool)
        moved[r.kept] = r.moved
        direct[i] |= lateral[i] & moved
    np.fill_diagonal(direct, False)
    return GroundTruth(
        transitive_closure(direct),
        disp,
        rot,
        control_d,
        control_r,
        labeller="contact",
        direct=direct,
        load=load,
        push=push,
    )


def support_ground_truth(boxes: Sequence[Box], **options) -> GroundTruth:
    """Support relations of a resting configuration by removal tests.

    With ``labeller="removal"``: for every box X, in a fresh world, X is removed and
    the others simulated for ``duration`` seconds; ``support[X, Y]`` is True when Y's
    centre moved more than ``position_threshold`` or Y turned more than
    ``rotation_threshold``.  With ``labeller="contact"``: direct support from the
    resting contact forces (sideways pushes checked by removal tests), closed
    transitively (see :class:`GroundTruthOptions`).  A control test (nothing
    removed) runs first.

    Parameters
    ----------
    boxes : sequence of Box
        A resting configuration (e.g. the output of :func:`settle`).
    **options
        Fields of :class:`Container`, :class:`PhysicsOptions` and
        :class:`GroundTruthOptions`.

    Returns
    -------
    GroundTruth

    Raises
    ------
    SimulationError
        The control test moved: the configuration is not at rest.

    References
    ----------
    Mojtahedzadeh et al., ICRA 2014, Section III: "X supports Y if removing X from the
    configuration causes Y to lose its motionless state".

    Examples
    --------
    >>> from prsr import Box
    >>> tower = [Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2)), Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.6))]
    >>> support_ground_truth(tower).support
    array([[False,  True],
           [False, False]])
    """
    opts = make_options(options, _GT_GROUPS, where="support_ground_truth")
    boxes, _ = _prepare(boxes, opts.container, opts.physics)
    return _ground_truth(boxes, opts)
