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
   door) are taken away with it.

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

import math
import numbers
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ._validation import check_positive_int, check_random_state
from .exceptions import ConvergenceWarning, InvalidInputError
from .geometry import Box

__all__ = [
    "DETECTIONS",
    "POLICIES",
    "STAGES",
    "DetectionModel",
    "StepRecord",
    "UnloadResult",
    "UnloadStudy",
    "container_scenes",
    "detection_model",
    "format_table",
    "mean_ci",
    "plot_unloading",
    "unload",
    "unload_containers",
]

#: Policy names accepted by :func:`unload` (the decision makers of :mod:`prsr.policies`).
POLICIES = ("payoff", "independent", "height", "random", "oracle", "recommended")
#: Detection model names accepted by :func:`detection_model`.
DETECTIONS = ("perfect", "incomplete", "noisy", "incomplete+noisy")
#: The parts of an unloading step that are timed.
STAGES = ("sensing", "features", "inference", "decision", "physics")

#: Defaults of the named detection models (rate: share of visible boxes detected;
#: noise: standard deviations of position (m), yaw (degrees) and size (m) errors).
DEFAULT_RATE = 0.5
DEFAULT_POS_NOISE = 0.02
DEFAULT_YAW_NOISE = 3.0
DEFAULT_SIZE_NOISE = 0.01
#: A noisy detected size is clipped at this many metres (a detector never reports
#: a flat or negative box).
MIN_DETECTED_SIZE = 0.01

#: Sampler options of the payoff policy in the loop when none are given: 500
#: kept draws per chain instead of :func:`prsr.sample_posterior`'s 4000 (its
#: adaptive thinning, R-hat and MCSE checks still apply).  The decision needs the
#: argmin of the expected costs only; ``benchmarks/bench_unload.py`` measures how
#: often it picks the box the default draws pick, and every step records whether
#: the sampler converged.
SAMPLER_OPTIONS = {"num_samples": 500}

# Sub-streams of a step's seed: each random part draws from its own stream, so
# that what one part consumes does not shift the draws of another.
_SENSOR, _DETECT, _POLICY = 0, 1, 2


# --------------------------------------------------------------------------- detection


def _real(name: str, value, *, low: float, high: float = math.inf, low_open: bool = False):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise InvalidInputError(f"{name} must be a finite number; got {value!r}.")
    value = float(value)
    if (value <= low if low_open else value < low) or value > high:
        lo = "(" if low_open else "["
        raise InvalidInputError(f"{name} must be in {lo}{low}, {high}]; got {value!r}.")
    return value


