"""Ground-truth support relations of a settled scene: resting contact forces checked by
removal tests (``labeller="contact"``, the default) or removal tests alone
(``labeller="removal"``), closed transitively where the labeller says so.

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

from ..exceptions import SimulationError
from ..scene.geometry import Box
from ..scene.simulation_options import SimulationOptions, make_options
from . import _world
from .physics import GROUND_TRUTH_GROUPS, prepare_boxes, run_removal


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


def label_boxes(boxes: list[Box], opts: SimulationOptions) -> GroundTruth:
    n = len(boxes)
    gt = opts.ground_truth
    if gt.labeller == "contact":
        return _contact_ground_truth(boxes, opts)
    control_d = np.zeros(n)
    control_r = np.zeros(n)
    if gt.control_test:
        # the control always runs the full duration: a slow creep must show
        control = run_removal(boxes, (), opts, until_settled=False, early_stop=False)
        control_d, control_r = control.displacement, control.rotation
        bad = (control_d > gt.position_threshold / 2) | (control_r > gt.rotation_threshold / 2)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise _control_failure(k, control_d[k], control_r[k], gt)
    disp = np.zeros((n, n))
    rot = np.zeros((n, n))
    for i in range(n):
        r = run_removal(boxes, (i,), opts, until_settled=False)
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
        r = run_removal(boxes, (int(i),), opts, until_settled=False)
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
    opts = make_options(options, GROUND_TRUTH_GROUPS, where="support_ground_truth")
    boxes, _ = prepare_boxes(boxes, opts.container, opts.physics)
    return label_boxes(boxes, opts)
