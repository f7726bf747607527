"""The unloading study: many seeded containers unloaded under several policies and
detection models (:func:`unload_containers`), averaged with confidence intervals."""

from __future__ import annotations

import numbers
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import check_flag, check_positive_int, recorded_seed, seed_alias
from ..decision import decide
from ..decision import policies as makers
from ..exceptions import ConvergenceWarning, InvalidInputError, SimulationError
from ..scene.geometry import Box
from ..scene.simulated import SimulatedScene, derive_seed
from ..scene.simulation_options import make_options
from ..sim.batch import generate_scenes
from ._loop_policies import SAMPLER_OPTIONS, make_policy
from .detection import DetectionModel, detection_model, detection_params
from .results import METRICS, STAGES
from .stats import mean_ci
from .unload import unload


@dataclass(frozen=True)
class UnloadStudy:
    """Many containers unloaded by several policies under several detection models.

    Attributes
    ----------
    results : tuple of UnloadResult
        In the order (container, detection, policy).
    containers : int
    seed : int
    params : dict
        The arguments of :func:`unload_containers` that made it (as plain data).
    failures : tuple of dict
        Runs that raised :class:`prsr.exceptions.SimulationError` (container,
        policy, detection, message); they are not in ``results``.
    """

    results: tuple
    containers: int
    seed: int
    params: dict
    failures: tuple = ()

    def select(self, policy: str | None = None, detection: str | None = None) -> list:
        """Results of one policy and/or detection label (:attr:`DetectionModel.label`)."""
        return [
            r
            for r in self.results
            if (policy is None or r.policy == policy)
            and (
                detection is None
                or DetectionModel(**detection_params(r.detection)).label == detection
            )
        ]

    def summary(self, confidence: float = 0.95) -> list[dict]:
        """One row per (detection, policy): every metric's mean and confidence interval.

        Returns
        -------
        list of dict
            ``policy``, ``detection`` (label), ``containers``, and for every name of
            :data:`METRICS` a ``(mean, low, high)`` triple; ``stages``: mean seconds
            per step in each of :data:`STAGES`.
        """
        groups: dict = {}
        for r in self.results:
            key = (DetectionModel(**detection_params(r.detection)).label, r.policy)
            groups.setdefault(key, []).append(r)
        rows = []
        for (label, policy), rs in groups.items():
            row = {"policy": policy, "detection": label, "containers": len(rs)}
            for m in METRICS:
                row[m] = mean_ci([r.metrics()[m] for r in rs], confidence)
            steps = sum(len(r.steps) for r in rs) or 1
            row["stages"] = {
                s: sum(t.times.get(s, 0.0) for r in rs for t in r.steps) / steps for s in STAGES
            }
            rows.append(row)
        return rows

    def paired_difference(
        self, metric: str, policy: str, baseline: str, detection: str, confidence: float = 0.95
    ) -> tuple[float, float, float]:
        """Mean and confidence interval of ``metric(policy) - metric(baseline)`` over the
        containers both unloaded under ``detection`` (paired by container)."""
        if metric not in METRICS:
            raise InvalidInputError(f"metric must be one of {', '.join(METRICS)}; got {metric!r}.")
        a = {r.scene_seed: r.metrics()[metric] for r in self.select(policy, detection)}
        b = {r.scene_seed: r.metrics()[metric] for r in self.select(baseline, detection)}
        common = sorted(set(a) & set(b))
        if not common:
            raise InvalidInputError(
                f"no container was unloaded by both {policy!r} and {baseline!r} under "
                f"detection {detection!r}."
            )
        return mean_ci([a[s] - b[s] for s in common], confidence)

    def to_dict(self) -> dict:
        """Plain data: parameters, failures, summary and every result."""
        return {
            "containers": self.containers,
            "seed": self.seed,
            "params": self.params,
            "failures": list(self.failures),
            "summary": self.summary(),
            "results": [r.to_dict() for r in self.results],
        }


def _container_seed(seed: int, container: int) -> int:
    return derive_seed(seed, container, 0)


def _scene_task(task: dict):
    seed = _container_seed(task["seed"], task["container"])
    return generate_scenes([seed], task["scene_options"], processes=1)[0]