@dataclass(frozen=True)
class DetectionModel:
    """Which visible boxes a detector reports, and how accurately.

    Parameters
    ----------
    rate : float in (0, 1], default 1
        Each visible box is detected independently with this probability (the
        paper's incomplete sets); at least one is always detected when any box
        is visible (one drawn uniformly when the draw detects none).
    pos_noise : float >= 0, default 0
        Standard deviation (m) of the Gaussian error added to each coordinate of
        a detected box's centre.
    yaw_noise : float >= 0, default 0
        Standard deviation (degrees) of the Gaussian rotation about the vertical
        axis added to a detected box's orientation.
    size_noise : float >= 0, default 0
        Standard deviation (m) of the Gaussian error added to each of a detected
        box's extents, clipped at :data:`MIN_DETECTED_SIZE`.

    Examples
    --------
    >>> DetectionModel().name, DetectionModel(rate=0.5, pos_noise=0.02).name
    ('perfect', 'incomplete+noisy')
    """

    rate: float = 1.0
    pos_noise: float = 0.0
    yaw_noise: float = 0.0
    size_noise: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "rate", _real("rate", self.rate, low=0.0, high=1.0, low_open=True))
        for name in ("pos_noise", "yaw_noise", "size_noise"):
            object.__setattr__(self, name, _real(name, getattr(self, name), low=0.0))

    @property
    def is_noisy(self) -> bool:
        """Whether detected poses or sizes carry errors."""
        return self.pos_noise > 0 or self.yaw_noise > 0 or self.size_noise > 0

    @property
    def name(self) -> str:
        """One of :data:`DETECTIONS`, from the parameters."""
        parts = (["incomplete"] if self.rate < 1.0 else []) + (["noisy"] if self.is_noisy else [])
        return "+".join(parts) or "perfect"

    @property
    def label(self) -> str:
        """The name with its parameters, for tables (``"incomplete (rate 0.5)"``)."""
        details = []
        if self.rate < 1.0:
            details.append(f"rate {self.rate:g}")
        if self.is_noisy:
            details.append(
                f"pos {self.pos_noise:g} m, yaw {self.yaw_noise:g} deg, size {self.size_noise:g} m"
            )
        return self.name + (f" ({'; '.join(details)})" if details else "")

    def to_dict(self) -> dict:
        """The parameters and the name, as plain data."""
        return {
            "name": self.name,
            "rate": self.rate,
            "pos_noise": self.pos_noise,
            "yaw_noise": self.yaw_noise,
            "size_noise": self.size_noise,
        }

    def detect(
        self, boxes: Sequence[Box], visible, random_state=None
    ) -> tuple[np.ndarray, list[Box]]:
        """Detect some of the visible boxes.

        Parameters
        ----------
        boxes : sequence of Box
            The true boxes of the scene.
        visible : array_like of int
            Indices (into ``boxes``) of the visible boxes.
        random_state : None, int or numpy.random.Generator

        Returns
        -------
        indices : ndarray of int
            Sorted indices (into ``boxes``) of the detected boxes.
        detected : list of Box
            What the detector reports for them (true poses, or noisy ones).

        Examples
        --------
        >>> boxes = [Box((0.4, 0.4, 0.4), (x, 2.0, 0.2)) for x in (-0.5, 0.0, 0.5)]
        >>> idx, det = DetectionModel().detect(boxes, [0, 2])
        >>> idx.tolist(), det[1] == boxes[2]
        ([0, 2], True)
        """
        rng = check_random_state(random_state)
        visible = np.unique(np.asarray(visible, dtype=np.int64).reshape(-1))
        if len(visible) and (visible[0] < 0 or visible[-1] >= len(boxes)):
            raise InvalidInputError(
                f"visible must hold indices in [0, {len(boxes) - 1}]; got {visible.tolist()}."
            )
        if self.rate < 1.0 and len(visible):
            keep = rng.random(len(visible)) < self.rate
            if not keep.any():
                keep[int(rng.integers(len(visible)))] = True
            visible = visible[keep]
        detected = [boxes[int(i)] for i in visible]
        if self.is_noisy:
            detected = [self._perturb(b, rng) for b in detected]
        return visible, detected

    def _perturb(self, box: Box, rng: np.random.Generator) -> Box:
        from scipy.spatial.transform import Rotation

        # all three draws are made whatever the settings, so that changing one noise
        # level does not reshuffle the others
        dpos = rng.normal(0.0, 1.0, 3) * self.pos_noise
        dyaw = math.radians(rng.normal(0.0, 1.0) * self.yaw_noise)
        dsize = rng.normal(0.0, 1.0, 3) * self.size_noise
        turned = Rotation.from_rotvec([0.0, 0.0, dyaw]) * Rotation.from_quat(box.orientation)
        q = turned.as_quat()
        return Box(
            size=np.maximum(np.asarray(box.size) + dsize, MIN_DETECTED_SIZE),
            position=np.asarray(box.position) + dpos,
            orientation=q / np.linalg.norm(q),
            mass=box.mass,
        )


