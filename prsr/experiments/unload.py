"""Closed-loop unloading of whole containers in simulation, with imperfect detection.

The paper judges one decision at a time (Mojtahedzadeh et al., ICRA 2014, section
V.B).  A logistics user cares about the whole job: a container unloaded box by box,
and how many boxes were knocked over on the way.  :func:`unload` runs that job in
the simulator, one step at a time, until the container is empty, no box is visible
any more, or a step limit is reached:

1. **sensing** -- the range sensor at the door scans the current scene
   (:func:`prsr.sim.scan`); the boxes hit by at least ``min_points`` points are
   *visible*, and a :class:`DetectionModel` turns them into detected boxes
   (every one, a random subset, and/or noisy poses and sizes);
2. **features** -- the support probabilities P of the detected set, by the
   classifier (:func:`prsr.classifier.support_probabilities`), for the policies
   that read P;
3. **inference** -- what the policy knows about support: the posterior over
   consistent worlds (paper), row sums of P (independent), removal tests of the
   true current state (oracle);
4. **decision** -- the box chosen (one of the detected boxes);
5. **physics** -- the chosen box is taken out, as a gripper would, and the rest
   settle (:func:`prsr.sim.remove_box`).  Every box whose centre moved more than
   the ground-truth ``position_threshold`` (2 cm by default) or that turned more
   than ``rotation_threshold`` (5 degrees) while the rest settled counts as
   *moved*: the damage.  Boxes that end outside the container (fallen out of the
   door) are taken away with it.  A rest still moving after ``max_settle_time``
   (10 simulated seconds) does not stop the job: the step is recorded with
   ``settled=False`` and the next one starts from the state reached.

The policies are the decision makers of :mod:`prsr.policies` (:data:`POLICIES`);
per-container metrics (:class:`UnloadResult`) are averaged over many seeded
containers, with Student-t 95 % confidence intervals, by :func:`unload_containers`.

References
----------
.. [1] R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal,
   "Probabilistic Relational Scene Representation and Decision Making Under
   Incomplete Information for Robotic Manipulation Tasks", ICRA 2014.
"""

from __future__ import annotations

import time

import numpy as np

from .._moved import moved_names
from .._validation import check_flag, check_positive_int, recorded_seed, seed_alias
from ..exceptions import InvalidInputError
from ..scene.geometry import Box
from ..scene.simulated import SimulatedScene, derive_seed
from ..sim import remove_box, scan
from ._loop_policies import POLICIES, Step, make_policy
from .detection import DetectionModel, detection_model
from .results import STAGES, StepRecord, UnloadResult

__all__ = ["POLICIES", "STAGES", "unload"]

# Names this module held before issue 12 split it; ``prsr.unload.X`` keeps working.
_MOVED = {
    "DETECTIONS": "prsr.experiments.detection",
    "DEFAULT_RATE": "prsr.experiments.detection",
    "DEFAULT_POS_NOISE": "prsr.experiments.detection",
    "DEFAULT_YAW_NOISE": "prsr.experiments.detection",
    "DEFAULT_SIZE_NOISE": "prsr.experiments.detection",
    "MIN_DETECTED_SIZE": "prsr.experiments.detection",
    "DetectionModel": "prsr.experiments.detection",
    "detection_model": "prsr.experiments.detection",
    "METRICS": "prsr.experiments.results",
    "StepRecord": "prsr.experiments.results",
    "UnloadResult": "prsr.experiments.results",
    "SAMPLER_OPTIONS": "prsr.experiments._loop_policies",
    "mean_ci": "prsr.experiments.stats",
    "UnloadStudy": "prsr.experiments.study",
    "container_scenes": "prsr.experiments.study",
    "format_table": "prsr.experiments.stats",
    "unload_containers": "prsr.experiments.study",
    "plot_unloading": "prsr.experiments._unload_plot",
}

__getattr__ = moved_names(__name__, _MOVED)


# Sub-streams of a step's seed: each random part draws from its own stream, so
# that what one part consumes does not shift the draws of another.
_SENSOR, _DETECT, _POLICY = 0, 1, 2


