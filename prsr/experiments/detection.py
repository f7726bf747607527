"""Detection models of the unloading loop: which visible boxes a detector reports, and how
far off their poses and sizes are (:class:`DetectionModel`, :func:`detection_model`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .._validation import check_random_state
from ..exceptions import InvalidInputError
from ..scene.geometry import Box
from ._checks import real_in_range
from ._names import DETECTIONS

#: Defaults of the named detection models (rate: share of visible boxes detected;
#: noise: standard deviations of position (m), yaw (degrees) and size (m) errors).
DEFAULT_RATE = 0.5


DEFAULT_POS_NOISE = 0.02


DEFAULT_YAW_NOISE = 3.0


DEFAULT_SIZE_NOISE = 0.01


#: A noisy detected size is clipped at this many metres (a detector never reports
#: a flat or negative box).
MIN_DETECTED_SIZE = 0.01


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
        object.__setattr__(
            self, "rate", real_in_range("rate", self.rate, low=0.0, high=1.0, low_open=True)
        )
        for name in ("pos_noise", "yaw_noise", "size_noise"):
            object.__setattr__(self, name, real_in_range(name, getattr(self, name), low=0.0))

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
    if not isinstance(name, str) or name not in DETECTIONS:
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


def detection_params(detection: dict) -> dict:
    """The :class:`DetectionModel` arguments of a recorded detection (its dict less ``name``)."""
    return {k: v for k, v in detection.items() if k != "name"}
