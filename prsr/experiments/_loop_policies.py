"""The policies of the unloading loop (private): one step's state, its stage timer, and
the decision makers of :mod:`prsr.policies` wrapped so that the loop times each stage."""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from ..decision import AUTO_EXACT_MAX_N, policies
from ..decision.memory import DetectionMemory
from ..exceptions import ConvergenceWarning, InvalidInputError
from ..sim import removal_test
from ..sim.detected import DetectedRemovalCheck
from ._names import POLICIES

#: Sampler options of the payoff policy in the loop when none are given (the recommended
#: ones get the same from :func:`prsr.policies.recommended`): 500
#: kept draws per chain instead of :func:`prsr.sample_posterior`'s 4000 (its
#: adaptive thinning, R-hat and MCSE checks still apply).  The decision needs the
#: argmin of the expected costs only; ``benchmarks/bench_unload.py`` measures how
#: often it picks the box the default draws pick, and every step records whether
#: the sampler converged.
SAMPLER_OPTIONS = {"num_samples": 500}


@dataclass
class Step:
    """What a policy sees at one step (private)."""

    boxes: list  # true current boxes
    detected_index: np.ndarray  # indices into boxes
    detected: list  # detected (possibly noisy) boxes
    points: np.ndarray
    random_state: int
    sim_options: dict
    times: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    choosable: int | None = None  # the first boxes of detected that may be chosen


def timed(step: Step, stage: str, fn, *args, **kwargs):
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

    def choose(self, step: Step) -> int:

        maker = self.maker
        if self.large is not None and len(step.detected) > AUTO_EXACT_MAX_N:
            maker = self.large
        P = timed(step, "features", maker.probabilities, step.detected, step.points)
        # the recommended maker also reads the boxes' geometry and the cloud
        scene = {}
        if self.name.startswith("recommended"):
            bounds = step.sim_options["container"].bounds
            scene = {"boxes": step.detected, "points": step.points, "bounds": bounds}
            if step.choosable is not None:
                scene["choosable"] = step.choosable
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConvergenceWarning)
            choice = timed(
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

    def choose(self, step: Step) -> int:
        choice = timed(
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

    def choose(self, step: Step) -> int:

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

        k, cost, tested = timed(step, "inference", search)
        step.info.update(method="removal tests", expected_cost=float(cost), tested=tested)
        return k


class _TimedCheck:
    """The removal check of the recommended policy; what it saw goes to the step's info,
    its time to the step's "decision" stage (out of "inference", which encloses it)."""

    def __init__(self, check):
        self.check, self.step, self.seconds = check, None, 0.0

    def __call__(self, boxes, candidates, *, random_state=None, **phantoms):
        t0 = time.perf_counter()
        out = self.check(boxes, candidates, random_state=random_state, **phantoms)
        self.seconds += time.perf_counter() - t0
        if self.step is not None:
            info = self.step.info
            info["physics_tested"] = len(candidates)
            if "phantoms" in phantoms:
                info["phantoms"] = len(phantoms["phantoms"])
                info["phantom_cartons"] = float(np.sum(phantoms["phantom_weights"]))
            # detected-set indices of the tested boxes and what the check saw move
            info["physics_movers"] = {
                str(int(c)): float(m) for c, m in zip(candidates, np.asarray(out), strict=True)
            }
        return out


class _MemoryPolicy:
    """A recommended policy that also reads the boxes it detected at earlier steps and
    the cloud still shows in place (:class:`prsr.decision.memory.DetectionMemory`), as
    context: it chooses among the current detections."""

    def __init__(self, inner):
        self.inner, self.name = inner, inner.name
        self.memory = DetectionMemory()

    def choose(self, step: Step) -> int:
        recalled = timed(step, "features", self.memory.recall, step.detected, step.points)
        now = len(step.detected)
        k = self.inner.choose(replace(step, detected=list(step.detected) + recalled, choosable=now))
        step.info["recalled"] = len(recalled)
        self.memory.forget(step.detected[k])
        return k


class _RecommendedPolicy(_MakerPolicy):
    """The recommended maker with the removal check on the detected boxes (timed)."""

    def __init__(self, name, maker, check: _TimedCheck):
        super().__init__(name, maker)
        self.check = check

    def choose(self, step: Step) -> int:
        self.check.step, self.check.seconds = step, 0.0
        try:
            return super().choose(step)
        finally:
            self.check.step = None
            spent = self.check.seconds
            step.times["inference"] = step.times.get("inference", 0.0) - spent
            step.times["decision"] = step.times.get("decision", 0.0) + spent


def _recommended(name, classifier, method, options, sim_options, detection):
    """The loop's recommended policy ``name`` (with or without the removal check)."""
    # prsr.policies.recommended: the shipped maker, its 500 draws per chain included
    if name == "recommended-nophysics":
        maker = policies.recommended(classifier, physics=False, method=method, **options)
        return _MakerPolicy(name, maker)
    sim = sim_options or {}
    settings = {k: sim[k] for k in ("container", "physics", "ground_truth") if k in sim}
    if detection is not None:
        for k in ("pos_noise", "yaw_noise", "size_noise"):
            settings[k] = getattr(detection, k)
    check = _TimedCheck(DetectedRemovalCheck(**settings))
    maker = policies.recommended(classifier, method=method, removal_check=check, **options)
    return _RecommendedPolicy(name, maker, check)


def make_policy(
    name: str, classifier, method: str, decide_options: dict, sim_options=None, detection=None
):
    """The loop's policy ``name``; the recommended one's removal check runs in the scene's
    container with its physics and thresholds, and draws poses under ``detection``'s
    noise (a :class:`prsr.experiments.detection.DetectionModel`; None: noise-free)."""

    if not isinstance(name, str) or name not in POLICIES:
        raise InvalidInputError(f"policy must be one of {', '.join(POLICIES)}; got {name!r}.")
    options = dict(decide_options or {})
    memory = options.pop("memory", False)
    if not isinstance(memory, bool) or (memory and not name.startswith("recommended")):
        raise InvalidInputError(
            f"memory must be True or False, for the recommended policies only; got "
            f"memory={memory!r} with policy={name!r}."
        )
    if name.startswith("recommended"):
        policy = _recommended(name, classifier, method, options, sim_options, detection)
        return _MemoryPolicy(policy) if memory else policy
    if options and name != "payoff":
        raise InvalidInputError(
            f"sampler options {sorted(options)} apply to policy 'payoff' only; got policy={name!r}."
        )
    if name == "payoff":
        if method not in ("auto", "exact", "mcmc"):
            raise InvalidInputError(f"method must be one of auto, exact, mcmc; got {method!r}.")
        if method == "exact":
            if options:
                raise InvalidInputError(
                    f"sampler options {sorted(options)} apply to method 'mcmc' or "
                    "'auto'; got method='exact'."
                )
            return _MakerPolicy(name, policies.PayoffDecisionMaker(classifier, "exact"))
        options = options or dict(SAMPLER_OPTIONS)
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