def observe(boxes, options, detection: DetectionModel, seed: int, step: int):
    """What the robot sees at step ``step`` of the loop seeded ``seed``: the scan of the
    true ``boxes`` and the detected boxes (the same draws as :func:`unload`'s step).

    Returns ``(points, visible, detected_index, detected)``; nothing is detected when no
    box is visible (``visible`` empty).  ``options`` are the scene's
    :class:`prsr.sim.SimulationOptions`.
    """
    points, point_box = scan(
        boxes,
        random_state=derive_seed(seed, step, _SENSOR),
        container=options.container,
        sensor=options.sensor,
    )
    counts = np.bincount(point_box[point_box >= 0], minlength=len(boxes))
    visible = np.flatnonzero(counts >= options.sensor.min_points)
    if not len(visible):
        return points, visible, np.zeros(0, dtype=np.int64), []
    det_index, detected = detection.detect(boxes, visible, derive_seed(seed, step, _DETECT))
    return points, visible, det_index, detected


def _check_scene(scene):

    if not isinstance(scene, SimulatedScene):
        raise InvalidInputError(
            f"scene must be a prsr.sim.SimulatedScene (from prsr.sim.generate_scene or "
            f"prsr.sim.simulate_configuration); got {type(scene).__name__}."
        )
    return scene


def _outside(boxes: list[Box], container, tol: float) -> np.ndarray:
    """Boxes whose centre left the interior or that poke out of it beyond ``tol``."""
    if not boxes:
        return np.zeros(0, dtype=bool)
    bounds = np.asarray(container.bounds)
    centres = np.array([b.position for b in boxes])
    aabbs = np.array([b.aabb for b in boxes])
    return (
        np.any(centres < bounds[:3], axis=1)
        | np.any(centres > bounds[3:], axis=1)
        | np.any(aabbs[:, :3] < bounds[:3] - tol, axis=1)
        | np.any(aabbs[:, 3:] > bounds[3:] + tol, axis=1)
    )