def detection_model(
    name: str | DetectionModel = "perfect",
    *,
    rate: float | None = None,
    pos_noise: float | None = None,
    yaw_noise: float | None = None,
    size_noise: float | None = None,
) -> DetectionModel:
    """A :class:`DetectionModel` by name, with the defaults of the named models.

    Parameters
    ----------
    name : {"perfect", "incomplete", "noisy", "incomplete+noisy"} or DetectionModel
        "perfect": every visible box, true pose.  "incomplete": each visible box
        detected with probability ``rate`` (default :data:`DEFAULT_RATE`).
        "noisy": every visible box, Gaussian pose and size errors (defaults
        :data:`DEFAULT_POS_NOISE` m, :data:`DEFAULT_YAW_NOISE` degrees,
        :data:`DEFAULT_SIZE_NOISE` m).  "incomplete+noisy": both.
    rate, pos_noise, yaw_noise, size_noise : float, optional
        Override the defaults; giving one to a model it does not apply to (a rate
        to "noisy", a noise level to "perfect") is an error.

    Returns
    -------
    DetectionModel

    Examples
    --------
    >>> detection_model("incomplete", rate=0.3).rate
    0.3
    >>> detection_model("noisy").pos_noise
    0.02
    """
    if isinstance(name, DetectionModel):
        if any(v is not None for v in (rate, pos_noise, yaw_noise, size_noise)):
            raise InvalidInputError(
                "rate and noise levels are set on the DetectionModel itself; do not pass them "
                "together with a DetectionModel."
            )
        return name
    if name not in DETECTIONS:
        raise InvalidInputError(
            f"detection must be one of {', '.join(DETECTIONS)} (or a DetectionModel); got {name!r}."
        )
    incomplete, noisy = "incomplete" in name, "noisy" in name
    if rate is not None and not incomplete:
        raise InvalidInputError(
            f"rate applies to detection 'incomplete' or 'incomplete+noisy'; got detection="
            f"{name!r} with rate={rate!r}. Drop rate or choose an incomplete detection."
        )
    given = {"pos_noise": pos_noise, "yaw_noise": yaw_noise, "size_noise": size_noise}
    stray = [k for k, v in given.items() if v is not None]
    if stray and not noisy:
        raise InvalidInputError(
            f"{', '.join(stray)} {'applies' if len(stray) == 1 else 'apply'} to detection "
            f"'noisy' or 'incomplete+noisy'; got detection={name!r}. Drop "
            f"{'it' if len(stray) == 1 else 'them'} or choose a noisy detection."
        )
    defaults = {
        "pos_noise": DEFAULT_POS_NOISE,
        "yaw_noise": DEFAULT_YAW_NOISE,
        "size_noise": DEFAULT_SIZE_NOISE,
    }
    noise = {k: (defaults[k] if v is None else v) for k, v in given.items()} if noisy else {}
    return DetectionModel(
        rate=(DEFAULT_RATE if rate is None else rate) if incomplete else 1.0, **noise
    )


# --------------------------------------------------------------------------- policies


@dataclass
class _Step:
    """What a policy sees at one step (private)."""

    boxes: list  # true current boxes
    detected_index: np.ndarray  # indices into boxes
    detected: list  # detected (possibly noisy) boxes
    points: np.ndarray
    random_state: int
    sim_options: dict
    times: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)


def _timed(step: _Step, stage: str, fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    step.times[stage] = step.times.get(stage, 0.0) + time.perf_counter() - t0
    return out


class _MakerPolicy:
    """A decision maker of :mod:`prsr.policies` that reads P (payoff, independent).

    ``large``, when given, decides the sets of more than ``AUTO_EXACT_MAX_N`` boxes
    (the sampler with the loop's settings), ``maker`` the others.
    """

    def __init__(self, name, maker, large=None):
        self.name, self.maker, self.large = name, maker, large

    def choose(self, step: _Step) -> int:
        from .decision import AUTO_EXACT_MAX_N

        maker = self.maker
        if self.large is not None and len(step.detected) > AUTO_EXACT_MAX_N:
            maker = self.large
        P = _timed(step, "features", maker.probabilities, step.detected, step.points)
        # the recommended maker also reads the boxes' geometry and the cloud
        scene = {}
        if self.name == "recommended":
            bounds = step.sim_options["container"].bounds
            scene = {"boxes": step.detected, "points": step.points, "bounds": bounds}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConvergenceWarning)
            choice = _timed(
                step,
                "inference",
                maker.choose_from_probabilities,
                P,
                random_state=step.random_state,
                **scene,
            )
        unconverged = 0
        for w in caught:
            if issubclass(w.category, ConvergenceWarning):
                unconverged += 1
            else:  # not ours to swallow
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        method = getattr(maker, "method", None)
        if method == "auto":
            method = "exact" if len(step.detected) <= AUTO_EXACT_MAX_N else "mcmc"
        step.info.update(
            method=method or "row sums",
            converged=unconverged == 0,
            expected_cost=float(choice.expected_costs[choice.index]),
        )
        return choice.index