@seed_alias
def container_scenes(
    containers: int, *, random_state=0, scene_options: dict | None = None, executor=None
) -> list:
    """The seeded containers of :func:`unload_containers`, generated once.

    Container c is ``prsr.sim.generate_scene(derive_seed(seed, c, 0),
    **scene_options)``.  Pass the list to :func:`unload_containers` to unload the
    same containers several times without generating them again.

    Parameters
    ----------
    containers : int >= 1
    random_state : int or numpy.random.Generator, default 0
        The study's seed: an int, or a Generator from which one int is drawn
        (``integers(2**63)``).  ``seed=`` is a deprecated alias.
    scene_options : dict, optional
        Options of :func:`prsr.sim.generate_scene` (``min_boxes``, ``max_boxes``, ...).
    executor : concurrent.futures.Executor, optional
        Generates the containers in parallel.

    Returns
    -------
    list of prsr.sim.SimulatedScene
    """

    containers = check_positive_int(containers, "containers", minimum=1)
    seed = recorded_seed(random_state)
    scene_options = dict(scene_options or {})
    make_options(scene_options, where="scene_options")  # fail here, not in a worker
    seeds = [_container_seed(seed, c) for c in range(containers)]
    if executor is None:
        return generate_scenes(seeds, scene_options, processes=1)
    return generate_scenes(seeds, scene_options, executor=executor)


_WARM: set = set()
#: The policies that take ``decide_options`` (sampler settings; the recommended
#: maker's switches too, see :class:`prsr.decision.recommended.RecommendedDecisionMaker`).
_TAKES_OPTIONS = ("payoff", "recommended", "recommended-nophysics")
_SAMPLER_KEYS = ("num_samples", "num_warmup", "num_chains", "thin", "target_mcse", "max_sweeps")


def _warm_up(policies, classifier, decide_options) -> None:
    """Compile the numba kernels and load the classifier once per process, so that
    a worker's first step is not timed with them (what the benchmark excludes too)."""
    readers = {"payoff", "independent", "recommended", "recommended-nophysics"}
    needs = readers & set(policies) - _WARM
    if not needs:
        return

    boxes = [Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2)), Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.6))]
    points = np.array([[0.0, 1.8, 0.3], [0.0, 1.8, 0.7]])

    makers.IndependentDecisionMaker(classifier).choose(boxes, points)
    if {"payoff", "recommended", "recommended-nophysics"} & needs:
        decide(np.full((4, 4), 0.2), method="exact")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            options = decide_options or SAMPLER_OPTIONS
            options = {k: v for k, v in options.items() if k in _SAMPLER_KEYS}
            decide(np.full((9, 9), 0.2), "mcmc", 0, **options)
    _WARM.update(needs)


def _container_task(task: dict) -> tuple[list, list]:
    """Unload one container with every (policy, detection) of the task."""

    _warm_up([p for p, _ in task["runs"]], task["classifier"], task["decide_options"])
    scene = task["scene"] if task["scene"] is not None else _scene_task(task)
    results, failures = [], []
    for policy, det in task["runs"]:
        try:
            results.append(
                unload(
                    scene,
                    policy,
                    DetectionModel(**det),
                    random_state=task["loop_seed"],
                    max_steps=task["max_steps"],
                    classifier=task["classifier"],
                    method=task["method"],
                    record_frames=task["record_frames"],
                    **(task["decide_options"] if policy in _TAKES_OPTIONS else {}),
                )
            )
        except SimulationError as exc:
            failures.append(
                {
                    "container": task["container"],
                    "scene_seed": int(scene.seed),
                    "policy": policy,
                    "detection": DetectionModel(**det).label,
                    "error": str(exc),
                }
            )
    return results, failures


