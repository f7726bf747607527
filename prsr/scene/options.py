"""Option groups of the simulator (container, layout, physics, sensor, ground truth),
dataclasses validated on construction.

:mod:`prsr.scene.simulation_options` gathers them into one :class:`SimulationOptions`
and turns flat keyword arguments into it (:func:`make_options`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .._moved import moved_names
from ..exceptions import InvalidInputError
from ._option_fields import (
    OptionGroup,
    check_flag,
    check_integer,
    check_number,
    check_vector,
)

# Names this module held before issue 12 split it (``prsr.sim._options.X`` too).
_MOVED = {
    name: "prsr.scene.simulation_options"
    for name in ("SimulationOptions", "make_options", "valid_option_names", "with_labeller")
}

__getattr__ = moved_names(__name__, _MOVED)


#: Metres: no container, trailer or hold the simulator models is larger in any extent
#: (a 53-ft trailer is 16.2 m long); a larger one is a typo or another unit.
MAX_CONTAINER_EXTENT = 100.0

#: Simulated seconds: the longest removal test (the default is 1 s; a test ends early
#: once nothing moves, but a scene that never settles runs the whole duration).
MAX_TEST_DURATION = 60.0


@dataclass(frozen=True)
class Container(OptionGroup):
    """The container's interior, open at the door (y = 0).

    Interior: x in [-width/2, width/2], y in [0, length] (back wall at y = length),
    z in [0, height] with the floor top at z = 0.  Defaults: a 20-ft ISO container's
    inside width and height; a 4 m deep section: 40 cartons stacked against the
    back wall, with room in front for cartons that topple while settling.

    >>> Container().width
    2.35
    """

    width: float = 2.35
    height: float = 2.39
    length: float = 4.0
    wall_thickness: float = 0.1

    def __post_init__(self):
        o, high = "Container", MAX_CONTAINER_EXTENT
        for name in ("width", "height", "length", "wall_thickness"):
            value = check_number(o, name, getattr(self, name), low=0, low_open=True, high=high)
            object.__setattr__(self, name, value)

    @property
    def bounds(self) -> tuple[float, float, float, float, float, float]:
        """Interior bounds (xmin, ymin, zmin, xmax, ymax, zmax)."""
        w = self.width / 2
        return (-w, 0.0, 0.0, w, self.length, self.height)


DEFAULT_BOX_TYPES = (((0.6, 0.4, 0.4), 10.0), ((0.4, 0.3, 0.3), 5.0))


@dataclass(frozen=True)
class LayoutOptions(OptionGroup):
    """How :func:`prsr.sim.generate_scene` draws a random stack.

    Parameters
    ----------
    min_boxes, max_boxes : int
        The number of boxes is drawn uniformly in [min_boxes, max_boxes]
        (the paper's protocol: 30 to 40).
    box_types : sequence of ((sx, sy, sz), mass)
        Carton sizes (m) and masses (kg), drawn with equal probability.
    tip_probability : float
        Probability that a carton is spawned lying on another face (rotated 90
        degrees about its x or y axis) instead of upright.
    yaw_jitter : float
        Standard deviation (radians) of the random yaw added to the 0 / 90 degree
        yaw of each carton.
    depth_scale : float
        Standard deviation (m) of the half-normal distance from the back wall at
        which a carton is dropped.
    placement_candidates : int
        Each carton is dropped at the lowest of this many random spots (more:
        denser, flatter stacks).
    spawn_gap : float
        Vertical gap (m) left below each spawned carton, so that no two spawn
        volumes overlap.
    max_attempts : int
        A scene that does not settle, loses a carton out of the container or whose
        control test moves is redrawn with a derived seed up to this many times,
        then :class:`prsr.exceptions.SimulationError` is raised.
    """

    min_boxes: int = 30
    max_boxes: int = 40
    box_types: tuple = DEFAULT_BOX_TYPES
    tip_probability: float = 0.2
    yaw_jitter: float = 0.05
    depth_scale: float = 0.8
    placement_candidates: int = 4
    spawn_gap: float = 0.005
    max_attempts: int = 5

    def __post_init__(self):
        o = "LayoutOptions"
        object.__setattr__(self, "min_boxes", check_integer(o, "min_boxes", self.min_boxes, low=1))
        object.__setattr__(self, "max_boxes", check_integer(o, "max_boxes", self.max_boxes, low=1))
        if self.max_boxes < self.min_boxes:
            raise InvalidInputError(
                f"LayoutOptions.max_boxes must be >= min_boxes; got min_boxes={self.min_boxes}, "
                f"max_boxes={self.max_boxes}."
            )
        types = []
        try:
            items = list(self.box_types)
        except TypeError:
            items = None
        if not items:
            raise InvalidInputError(
                f"{o}.box_types must be a non-empty list of ((sx, sy, sz), mass); "
                f"got {self.box_types!r}."
            )
        for k, item in enumerate(items):
            try:
                size, mass = item
            except (TypeError, ValueError):
                raise InvalidInputError(
                    f"{o}.box_types[{k}] must be a pair ((sx, sy, sz), mass); got {item!r}."
                ) from None
            size = check_vector(o, f"box_types[{k}] size", size, 3, low=0, low_open=True)
            mass = check_number(o, f"box_types[{k}] mass", mass, low=0, low_open=True)
            types.append((size, mass))
        object.__setattr__(self, "box_types", tuple(types))
        for name in ("tip_probability",):
            object.__setattr__(
                self, name, check_number(o, name, getattr(self, name), low=0, high=1)
            )
        for name in ("yaw_jitter", "depth_scale", "spawn_gap"):
            object.__setattr__(self, name, check_number(o, name, getattr(self, name), low=0))
        for name in ("placement_candidates", "max_attempts"):
            object.__setattr__(self, name, check_integer(o, name, getattr(self, name), low=1))


@dataclass(frozen=True)
class PhysicsOptions(OptionGroup):
    """The physics engine and the settled test.

    A world is *settled* when, over each of ``settle_windows`` consecutive windows of
    ``settle_steps`` time steps, every box's centre moved less than ``linear_tol``
    times the window's duration and it turned less than ``angular_tol`` times the
    duration (mean speeds below the tolerances); a world not settled after
    ``max_settle_time`` simulated seconds fails.

    Parameters
    ----------
    time_step : float
        Fixed time step (s).
    solver_iterations : int
        Constraint-solver iterations per step.
    friction, restitution : float
        Coefficients of every box and wall (cardboard on cardboard).
    linear_tol, angular_tol : float
        Settled-test mean speeds (m/s, rad/s).
    settle_steps : int
        Steps in one window of the settled test.
    settle_windows : int
        Consecutive calm windows that make a world settled.
    max_settle_time : float
        Simulated seconds before settling is declared failed.
    overlap_tolerance : float
        Largest interpenetration (m) accepted between given boxes, or between a box
        and the container (floor, walls).
    separate : bool
        Given boxes that interpenetrate are pushed apart (translation only) before
        settling instead of refused; how far each moved is reported.
    max_separation : float
        Largest translation (m) ``separate`` may apply to a box.
    """

    time_step: float = 1.0 / 240.0
    solver_iterations: int = 50
    friction: float = 0.5
    restitution: float = 0.0
    linear_tol: float = 0.005
    angular_tol: float = 0.02
    settle_steps: int = 30
    settle_windows: int = 2
    max_settle_time: float = 10.0
    overlap_tolerance: float = 0.005
    separate: bool = False
    max_separation: float = 0.05

    def __post_init__(self):
        o = "PhysicsOptions"
        for name in ("time_step", "linear_tol", "angular_tol", "max_settle_time"):
            object.__setattr__(
                self, name, check_number(o, name, getattr(self, name), low=0, low_open=True)
            )
        for name in ("friction", "restitution", "overlap_tolerance", "max_separation"):
            object.__setattr__(self, name, check_number(o, name, getattr(self, name), low=0))
        if self.time_step > 0.05:
            raise InvalidInputError(f"{o}.time_step must be <= 0.05 s; got {self.time_step}.")
        for name in ("solver_iterations", "settle_steps", "settle_windows"):
            object.__setattr__(self, name, check_integer(o, name, getattr(self, name), low=1))
        check_flag(o, "separate", self.separate)


@dataclass(frozen=True)
class SensorOptions(OptionGroup):
    """The range sensor at the door; defaults mimic a Microsoft Kinect (v1).

    The camera sits at ``camera_position`` looking along +y, turned by
    ``camera_yaw`` degrees about +z (positive: towards -x) and tilted by
    ``camera_pitch`` degrees (negative: down).  One ray per pixel of a ``resolution``
    (columns, rows) image spanning ``fov`` (horizontal, vertical) degrees; hits
    closer than ``min_range`` or beyond ``max_range`` are dropped.  A box is
    detectable when at least ``min_points`` points lie on it.  ``ray_threads`` is
    passed to pybullet's ``rayTestBatch`` (1: one core, 0: Bullet decides).

    With ``noise=True`` each point gets the Kinect noise of Nguyen et al. (2012):
    axial (along the optical axis) standard deviation
    :math:`\\sigma_z = 0.0012 + 0.0019 (z - 0.4)^2` m at depth z, and lateral
    standard deviation :math:`\\sigma_L = (0.8 + 0.035\\,\\theta / (\\pi/2 - \\theta))`
    pixels of the Kinect's ``noise_focal_length`` (585 px) at incidence angle
    :math:`\\theta`, clipped at 80 degrees.

    References
    ----------
    C. V. Nguyen, S. Izadi, D. Lovell, "Modeling Kinect Sensor Noise for Improved
    3D Reconstruction and Tracking", 3DIMPVT 2012, pp. 524-530.
    """

    camera_position: tuple = (0.0, -0.3, 1.2)
    camera_yaw: float = 0.0
    camera_pitch: float = -5.0
    resolution: tuple = (160, 120)
    fov: tuple = (57.0, 43.0)
    min_range: float = 0.4
    max_range: float = 5.0
    noise: bool = True
    noise_focal_length: float = 585.0
    ray_threads: int = 1
    min_points: int = 1

    def __post_init__(self):
        o = "SensorOptions"
        object.__setattr__(
            self, "camera_position", check_vector(o, "camera_position", self.camera_position, 3)
        )
        object.__setattr__(
            self, "camera_yaw", check_number(o, "camera_yaw", self.camera_yaw, low=-180, high=180)
        )
        object.__setattr__(
            self,
            "camera_pitch",
            check_number(o, "camera_pitch", self.camera_pitch, low=-89, high=89),
        )
        res = self.resolution
        try:
            res = tuple(res)
        except TypeError:
            res = ()
        if len(res) != 2:
            raise InvalidInputError(
                f"{o}.resolution must be (columns, rows); got {self.resolution!r}."
            )
        res = tuple(check_integer(o, "resolution", v, low=1) for v in res)
        if res[0] * res[1] > 2048 * 2048:  # measured: 20 s and 1 GB for one such scan
            raise InvalidInputError(
                f"{o}.resolution {res[0]}x{res[1]} casts {res[0] * res[1]:,} rays per scan; at "
                f"most 2048 x 2048 = {2048 * 2048:,} (a Kinect v1's depth image is 640x480)."
            )
        object.__setattr__(self, "resolution", res)
        fov = check_vector(o, "fov", self.fov, 2, low=0, low_open=True)
        if max(fov) >= 170:
            raise InvalidInputError(f"{o}.fov must be below 170 degrees; got {fov}.")
        object.__setattr__(self, "fov", fov)
        object.__setattr__(self, "min_range", check_number(o, "min_range", self.min_range, low=0))
        object.__setattr__(
            self, "max_range", check_number(o, "max_range", self.max_range, low=0, low_open=True)
        )
        if self.max_range <= self.min_range:
            raise InvalidInputError(
                f"{o}.max_range must exceed min_range; got min_range={self.min_range}, "
                f"max_range={self.max_range}."
            )
        check_flag(o, "noise", self.noise)
        object.__setattr__(
            self,
            "noise_focal_length",
            check_number(o, "noise_focal_length", self.noise_focal_length, low=0, low_open=True),
        )
        object.__setattr__(
            self, "ray_threads", check_integer(o, "ray_threads", self.ray_threads, low=0)
        )
        object.__setattr__(
            self, "min_points", check_integer(o, "min_points", self.min_points, low=1)
        )


LABELLERS = ("contact", "removal")
# the rule of every file written before the labeller was recorded
LEGACY_LABELLER = "removal"


@dataclass(frozen=True)
class GroundTruthOptions(OptionGroup):
    """How support relations are labelled: removal tests and resting contact forces.

    A removal test: from the settled state, box X is removed in a fresh world and
    the rest is simulated for ``duration`` seconds; a box Y whose centre moved more
    than ``position_threshold`` metres or which turned more than
    ``rotation_threshold`` degrees has moved.  A control test (nothing removed) must
    move no box by half those thresholds, else the scene is refused.  ``labeller``
    says how these tests and the resting contact forces make the labels.

    Parameters
    ----------
    duration : float
        Simulated seconds T of each removal test.
    position_threshold : float
        Displacement (m) above which a box has moved.
    rotation_threshold : float
        Rotation (degrees) above which a box has moved.
    control_test : bool
        Run the control test (recommended).
    early_stop : bool
        End a test before ``duration`` once the world passes the settled test of
        :class:`PhysicsOptions` (nothing moves any more).  With the defaults, a box
        accelerating from rest so slowly that the test passes would move less than
        the thresholds within ``duration`` too (argument and measured agreement in
        ``docs/simulation.md``).
    labeller : str
        The labelling rule (recorded in every scene file and data set manifest):

        - ``"removal"`` (the default before issue 13): one removal test per box X;
          ``support[X, Y]`` when Y moved beyond the thresholds (the paper's test
          taken literally; not transitive, and it labels knock-on impacts and
          contact release as support);
        - ``"contact"`` (the default): X *directly* supports Y when, in the resting
          state (the control test's world), the contact force of X on Y carries at least
          ``support_fraction`` of Y's weight upwards, or when it pushes Y sideways
          by ``push_fraction`` of its weight and, in the removal test of X, Y moves
          beyond the thresholds (a box leaning on X), unless Y holds X up (a box
          resting on Y pins it rather than supports it);
          ``support`` is the transitive closure of direct support.
    support_fraction : float
        In (0, 1]: the share of a box's weight a contact must carry upwards to count
        as direct support under ``labeller="contact"``.
    push_fraction : float
        In (0, 1]: the sideways push, as a share of the pushed box's weight, above
        which ``labeller="contact"`` checks a contact by a removal test.
    """

    duration: float = 1.0
    position_threshold: float = 0.02
    rotation_threshold: float = 5.0
    control_test: bool = True
    early_stop: bool = True
    labeller: str = "contact"
    support_fraction: float = 0.05
    push_fraction: float = 0.02

    def __post_init__(self):
        o = "GroundTruthOptions"
        # a box that moves a metre has moved; past half a turn every rotation is less
        highs = {
            "duration": MAX_TEST_DURATION,
            "position_threshold": 1.0,
            "rotation_threshold": 180.0,
        }
        for name in ("duration", "position_threshold", "rotation_threshold"):
            value = check_number(
                o, name, getattr(self, name), low=0, low_open=True, high=highs.get(name)
            )
            object.__setattr__(self, name, value)
        check_flag(o, "control_test", self.control_test)
        check_flag(o, "early_stop", self.early_stop)
        if not isinstance(self.labeller, str) or self.labeller not in LABELLERS:
            raise InvalidInputError(
                f"{o}.labeller must be one of {', '.join(map(repr, LABELLERS))}; "
                f"got {self.labeller!r}."
            )
        for name in ("support_fraction", "push_fraction"):
            object.__setattr__(
                self, name, check_number(o, name, getattr(self, name), low=0, low_open=True, high=1)
            )