class _PlainPolicy:
    """A decision maker that reads the boxes only (height, random)."""

    def __init__(self, name, maker):
        self.name, self.maker = name, maker

    def choose(self, step: _Step) -> int:
        choice = _timed(
            step,
            "decision",
            self.maker.choose,
            step.detected,
            step.points,
            random_state=step.random_state,
        )
        return choice.index


class _OraclePolicy:
    """Ground truth of the current state: among the detected boxes, the one whose
    removal moves the fewest boxes of the whole container (removal tests).

    Ties go to the highest box.  The candidates are tested from the highest down
    and the search stops at the first whose removal moves nothing: no later
    candidate can beat a cost of 0, so the choice is the same as testing all of
    them, at a fraction of the cost.
    """

    name = "oracle"

    def choose(self, step: _Step) -> int:
        from .sim import removal_test

        heights = np.array([step.boxes[int(i)].position[2] for i in step.detected_index])
        order = np.argsort(-heights, kind="stable")

        def search():
            best, best_cost, tested = -1, math.inf, 0
            for k in order:
                i = int(step.detected_index[k])
                cost = int(removal_test(step.boxes, remove=i, **step.sim_options).moved.sum())
                tested += 1
                if cost < best_cost:
                    best, best_cost = int(k), cost
                if cost == 0:
                    break
            return best, best_cost, tested

        k, cost, tested = _timed(step, "inference", search)
        step.info.update(method="removal tests", expected_cost=float(cost), tested=tested)
        return k


def _make_policy(name: str, classifier, method: str, decide_options: dict):
    from . import policies

    if name not in POLICIES:
        raise InvalidInputError(f"policy must be one of {', '.join(POLICIES)}; got {name!r}.")
    if name == "recommended":
        from .recommended import RecommendedDecisionMaker

        options = {**SAMPLER_OPTIONS, **decide_options}
        return _MakerPolicy(name, RecommendedDecisionMaker(classifier, method=method, **options))
    if decide_options and name != "payoff":
        raise InvalidInputError(
            f"sampler options {sorted(decide_options)} apply to policy 'payoff' only; got "
            f"policy={name!r}."
        )
    if name == "payoff":
        if method not in ("auto", "exact", "mcmc"):
            raise InvalidInputError(f"method must be one of auto, exact, mcmc; got {method!r}.")
        options = dict(decide_options) if decide_options else dict(SAMPLER_OPTIONS)
        if method == "exact":
            if decide_options:
                raise InvalidInputError(
                    f"sampler options {sorted(decide_options)} apply to method 'mcmc' or "
                    "'auto'; got method='exact'."
                )
            return _MakerPolicy(name, policies.PayoffDecisionMaker(classifier, "exact"))
        sampler = policies.PayoffDecisionMaker(classifier, "mcmc", **options)
        if method == "mcmc":
            return _MakerPolicy(name, sampler)
        # "auto" as prsr.decide picks, with the sampler options for the large sets only
        return _MakerPolicy(name, policies.PayoffDecisionMaker(classifier, "exact"), sampler)
    if name == "independent":
        return _MakerPolicy(name, policies.IndependentDecisionMaker(classifier))
    if name == "height":
        return _PlainPolicy(name, policies.HeightDecisionMaker())
    if name == "random":
        return _PlainPolicy(name, policies.RandomDecisionMaker())
    return _OraclePolicy()


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class StepRecord:
    """One unloading step.

    Box ids are indices into the boxes of the container at the start
    (``scene.boxes``), so that a box keeps its id while others are taken out.

    Attributes
    ----------
    step : int
        0, 1, 2, ...
    boxes_before : int
        Boxes in the container before the step.
    visible, detected : tuple of int
        Ids of the visible and of the detected boxes.
    chosen : int
        Id of the box taken out.
    moved : tuple of int
        Ids of the boxes that moved more than the thresholds while the rest settled.
    displacement : tuple of float
        How far (m) each of ``moved`` moved.
    fell_out : tuple of int
        Ids of the boxes that ended outside the container (taken away; also in ``moved``).
    times : dict
        Seconds spent in each of :data:`STAGES`.
    info : dict
        What the policy reports: ``method`` (exact, mcmc, row sums, removal tests),
        ``expected_cost`` of the chosen box under the policy's own estimate,
        ``converged`` (sampler).
    """

    step: int
    boxes_before: int
    visible: tuple
    detected: tuple
    chosen: int
    moved: tuple
    displacement: tuple
    fell_out: tuple
    times: dict
    info: dict

    def to_dict(self) -> dict:
        return {
            "step": self.step,
            "boxes_before": self.boxes_before,
            "visible": list(self.visible),
            "detected": list(self.detected),
            "chosen": self.chosen,
            "moved": list(self.moved),
            "displacement": list(self.displacement),
            "fell_out": list(self.fell_out),
            "times": dict(self.times),
            "info": dict(self.info),
        }


