"""What an unloading run records: one :class:`StepRecord` per step and the run's
:class:`UnloadResult` with its per-container metrics."""

from __future__ import annotations

from dataclasses import dataclass

from ._names import STAGES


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
    settled : bool
        Whether the rest settled within ``max_settle_time`` after the removal; if not,
        the next step starts from the state reached then.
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
    settled: bool = True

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
            "settled": self.settled,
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
