"""A pybullet world holding the container and boxes (private module).

Every simulation runs in an empty ``pybullet.DIRECT`` world (a client of its own,
emptied with ``resetSimulation`` before each use and kept for the next: opening a
client costs about 20 ms, resetting one about 1 ms), creates the container first
and the boxes in list order, and steps with a fixed time step and solver
iteration count: the same inputs therefore give bit-identical outputs whatever
ran before in the process or in the client.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from contextlib import contextmanager

import numpy as np

from ..exceptions import SimulationError
from ..scene.geometry import Box
from ..scene.options import Container, PhysicsOptions
from ._pybullet import pybullet as p

# Outside the door, a ground this far below the floor catches boxes that fall out,
# so that they come to rest instead of falling for ever.
GROUND_DROP = 1.0


# Idle clients of this process, reused by physics_client; a forked child forgets its
# parent's (they belong to the parent) and opens its own.
_IDLE: list[int] = []
MAX_IDLE = 4
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_IDLE.clear)


@contextmanager
def physics_client():
    """An empty DIRECT pybullet client of its own: a reset idle one, or a new one.

    On exit the client goes back to the idle clients (at most ``MAX_IDLE`` are kept;
    one whose use raised is disconnected).  Nested uses get different clients.
    """
    if _IDLE:
        cid = _IDLE.pop()
        p.resetSimulation(physicsClientId=cid)
    else:
        cid = p.connect(p.DIRECT)
        if cid < 0:  # pragma: no cover - only when pybullet cannot start
            raise SimulationError("pybullet could not open a DIRECT physics client.")
    try:
        yield cid
    except BaseException:
        p.disconnect(physicsClientId=cid)
        raise
    if len(_IDLE) < MAX_IDLE:
        _IDLE.append(cid)
    else:
        p.disconnect(physicsClientId=cid)


def _static_box(cid: int, half, centre) -> int:
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=list(half), physicsClientId=cid)
    return p.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=shape,
        basePosition=list(centre),
        physicsClientId=cid,
    )


def add_container(cid: int, container: Container, *, ground: bool) -> list[int]:
    """Floor, two side walls and the back wall (the door at y = 0 is open).

    Returns the body ids.  With ``ground``, a large ground slab lies
    ``GROUND_DROP`` below the floor outside the door.
    """
    w, h, length, t = container.width, container.height, container.length, container.wall_thickness
    d = length + t  # floor and side walls run from the door to the back wall's far face
    ids = [
        _static_box(cid, (w / 2 + t, d / 2, t / 2), (0.0, d / 2, -t / 2)),  # floor, top at z = 0
        _static_box(cid, (t / 2, d / 2, h / 2), (-w / 2 - t / 2, d / 2, h / 2)),
        _static_box(cid, (t / 2, d / 2, h / 2), (w / 2 + t / 2, d / 2, h / 2)),
        _static_box(cid, (w / 2 + t, t / 2, h / 2), (0.0, length + t / 2, h / 2)),  # back wall
    ]
    if ground:
        ids.append(_static_box(cid, (10.0, 5.0, 0.5), (0.0, -5.0, -GROUND_DROP - 0.5)))
    return ids


def add_boxes(cid: int, boxes: Sequence[Box], physics: PhysicsOptions | None) -> list[int]:
    """Create the boxes in order; dynamic with ``physics``, static (mass 0) without."""
    ids = []
    for b in boxes:
        shape = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[s / 2 for s in b.size], physicsClientId=cid
        )
        body = p.createMultiBody(
            baseMass=b.mass if physics is not None else 0.0,
            baseCollisionShapeIndex=shape,
            basePosition=list(b.position),
            baseOrientation=list(b.orientation),
            physicsClientId=cid,
        )
        ids.append(body)
    return ids


def configure(cid: int, physics: PhysicsOptions, body_ids: Sequence[int]) -> None:
    p.setGravity(0.0, 0.0, -9.81, physicsClientId=cid)
    p.setPhysicsEngineParameter(
        fixedTimeStep=physics.time_step,
        numSolverIterations=physics.solver_iterations,
        deterministicOverlappingPairs=1,
        physicsClientId=cid,
    )
    for body in body_ids:
        p.changeDynamics(
            body,
            -1,
            lateralFriction=physics.friction,
            restitution=physics.restitution,
            physicsClientId=cid,
        )


def read_poses(cid: int, body_ids: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 3) and unit quaternions (n, 4) of the bodies."""
    pos = np.empty((len(body_ids), 3))
    quat = np.empty((len(body_ids), 4))
    for k, body in enumerate(body_ids):
        x, q = p.getBasePositionAndOrientation(body, physicsClientId=cid)
        pos[k] = x
        quat[k] = q
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return pos, quat