#: Per-container metrics of :meth:`UnloadResult.metrics`, in table order.
METRICS = (
    "damage",
    "move_events",
    "displacement_sum",
    "steps",
    "unreachable",
    "remaining",
    "seconds_per_step",
)


@dataclass(frozen=True)
class UnloadResult:
    """One container unloaded by one policy under one detection model.

    Attributes
    ----------
    policy : str
    detection : dict
        :meth:`DetectionModel.to_dict`.
    seed : int
        The loop's seed (sensor noise, detection, random choices, sampler).
    scene_seed : int or None
        The seed of the container (:attr:`prsr.sim.SimulatedScene.seed`).
    initial_boxes : int
    steps : tuple of StepRecord
    stop_reason : str
        "empty", "none visible" (boxes left but none seen by the sensor) or
        "step limit".
    remaining : tuple of int
        Ids of the boxes left in the container at the end.
    frames : tuple or None
        With ``record_frames``: the true boxes (id -> Box) before each step and at
        the end, for figures.
    """

    policy: str
    detection: dict
    seed: int
    scene_seed: int | None
    initial_boxes: int
    steps: tuple
    stop_reason: str
    remaining: tuple
    frames: tuple | None = None

    @property
    def damaged(self) -> tuple:
        """Ids of the boxes that moved more than the thresholds at least once."""
        return tuple(sorted({i for s in self.steps for i in s.moved}))

    @property
    def unreachable(self) -> int:
        """Boxes left because none of them was visible any more (0 unless
        ``stop_reason`` is "none visible")."""
        return len(self.remaining) if self.stop_reason == "none visible" else 0

    def stage_seconds(self) -> dict:
        """Mean seconds per step in each of :data:`STAGES`."""
        n = max(1, len(self.steps))
        return {s: sum(r.times.get(s, 0.0) for r in self.steps) / n for s in STAGES}

    def metrics(self) -> dict:
        """The per-container metrics (:data:`METRICS`).

        damage: distinct boxes that moved more than the thresholds (including those
        fallen out of the door); move_events: the same, counted once per step in
        which a box moved; displacement_sum: metres, summed over those moves;
        steps; unreachable; remaining; seconds_per_step: all stages.
        """
        return {
            "damage": len(self.damaged),
            "move_events": sum(len(s.moved) for s in self.steps),
            "displacement_sum": float(sum(sum(s.displacement) for s in self.steps)),
            "steps": len(self.steps),
            "unreachable": self.unreachable,
            "remaining": len(self.remaining),
            "seconds_per_step": float(sum(self.stage_seconds().values())),
        }

    def to_dict(self) -> dict:
        """Plain data (without frames)."""
        return {
            "policy": self.policy,
            "detection": dict(self.detection),
            "seed": self.seed,
            "scene_seed": self.scene_seed,
            "initial_boxes": self.initial_boxes,
            "stop_reason": self.stop_reason,
            "remaining": list(self.remaining),
            "metrics": self.metrics(),
            "stage_seconds": self.stage_seconds(),
            "steps": [s.to_dict() for s in self.steps],
        }


# --------------------------------------------------------------------------- the loop


def _check_scene(scene):
    from .sim import SimulatedScene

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