@seed_alias
def unload(
    scene,
    policy: str = "payoff",
    detection: str | DetectionModel = "perfect",
    *,
    random_state=0,
    max_steps: int | None = None,
    classifier=None,
    method: str = "auto",
    record_frames: bool = False,
    **decide_options,
) -> UnloadResult:
    """Unload a simulated container box by box with one policy.

    Each step scans the scene, detects boxes, lets the policy choose one of the
    detected boxes, takes it out and lets the rest settle (see the module's
    docstring for the stages), until the container is empty, no box is visible,
    or ``max_steps`` steps were taken.

    Parameters
    ----------
    scene : prsr.sim.SimulatedScene
        The container at rest (its options -- container, physics, sensor and
        ground-truth thresholds -- are used for every step).
    policy : {"payoff", "independent", "height", "random", "oracle"}, default "payoff"
        "payoff": the paper's minimum expected cost over consistent worlds
        (:class:`prsr.policies.PayoffDecisionMaker`, exact inference or the
        sampler as :func:`prsr.decide` picks); "independent": expected costs as
        row sums of P; "height": highest centre first; "random": uniform;
        "oracle": among the detected boxes, the one whose removal test (on the
        true current state) moves the fewest boxes of the container (ties: the
        highest box).
    detection : str or DetectionModel, default "perfect"
        See :func:`detection_model`.
    random_state : int or numpy.random.Generator, default 0
        Seed of the loop's random parts (sensor noise, detection, random choice,
        sampler); each step draws from sub-streams derived from (seed, step).  An
        int is the seed, recorded as :attr:`UnloadResult.seed`; a Generator gives
        one draw of ``integers(2**63)``, used and recorded in the same way.
        ``seed=`` is a deprecated alias.
    max_steps : int, optional
        Stop after this many steps (default: until empty or nothing visible).
    classifier : fitted classifier, optional
        For "payoff" and "independent"; default
        :func:`prsr.classifier.load_default_classifier`.
    method : {"auto", "exact", "mcmc"}, default "auto"
        Inference method of "payoff"; "auto" enumerates the sets of up to 7
        detected boxes exactly and samples the larger ones, as :func:`prsr.decide`.
    record_frames : bool, default False
        Keep the true boxes before every step (for :func:`plot_unloading`).
    **decide_options
        Options of :func:`prsr.sample_posterior` for the sets the sampler decides
        ("payoff"; default :data:`SAMPLER_OPTIONS`), or of :func:`prsr.policies.recommended`
        for the "recommended" policy, with ``memory=True`` there: the boxes detected at
        earlier steps that the cloud still shows in place join each decision as context
        (:class:`prsr.decision.memory.DetectionMemory`; each step's ``info["recalled"]``).

    Returns
    -------
    UnloadResult

    Raises
    ------
    InvalidInputError
        Unknown policy or detection, bad seed or step limit, options that do not
        apply to the policy.
    SimulationError
        The boxes did not settle after a removal.

    Examples
    --------
    A tower of two boxes: the height policy takes the top one first, nothing falls.

    >>> from prsr import Box
    >>> from prsr.sim import simulate_configuration
    >>> tower = [Box((0.4, 0.4, 0.4), (0.0, 2.5, 0.2)), Box((0.4, 0.4, 0.4), (0.0, 2.5, 0.6))]
    >>> r = unload(simulate_configuration(tower, resolution=(40, 30)), "height")
    >>> [s.chosen for s in r.steps], r.metrics()["damage"], r.stop_reason
    ([1, 0], 0, 'empty')
    """

    scene = _check_scene(scene)
    seed = recorded_seed(random_state)
    if max_steps is not None:
        max_steps = check_positive_int(max_steps, "max_steps", minimum=1)
    record_frames = check_flag(record_frames, "record_frames")
    model = detection_model(detection)
    opts = scene.options
    sim_options = {
        "container": opts.container,
        "physics": opts.physics,
        "ground_truth": opts.ground_truth,
    }
    chooser = make_policy(policy, classifier, method, decide_options, sim_options, model)
    tol = opts.physics.overlap_tolerance

    boxes = list(scene.boxes)
    ids = list(range(len(boxes)))
    records: list[StepRecord] = []
    frames: list[dict] = []
    stop = "empty"
    while boxes:
        k = len(records)
        if max_steps is not None and k >= max_steps:
            stop = "step limit"
            break
        if record_frames:
            frames.append(dict(zip(ids, boxes, strict=True)))
        times: dict = {}
        t0 = time.perf_counter()
        points, visible, det_index, detected = observe(boxes, opts, model, seed, k)
        if not len(visible):
            stop = "none visible"
            if record_frames:
                frames.pop()
            break
        times["sensing"] = time.perf_counter() - t0
        step = Step(
            boxes=boxes,
            detected_index=det_index,
            detected=detected,
            points=points,
            random_state=derive_seed(seed, k, _POLICY),
            sim_options=sim_options,
            times=times,
        )
        pick = int(det_index[chooser.choose(step)])
        t0 = time.perf_counter()
        # A stack still moving after max_settle_time: the loop goes on from where it is.
        removal = remove_box(boxes, pick, require_settled=False, **sim_options)
        kept = [int(i) for i in removal.kept]
        out = _outside(removal.boxes, opts.container, tol)
        times["physics"] = time.perf_counter() - t0
        moved = np.flatnonzero(removal.moved | out)
        records.append(
            StepRecord(
                step=k,
                boxes_before=len(boxes),
                visible=tuple(ids[i] for i in visible),
                detected=tuple(ids[i] for i in det_index),
                chosen=ids[pick],
                moved=tuple(ids[kept[m]] for m in moved),
                displacement=tuple(float(removal.displacement[m]) for m in moved),
                fell_out=tuple(ids[kept[m]] for m in np.flatnonzero(out)),
                times={s: float(times.get(s, 0.0)) for s in STAGES},
                info=dict(step.info),
                settled=removal.settled,
            )
        )
        boxes = [b for b, o in zip(removal.boxes, out, strict=True) if not o]
        ids = [ids[i] for i, o in zip(kept, out, strict=True) if not o]
    if record_frames:
        frames.append(dict(zip(ids, boxes, strict=True)))
    return UnloadResult(
        policy=policy,
        detection=model.to_dict(),
        seed=seed,
        scene_seed=int(scene.seed),
        initial_boxes=scene.n,
        steps=tuple(records),
        stop_reason=stop,
        remaining=tuple(ids),
        frames=tuple(frames) if record_frames else None,
    )
