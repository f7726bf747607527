"""The paper's two experiments rebuilt (section V.B): the simulated one (Fig. 4,
:func:`simulated_experiment`) and the real configuration of Fig. 6, rebuilt in
simulation (:func:`real_configuration`, :func:`real_configuration_experiment`).

References
----------
.. [1] R. Mojtahedzadeh, A. Bouguerra, E. Schaffernicht, A. J. Lilienthal,
   "Probabilistic Relational Scene Representation and Decision Making Under
   Incomplete Information for Robotic Manipulation Tasks", ICRA 2014, Section V.B.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from ..exceptions import InvalidInputError
from ..policies import (
    _check_boxes,
)
from ..scene.geometry import Box
from ..scene.incomplete import count_incomplete_sets, draw_sets
from .evaluation import Evaluation, default_makers
from .isets import evaluate_sets, sets_from_scene

#: The paper's numbers (section V.B.2, Fig. 6c): share of correct selections by the
#: SVM+payoff maker per set size r, and the worst-case MSE(cost) of both makers.
PAPER_REAL = {
    "correct_rate": {3: 0.905, 4: 0.81, 5: 0.62},
    "worst_mse": {"SVM+payoff": 0.5, "random": 3.5},
}


#: The four carton sizes (m) and masses (kg) of the rebuilt real configuration.
REAL_BOX_TYPES = (
    ((0.60, 0.40, 0.40), 10.0),
    ((0.40, 0.30, 0.30), 5.0),
    ((0.50, 0.35, 0.25), 6.0),
    ((0.30, 0.25, 0.20), 3.0),
)


#: The mock-up container and the sensor looking into it (simulator options).
MOCKUP_OPTIONS = {
    "width": 2.0,
    "height": 1.3,
    "length": 1.5,
    "camera_position": (0.0, -0.5, 1.0),
    "camera_pitch": -25.0,
}


#: Layout of the training configurations of the real-configuration classifier:
#: 10 to 20 cartons of the four sizes, dropped near the back of the mock-up.
REAL_TRAINING_LAYOUT = {
    "min_boxes": 10,
    "max_boxes": 20,
    "box_types": REAL_BOX_TYPES,
    "depth_scale": 0.3,
}


# (type, centre (m), extrinsic z-y-x Euler angles (degrees)) of the seven cartons.
_REAL_PILE = (
    (0, (-0.450, 1.297, 0.200), (0.0, 0.0, 0.0)),  # 1: floor, left, at the back wall
    (0, (0.300, 1.297, 0.200), (0.0, 0.0, 0.0)),  # 2: floor, right, at the back wall
    (2, (-0.075, 1.322, 0.525), (0.0, 0.0, 0.0)),  # 3: bridging 1 and 2
    (1, (-0.100, 1.347, 0.800), (0.0, 0.0, 0.0)),  # 4: on the bridge
    (1, (-0.500, 0.927, 0.150), (0.0, 0.0, 0.0)),  # 5: floor, in front of 1
    (3, (0.777, 1.300, 0.176), (0.0, 44.1, 0.0)),  # 6: on end, leaning on 2's side
    (2, (-0.500, 0.982, 0.495), (90.0, 0.0, 17.6)),  # 7: tilted, resting on 5 and 1
)


def real_configuration() -> list:
    """The seven cartons of the rebuilt real configuration (after the paper's Fig. 6a).

    Four carton sizes (:data:`REAL_BOX_TYPES`) in the mock-up container of
    :data:`MOCKUP_OPTIONS`, not a neat grid: two cartons on the floor with a
    third bridging them and a fourth on the bridge, a carton standing on end and
    leaning on the side of another, and a carton lying tilted with its back on one
    carton and its front on a lower one.  The poses are at rest (as registered from
    a scan); :func:`real_configuration_scene` settles, scans and labels them.

    Returns
    -------
    list of Box, length 7

    Examples
    --------
    >>> boxes = real_configuration()
    >>> len(boxes), len({b.size for b in boxes})
    (7, 4)
    """
    from scipy.spatial.transform import Rotation

    boxes = []
    for kind, centre, euler in _REAL_PILE:
        size, mass = REAL_BOX_TYPES[kind]
        q = Rotation.from_euler("zyx", euler, degrees=True).as_quat()
        boxes.append(Box(size=size, position=centre, orientation=tuple(q), mass=mass))
    return boxes


def real_configuration_scene(seed: int = 0):
    """The rebuilt real configuration, settled, scanned and labelled (default labeller).

    Parameters
    ----------
    seed : int, default 0
        Seed of the sensor noise.

    Returns
    -------
    prsr.sim.SimulatedScene
    """
    from ..sim import simulate_configuration

    return simulate_configuration(real_configuration(), seed=seed, **MOCKUP_OPTIONS)


def simulated_experiment(
    scenes: Sequence,
    classifier=None,
    *,
    num_sets: int = 493,
    set_size: int = 5,
    random_state=0,
    progress=None,
) -> Evaluation:
    """The paper's simulated evaluation (section V.B.1, Fig. 4).

    ``num_sets`` incomplete sets of ``set_size`` detected boxes, spread evenly over
    the test scenes (configurations never used to train ``classifier``), scored for
    every default decision maker.

    Parameters
    ----------
    scenes : sequence of prsr.sim.SimulatedScene
        Test configurations.
    classifier : fitted classifier, optional
        None: the default model.
    num_sets, set_size : int
        The paper: 493 sets of 5 boxes.
    random_state : int, default 0
        Seeds the set draws and the random decision maker.
    progress : callable, optional
        Wraps the iterator over sets.

    Returns
    -------
    Evaluation
    """
    from .._validation import check_positive_int, check_random_state

    num_sets = check_positive_int(num_sets, "num_sets")
    scenes = list(scenes)
    if not scenes:
        raise InvalidInputError("scenes is empty: give the test configurations.")
    rng = check_random_state(random_state)
    # Sets spread evenly; scenes with few detectable boxes hold fewer distinct sets, so
    # the others give more until num_sets are drawn.
    seed = int(rng.integers(2**63 - 1))
    per_scene = math.ceil(num_sets / len(scenes))
    while True:
        draws = check_random_state(seed)
        picks = [draw_sets(scene, set_size, per_scene, draws) for scene in scenes]
        total = sum(len(p) for p in picks)
        capacity = sum(count_incomplete_sets(scene, set_size) for scene in scenes)
        if total >= num_sets or total >= capacity:
            break
        per_scene += 1
    if total < num_sets:
        raise InvalidInputError(
            f"the {len(scenes)} scenes hold only {total} distinct sets of {set_size} "
            f"detectable boxes; num_sets = {num_sets}. Give more scenes."
        )
    # keep num_sets: round-robin over the scenes (every scene's first sets first)
    ranked = []
    for scene, p in zip(scenes, picks):
        for rank, one in enumerate(sets_from_scene(scene, p, scene_id=scene.seed)):
            ranked.append((rank, len(ranked), one))
    keep = sorted(ranked, key=lambda t: (t[0], t[1]))[:num_sets]
    sets = [one for _, _, one in sorted(keep, key=lambda t: t[1])]
    makers = default_makers(classifier, random_state=rng)
    return evaluate_sets(sets, makers, random_state=rng, progress=progress)


def registration_errors(boxes, position_sigma: float, yaw_sigma: float, random_state=None):
    """The boxes as a registration from a real scan might give them: poses with errors.

    Each centre moves by a Gaussian of ``position_sigma`` metres along every axis
    and each box turns about the vertical by a Gaussian of ``yaw_sigma`` degrees;
    sizes are kept.  Models the cuboid fitting of the paper's Fig. 6b, which the
    simulated pile does not have.

    Parameters
    ----------
    boxes : sequence of Box
    position_sigma : float
        Standard deviation (m) of the centre error per axis.
    yaw_sigma : float
        Standard deviation (degrees) of the yaw error.
    random_state : None, int or numpy.random.Generator

    Returns
    -------
    list of Box

    Examples
    --------
    >>> b = [Box((0.4, 0.4, 0.4), (0.0, 1.0, 0.2))]
    >>> registration_errors(b, 0.0, 0.0, random_state=0)[0].position == b[0].position
    True
    """
    from scipy.spatial.transform import Rotation

    from .._validation import check_random_state

    for name, value in (("position_sigma", position_sigma), ("yaw_sigma", yaw_sigma)):
        if not (np.isfinite(value) and value >= 0):
            raise InvalidInputError(f"{name} must be a finite number >= 0; got {value!r}.")
    rng = check_random_state(random_state)
    out = []
    for b in _check_boxes(boxes):
        shift = rng.normal(0.0, position_sigma, 3) if position_sigma > 0 else np.zeros(3)
        yaw = rng.normal(0.0, yaw_sigma) if yaw_sigma > 0 else 0.0
        q = Rotation.from_euler("z", yaw, degrees=True) * Rotation.from_quat(b.orientation)
        out.append(
            b.moved(position=tuple(np.add(b.position, shift)), orientation=tuple(q.as_quat()))
        )
    return out


def real_configuration_experiment(
    scene,
    classifier,
    *,
    sizes: Sequence[int] = (3, 4, 5),
    registration_noise: tuple[float, float] = (0.0, 0.0),
    random_state=0,
) -> dict[int, Evaluation]:
    """The paper's real-configuration experiment (section V.B.2, Fig. 6c), rebuilt.

    Every incomplete set of r boxes of the configuration, for each r in ``sizes``.

    Parameters
    ----------
    scene : prsr.sim.SimulatedScene
        The configuration (:func:`real_configuration_scene`).
    classifier : fitted classifier
        Trained on configurations of the same box sizes (:func:`train_classifier`).
    sizes : sequence of int, default (3, 4, 5)
    registration_noise : (float, float), default (0, 0)
        Position (m) and yaw (degrees) standard deviations of the pose errors the
        decision makers see (:func:`registration_errors`, one draw for all sets, as
        one registration of one scan); the ground truth stays that of the true poses.
    random_state : int, default 0
        Seeds the random decision maker and the registration errors.

    Returns
    -------
    dict of int to Evaluation
    """
    from types import SimpleNamespace

    from .._validation import check_random_state

    rng = check_random_state(random_state)
    n = len(scene.boxes)
    if any(registration_noise):
        seen = registration_errors(scene.boxes, *registration_noise, random_state=rng)
        scene = SimpleNamespace(
            boxes=seen, points=scene.points, support=scene.support, seed=scene.seed
        )
    out = {}
    for r in sizes:
        if not 1 <= int(r) <= n:
            raise InvalidInputError(f"set sizes must lie in 1..{n}; got {r}.")
        sets = sets_from_scene(scene, itertools.combinations(range(n), int(r)), scene.seed)
        out[int(r)] = evaluate_sets(sets, default_makers(classifier, rng), random_state=rng)
    return out