def unload(
    scene,
    policy: str = "payoff",
    detection: str | DetectionModel = "perfect",
    *,
    seed: int = 0,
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
    seed : int, default 0
        Seed of the loop's random parts (sensor noise, detection, random choice,
        sampler); each step draws from sub-streams derived from (seed, step).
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
        ("payoff" only; default :data:`SAMPLER_OPTIONS`).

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
    from .sim import derive_seed, remove_box, scan

    scene = _check_scene(scene)
    seed = check_positive_int(seed, "seed", minimum=0)
    if max_steps is not None:
        max_steps = check_positive_int(max_steps, "max_steps", minimum=1)
    if not isinstance(record_frames, bool):
        raise InvalidInputError(f"record_frames must be True or False; got {record_frames!r}.")
    model = detection_model(detection)
    chooser = _make_policy(policy, classifier, method, decide_options)
    opts = scene.options
    sim_options = {
        "container": opts.container,
        "physics": opts.physics,
        "ground_truth": opts.ground_truth,
    }
    scan_options = {"container": opts.container, "sensor": opts.sensor}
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
        points, point_box = scan(boxes, random_state=derive_seed(seed, k, _SENSOR), **scan_options)
        counts = np.bincount(point_box[point_box >= 0], minlength=len(boxes))
        visible = np.flatnonzero(counts >= opts.sensor.min_points)
        if not len(visible):
            stop = "none visible"
            if record_frames:
                frames.pop()
            break
        det_index, detected = model.detect(boxes, visible, derive_seed(seed, k, _DETECT))
        times["sensing"] = time.perf_counter() - t0
        step = _Step(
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
        removal = remove_box(boxes, pick, **sim_options)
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


# --------------------------------------------------------------------------- many containers


def mean_ci(values, confidence: float = 0.95) -> tuple[float, float, float]:
    """Mean and Student-t confidence interval of the mean.

    Parameters
    ----------
    values : array_like of shape (m,)
        One value per container (independent draws).
    confidence : float in (0, 1), default 0.95

    Returns
    -------
    mean, low, high : float
        ``mean -/+ t_{(1+confidence)/2, m-1} * s / sqrt(m)``; the bounds are NaN
        for fewer than two values, equal to the mean when all values agree.

    Examples
    --------
    >>> mean, low, high = mean_ci([1.0, 2.0, 3.0])
    >>> mean, round(low, 3), round(high, 3)  # 2 -/+ 4.303 * 1 / sqrt(3)
    (2.0, -0.484, 4.484)
    """
    from scipy import stats

    confidence = _real("confidence", confidence, low=0.0, high=1.0, low_open=True)
    if confidence >= 1.0:
        raise InvalidInputError(f"confidence must be below 1; got {confidence}.")
    x = np.asarray(values, dtype=np.float64).reshape(-1)
    if not len(x):
        raise InvalidInputError("mean_ci needs at least one value; got none.")
    mean = float(x.mean())
    if len(x) < 2:
        return mean, math.nan, math.nan
    half = float(stats.t.ppf(0.5 + confidence / 2, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))
    return mean, mean - half, mean + half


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
            and (detection is None or DetectionModel(**_params(r.detection)).label == detection)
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
            key = (DetectionModel(**_params(r.detection)).label, r.policy)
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


def _params(detection: dict) -> dict:
    return {k: v for k, v in detection.items() if k != "name"}


def _scene_task(task: dict):
    from .sim import derive_seed, generate_scene

    return generate_scene(derive_seed(task["seed"], task["container"], 0), **task["scene_options"])


def container_scenes(
    containers: int, *, seed: int = 0, scene_options: dict | None = None, executor=None
) -> list:
    """The seeded containers of :func:`unload_containers`, generated once.

    Container c is ``prsr.sim.generate_scene(derive_seed(seed, c, 0),
    **scene_options)``.  Pass the list to :func:`unload_containers` to unload the
    same containers several times without generating them again.

    Parameters
    ----------
    containers : int >= 1
    seed : int, default 0
    scene_options : dict, optional
        Options of :func:`prsr.sim.generate_scene` (``min_boxes``, ``max_boxes``, ...).
    executor : concurrent.futures.Executor, optional
        Generates the containers in parallel.

    Returns
    -------
    list of prsr.sim.SimulatedScene
    """
    from .sim._options import make_options

    containers = check_positive_int(containers, "containers", minimum=1)
    seed = check_positive_int(seed, "seed", minimum=0)
    scene_options = dict(scene_options or {})
    make_options(scene_options, where="scene_options")  # fail here, not in a worker
    tasks = [
        {"seed": seed, "container": c, "scene_options": scene_options} for c in range(containers)
    ]
    mapper = map if executor is None else executor.map
    return list(mapper(_scene_task, tasks))


_WARM: set = set()
#: The policies that take ``decide_options`` (sampler settings; the recommended
#: maker's switches too, see :class:`prsr.recommended.RecommendedDecisionMaker`).
_TAKES_OPTIONS = ("payoff", "recommended")
_SAMPLER_KEYS = ("num_samples", "num_warmup", "num_chains", "thin", "target_mcse", "max_sweeps")


def _warm_up(policies, classifier, decide_options) -> None:
    """Compile the numba kernels and load the classifier once per process, so that
    a worker's first step is not timed with them (what the benchmark excludes too)."""
    needs = {"payoff", "independent", "recommended"} & set(policies) - _WARM
    if not needs:
        return
    from .decision import decide

    boxes = [Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2)), Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.6))]
    points = np.array([[0.0, 1.8, 0.3], [0.0, 1.8, 0.7]])
    from . import policies as makers

    makers.IndependentDecisionMaker(classifier).choose(boxes, points)
    if {"payoff", "recommended"} & needs:
        decide(np.full((4, 4), 0.2), method="exact")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            options = {k: v for k, v in (decide_options or SAMPLER_OPTIONS).items()}
            options = {k: v for k, v in options.items() if k in _SAMPLER_KEYS}
            decide(np.full((9, 9), 0.2), "mcmc", 0, **options)
    _WARM.update(needs)


