"""``--scene FILE``: the user's own scene in the simulator, for ``simulate`` and ``unload``.

The scene file (``prsr.scene/1``, :func:`prsr.io.load_scene`) is read and checked
against the container before pybullet runs: a box outside the container or two
boxes interpenetrating is one line naming the boxes by their ids.  The boxes are
then settled under gravity, scanned and labelled by removal tests
(:func:`prsr.sim.simulate_configuration`); how far each box moved while settling
says whether the given poses were at rest (private module).
"""

from __future__ import annotations

import re
import sys

import numpy as np

from ..exceptions import InvalidInputError, SceneError

#: The container dimensions a scene's ``frame`` may give (metres).
FRAME_FIELDS = ("width", "length", "height")


def add_options(parser) -> None:
    """``--separate``: push interpenetrating boxes apart instead of refusing them."""
    parser.add_argument(
        "--separate",
        action="store_true",
        help="with --scene: push boxes that interpenetrate (registration errors, up to 5 cm) "
        "apart before settling instead of refusing them",
    )


def container_options(scene, path, given: dict) -> dict:
    """The container of the simulation: the scene's ``frame``, then the options given.

    ``given`` maps width/length/height to a command-line value or None; a value
    that disagrees with the scene's frame is refused.
    """
    frame = {k: v for k, v in dict(scene.frame or {}).items() if k in FRAME_FIELDS}
    out = dict(frame)
    for name, value in given.items():
        if value is None:
            continue
        if name in frame and not np.isclose(frame[name], value):
            raise InvalidInputError(
                f"--{name} {value:g} disagrees with frame.{name} = {frame[name]:g} m in {path}; "
                f"drop --{name} (the scene file's frame is used) or change the file."
            )
        out[name] = value
    return out


def _named(message: str, ids) -> str:
    """``boxes[3]`` in a simulator message becomes ``box 'D' (boxes[3])``."""

    def name(m):
        k = int(m.group(1))
        return f"box {ids[k]!r} (boxes[{k}])" if 0 <= k < len(ids) else m.group(0)

    message = re.sub(r"boxes\[(\d+)\]", name, message)
    message = message.replace(" (raise max_separation if they truly are)", "")
    return message.replace("separate=True", "--separate")


def check_in_container(scene, path, options: dict) -> None:
    """Refuse, before any simulation, boxes outside the container or interpenetrating
    (with ``separate``: that cannot be pushed apart)."""
    from ..scene.geometry import METRES_HINT, oversized
    from ..scene.simulation_options import make_options
    from ..sim.physics import prepare_boxes

    message = oversized(scene.boxes)
    if message is not None:
        raise SceneError(f"{path}: {_named(message, scene.ids)} {METRES_HINT}")
    opts = make_options(options, ("container", "physics", "sensor", "ground_truth"))
    try:
        prepare_boxes(list(scene.boxes), opts.container, opts.physics)  # geometry only
    except SceneError as exc:
        c = opts.container
        raise SceneError(
            f"{path}: {_named(str(exc), scene.ids)} Container used: width {c.width:g} m, "
            f"length {c.length:g} m, height {c.height:g} m (the scene's frame, or --width, "
            "--length, --height)."
        ) from None


def load(path, given_container: dict | None = None, extra: dict | None = None):
    """(scene, simulator options): the scene file read and checked, nothing simulated."""
    from ..io import load_scene

    scene = load_scene(path)
    options = container_options(scene, path, given_container or {})
    options.update(extra or {})
    check_in_container(scene, path, options)
    return scene, options


def simulate(scene, path, options: dict, seed: int):
    """Settle, scan and label the user's boxes (:func:`prsr.sim.simulate_configuration`)."""
    from ..exceptions import SimulationError
    from ..sim import simulate_configuration

    try:
        return simulate_configuration(list(scene.boxes), random_state=seed, **options)
    except SimulationError as exc:
        raise SimulationError(f"{path}: {_named(str(exc), scene.ids)}") from None


def settling(scene, simulated) -> dict:
    """Per box id: how far it moved (m) and turned (degrees) while settling, and whether
    that is more than the ground-truth thresholds (the pose was not at rest)."""
    gt = simulated.options.ground_truth
    d = simulated.diagnostics
    out = {}
    for box_id, t, r in zip(scene.ids, d["settle_displacement"], d["settle_rotation"], strict=True):
        out[box_id] = {
            "translation": t,
            "rotation": r,
            "moved": bool(t > gt.position_threshold or r > gt.rotation_threshold),
        }
    for box_id, s in zip(scene.ids, simulated.separation, strict=True):
        out[box_id]["separation"] = float(s)
    return out


def settling_warning(moves: dict, simulated, command: str) -> str | None:
    """The warning line when some box moved more than the thresholds while settling."""
    moved = [(k, v) for k, v in moves.items() if v["moved"]]
    if not moved:
        return None
    gt = simulated.options.ground_truth
    moved.sort(key=lambda kv: -kv[1]["translation"])
    listed = ", ".join(
        f"{k!r} {100 * v['translation']:.1f} cm / {v['rotation']:.1f} deg" for k, v in moved[:5]
    )
    more = f" and {len(moved) - 5} more" if len(moved) > 5 else ""
    return (
        f"prsr {command}: warning: {len(moved)} of {len(moves)} boxes moved while settling "
        f"(more than {100 * gt.position_threshold:g} cm or {gt.rotation_threshold:g} deg): "
        f"{listed}{more}. The given poses were not at rest; the results are for the "
        "settled poses."
    )


def unseen_warning(ids, simulated, command: str) -> str | None:
    """The warning line when the sensor does not see some of the settled boxes (out of its
    field of view, or hidden behind others), so that they cannot be detected."""
    seen = set(int(k) for k in simulated.detectable)
    unseen = [box_id for k, box_id in enumerate(ids) if k not in seen]
    if not unseen:
        return None
    sensor = simulated.options.sensor
    listed = ", ".join(map(repr, unseen[:5])) + (
        f" and {len(unseen) - 5} more" if len(unseen) > 5 else ""
    )
    at = ", ".join(f"{v:g}" for v in sensor.camera_position)
    return (
        f"prsr {command}: warning: {len(unseen)} of {len(ids)} boxes are not seen by the "
        f"sensor at the door: {listed}. They lie out "
        f"of its field of view (at [{at}] m, pitched {-sensor.camera_pitch:g} deg down, "
        f"{sensor.fov[0]:g} x {sensor.fov[1]:g} deg: boxes low and near the door fall below "
        "it) or behind other boxes; a box never seen is never detected (unloading counts it "
        "unreachable)."
    )


def scene_warnings(scene, simulated, moves: dict, command: str) -> list:
    """The warnings about the user's settled scene: boxes that moved while settling
    (``moves``, :func:`settling`) and boxes the sensor does not see."""
    found = (
        settling_warning(moves, simulated, command),
        unseen_warning(scene.ids, simulated, command),
    )
    return [w for w in found if w]


def warn(message: str | None) -> None:
    if message:
        print(message, file=sys.stderr)


def support_lists(ids, support) -> dict:
    """``{id: [ids it supports]}`` from ``support[i, j]`` (i supports j)."""
    return {ids[i]: [ids[j] for j in np.flatnonzero(support[i])] for i in range(len(ids))}