def _window_calm(cid, body_ids, ref, physics: PhysicsOptions, steps: int):
    """(calm, new reference poses): over the last ``steps`` steps, were mean speeds low?"""
    pos, quat = read_poses(cid, body_ids)
    window = steps * physics.time_step
    if not len(body_ids):
        return True, (pos, quat)
    moved = np.linalg.norm(pos - ref[0], axis=1).max()
    turned = np.radians(rotation_angles(ref[1], quat)).max()
    calm = moved < physics.linear_tol * window and turned < physics.angular_tol * window
    return bool(calm), (pos, quat)


def step_until_settled(
    cid: int, body_ids: Sequence[int], physics: PhysicsOptions
) -> tuple[bool, int]:
    """Step until the settled test passes; returns (settled, steps taken).

    Settled test: over each of ``settle_windows`` consecutive windows of
    ``settle_steps`` steps, every body's centre moved less than ``linear_tol``
    times the window's duration and it turned less than ``angular_tol`` times the
    duration (mean speeds below the tolerances).
    Mean rather than instantaneous speeds, because resting contacts in Bullet show
    one-step velocity spikes that move nothing.
    """
    return _step(cid, body_ids, physics.max_settle_time, physics, stop_when_settled=True)


def _step(cid, body_ids, seconds, physics, *, stop_when_settled):
    steps = max(1, round(seconds / physics.time_step))
    ref = read_poses(cid, body_ids)
    calm_windows = 0
    for step in range(1, steps + 1):
        p.stepSimulation(physicsClientId=cid)
        if step % physics.settle_steps == 0:
            calm, ref = _window_calm(cid, body_ids, ref, physics, physics.settle_steps)
            calm_windows = calm_windows + 1 if calm else 0
            if calm_windows >= physics.settle_windows and stop_when_settled:
                return True, step
    if steps % physics.settle_steps:
        calm, _ = _window_calm(cid, body_ids, ref, physics, steps % physics.settle_steps)
        calm_windows = calm_windows + 1 if calm else 0
    return calm_windows >= physics.settle_windows, steps


def step_for(
    cid: int,
    body_ids: Sequence[int],
    seconds: float,
    physics: PhysicsOptions,
    *,
    stop_when_settled: bool,
) -> tuple[int, bool]:
    """Step for ``seconds``, or until the settled test passes if ``stop_when_settled``.

    Returns (steps taken, whether the last window passed the settled test).
    """
    calm, steps = _step(cid, body_ids, seconds, physics, stop_when_settled=stop_when_settled)
    return steps, calm


def step(cid: int) -> None:
    """One fixed time step."""
    p.stepSimulation(physicsClientId=cid)


def contact_points(cid: int) -> tuple:
    """All contact points of the last step (pybullet's ``getContactPoints`` tuples)."""
    return p.getContactPoints(physicsClientId=cid)


def rotation_angles(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Angle (degrees) of the rotation taking each quaternion of q0 to q1."""
    dot = np.abs(np.sum(q0 * q1, axis=1))
    return np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0)))