def _container_task(task: dict) -> tuple[list, list]:
    """Unload one container with every (policy, detection) of the task."""
    from .exceptions import SimulationError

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
                    seed=task["loop_seed"],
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


def unload_containers(
    containers,
    policies: Sequence[str] = ("payoff",),
    detections: Sequence = ("perfect",),
    *,
    combinations: Sequence | None = None,
    seed: int = 0,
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
    seed : int, default 0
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
    >>> study = unload_containers(2, ["height", "random"], seed=1,
    ...                           scene_options={"min_boxes": 3, "max_boxes": 3,
    ...                                          "resolution": (40, 30)})
    >>> [(row["policy"], row["containers"]) for row in study.summary()]
    [('height', 2), ('random', 2)]
    """
    from .sim import SimulatedScene, derive_seed
    from .sim._options import make_options

    seed = check_positive_int(seed, "seed", minimum=0)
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
        _make_policy(p, None, method, decide_options if p in _TAKES_OPTIONS else {})
    task = {
        "seed": seed,
        "runs": [(p, _params(m.to_dict())) for p, m in runs],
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


def _fmt_ci(triple, digits: int) -> str:
    mean, lo, hi = triple
    if math.isnan(lo):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def format_table(rows: Sequence[dict]) -> str:
    """A Markdown table of :meth:`UnloadStudy.summary` rows.

    Columns: detection, policy, containers, damage (distinct boxes moved), sum of
    their displacements (m), steps, unreachable boxes -- each a mean with its 95 %
    confidence interval in brackets -- and the mean seconds per step.

    Examples
    --------
    >>> row = {"detection": "perfect", "policy": "height", "containers": 2,
    ...        "damage": (1.0, 0.0, 2.0), "displacement_sum": (0.5, 0.1, 0.9),
    ...        "steps": (3.0, 3.0, 3.0), "unreachable": (0.0, 0.0, 0.0),
    ...        "seconds_per_step": (0.25, 0.2, 0.3)}
    >>> format_table([row]).splitlines()[2].split(" | ")[2:5]
    ['2', '1.0 [0.0, 2.0]', '0.50 [0.10, 0.90]']
    """
    lines = [
        "| detection | policy | containers | damage (boxes moved) | displacement sum [m] "
        "| steps | unreachable | s / step |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['detection']} | {r['policy']} | {r['containers']} | "
            f"{_fmt_ci(r['damage'], 1)} | {_fmt_ci(r['displacement_sum'], 2)} | "
            f"{_fmt_ci(r['steps'], 1)} | {_fmt_ci(r['unreachable'], 1)} | "
            f"{r['seconds_per_step'][0]:.2f} |"
        )
    return "\n".join(lines)


def _plain(value):
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


# --------------------------------------------------------------------------- figures


def plot_unloading(result: UnloadResult, steps: Sequence[int] | None = None, *, ncols: int = 4):
    """Frame-by-frame figure of a container being unloaded, seen from the door.

    Each panel shows the boxes (front view: x across, z up; nearer boxes drawn
    over farther ones, one patch per box) before one step: the box about to be
    taken out filled and outlined in red, the boxes that will move in that step
    outlined in orange (outlines drawn on top of every box), boxes moved in
    earlier steps hatched.

    Parameters
    ----------
    result : UnloadResult
        From :func:`unload` with ``record_frames=True``.
    steps : sequence of int, optional
        The steps to draw (default: up to 8 evenly spaced ones and the end).
    ncols : int, default 4

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    if not isinstance(result, UnloadResult) or result.frames is None:
        raise InvalidInputError(
            "plot_unloading needs an UnloadResult made with record_frames=True."
        )
    last = len(result.steps)
    if steps is None:
        steps = sorted({*np.linspace(0, max(last - 1, 0), min(last, 7)).round().astype(int), last})
    steps = [int(s) for s in steps]
    bad = [s for s in steps if not 0 <= s <= last]
    if bad:
        raise InvalidInputError(f"steps must lie in [0, {last}]; got {bad}.")
    ncols = check_positive_int(ncols, "ncols", minimum=1)
    nrows = math.ceil(len(steps) / ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(3.2 * ncols, 3.0 * nrows), squeeze=False, layout="constrained"
    )
    all_boxes = list(result.frames[0].values())
    lo = np.min([b.aabb[:3] for b in all_boxes], axis=0)
    hi = np.max([b.aabb[3:] for b in all_boxes], axis=0)
    for ax, s in zip(axes.ravel(), steps, strict=False):
        frame = result.frames[s]
        record = result.steps[s] if s < last else None
        earlier = {i for r in result.steps[:s] for i in r.moved}
        # painter's order: far (large y) first
        for i, box in sorted(frame.items(), key=lambda kv: -kv[1].position[1]):
            c = box.corners
            # silhouette of the box in the x-z plane: convex hull of its corners
            hull = _hull_2d(c[:, [0, 2]])
            chosen = record is not None and i == record.chosen
            moving = record is not None and i in record.moved
            ax.add_patch(
                Polygon(
                    hull,
                    closed=True,
                    facecolor="tab:red" if chosen else (0.80, 0.65, 0.45),
                    edgecolor="tab:orange" if moving else "0.3",
                    linewidth=2.0 if moving else 0.6,
                    hatch="///" if i in earlier else None,
                )
            )
        # outlines on top, so that boxes in front do not hide the chosen or moving ones
        if record is not None:
            for i, colour in [(m, "tab:orange") for m in record.moved] + [
                (record.chosen, "tab:red")
            ]:
                if i in frame:
                    hull = _hull_2d(frame[i].corners[:, [0, 2]])
                    ring = np.vstack([hull, hull[:1]])
                    ax.plot(ring[:, 0], ring[:, 1], color=colour, linewidth=1.8)
        ax.set_xlim(min(lo[0], -1.2), max(hi[0], 1.2))
        ax.set_ylim(min(lo[2], 0.0) - 0.05, hi[2] + 0.1)
        ax.set_aspect("equal")
        ax.axhline(0.0, color="0.5", linewidth=0.8)
        if record is None:
            title = f"end: {len(frame)} left"
        else:
            title = f"step {s}: take {record.chosen}, {len(record.moved)} move"
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(steps) :]:
        ax.set_visible(False)
    fig.suptitle(
        f"{result.policy}, {DetectionModel(**_params(result.detection)).label}: "
        f"{result.metrics()['damage']} boxes moved in {len(result.steps)} steps",
        fontsize=10,
    )
    return fig


def _hull_2d(points: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull

    return points[ConvexHull(points).vertices]