@seed_alias
def unload_containers(
    containers,
    policies: Sequence[str] = ("payoff",),
    detections: Sequence = ("perfect",),
    *,
    combinations: Sequence | None = None,
    random_state=0,
    scene_options: dict | None = None,
    max_steps: int | None = None,
    classifier=None,
    method: str = "auto",
    record_frames: bool = False,
    executor=None,
    progress=None,
    **decide_options,
) -> UnloadStudy:
    """Unload many seeded containers with every policy under every detection model.

    Every policy and detection model unloads the same containers with the same
    loop seed ``derive_seed(seed, c, 1)`` for container c, so that their
    differences are paired (common random numbers).

    Parameters
    ----------
    containers : int >= 1 or sequence of prsr.sim.SimulatedScene
        A number of containers, generated as in :func:`container_scenes`, or the
        containers themselves.
    policies : sequence of str
        Names of :data:`POLICIES`.
    detections : sequence of str or DetectionModel
        Names of :data:`DETECTIONS` (with their default parameters) or models.
    combinations : sequence of (policy, detection) pairs, optional
        The runs to make instead of every policy under every detection.
    random_state : int or numpy.random.Generator, default 0
        The study's seed, recorded as :attr:`UnloadStudy.seed`: an int, or a
        Generator from which one int is drawn (``integers(2**63)``).  ``seed=`` is
        a deprecated alias.
    scene_options : dict, optional
        Options of :func:`prsr.sim.generate_scene` (``min_boxes``, ``max_boxes``,
        ...); only when ``containers`` is a number.
    max_steps, classifier, method, record_frames, **decide_options
        As in :func:`unload`.
    executor : concurrent.futures.Executor, optional
        Runs the containers (one task each), e.g. a ``ProcessPoolExecutor``; None
        runs them here, one after the other.
    progress : callable, optional
        Wraps the iterator over finished containers (e.g. ``tqdm.tqdm``); called
        with the iterator and ``total=``.

    Returns
    -------
    UnloadStudy
        Runs that fail in the simulator are listed in ``failures``, not raised.

    Examples
    --------
    >>> study = unload_containers(2, ["height", "random"], random_state=1,
    ...                           scene_options={"min_boxes": 3, "max_boxes": 3,
    ...                                          "resolution": (40, 30)})
    >>> [(row["policy"], row["containers"]) for row in study.summary()]
    [('height', 2), ('random', 2)]
    """

    seed = recorded_seed(random_state)
    record_frames = check_flag(record_frames, "record_frames")  # here, not in a worker
    scene_options = dict(scene_options or {})
    if isinstance(containers, numbers.Integral) and not isinstance(containers, bool):
        scenes = [None] * check_positive_int(containers, "containers", minimum=1)
        make_options(scene_options, where="scene_options")  # fail here, not in a worker
    else:
        try:
            scenes = list(containers)
        except TypeError:
            raise InvalidInputError(
                f"containers must be a number >= 1 or a sequence of prsr.sim.SimulatedScene; "
                f"got {containers!r}."
            ) from None
        if not scenes or not all(isinstance(sc, SimulatedScene) for sc in scenes):
            raise InvalidInputError(
                "containers must be a number >= 1 or a non-empty sequence of "
                "prsr.sim.SimulatedScene."
            )
        if scene_options:
            raise InvalidInputError(
                "scene_options apply when containers is a number; the given scenes are used "
                "as they are."
            )
    if combinations is None:
        models = [detection_model(d) for d in detections]
        runs = [(p, m) for m in models for p in policies]
    else:
        runs = []
        for item in combinations:
            try:
                p, d = item
            except (TypeError, ValueError):
                raise InvalidInputError(
                    f"combinations must hold (policy, detection) pairs; got {item!r}."
                ) from None
            runs.append((p, detection_model(d)))
    if not runs:
        raise InvalidInputError("no runs to make: give at least one policy and one detection.")
    for p, _ in runs:
        takes = isinstance(p, str) and p in _TAKES_OPTIONS  # make_policy refuses a non-name
        make_policy(p, None, method, decide_options if takes else {})
    task = {
        "seed": seed,
        "runs": [(p, detection_params(m.to_dict())) for p, m in runs],
        "scene_options": scene_options,
        "max_steps": max_steps,
        "classifier": classifier,
        "method": method,
        "record_frames": record_frames,
        "decide_options": decide_options,
    }
    tasks = [
        {**task, "container": c, "scene": sc, "loop_seed": derive_seed(seed, c, 1)}
        for c, sc in enumerate(scenes)
    ]
    outcomes = (
        map(_container_task, tasks) if executor is None else executor.map(_container_task, tasks)
    )
    if progress is not None:
        outcomes = progress(outcomes, total=len(tasks))
    results, failures = [], []
    for res, fail in outcomes:
        results.extend(res)
        failures.extend(fail)
    params = {
        "runs": [(p, m.to_dict()) for p, m in runs],
        "scene_options": {k: _plain(v) for k, v in scene_options.items()},
        "scene_seeds": [int(sc.seed) for sc in scenes] if scenes[0] is not None else None,
        "max_steps": max_steps,
        "method": method,
        "decide_options": {k: _plain(v) for k, v in decide_options.items()},
    }
    return UnloadStudy(
        results=tuple(results),
        containers=len(scenes),
        seed=seed,
        params=params,
        failures=tuple(failures),
    )


def _plain(value):
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)
