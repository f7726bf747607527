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
from types import SimpleNamespace

import numpy as np
from scipy.spatial.transform import Rotation

from .._validation import check_positive_int, check_random_state, seed_alias
from ..exceptions import InvalidInputError
from ..scene.geometry import Box, check_boxes
from ..scene.incomplete import check_protocol, count_incomplete_sets, draw_sets
from ..sim import simulate_configuration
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

    boxes = []
    for kind, centre, euler in _REAL_PILE:
        size, mass = REAL_BOX_TYPES[kind]
        q = Rotation.from_euler("zyx", euler, degrees=True).as_quat()
        boxes.append(Box(size=size, position=centre, orientation=tuple(q), mass=mass))
    return boxes


@seed_alias
def real_configuration_scene(random_state=0):
    """The rebuilt real configuration, settled, scanned and labelled (default labeller).

    Parameters
    ----------
    random_state : int or numpy.random.Generator, default 0
        Seed of the sensor noise, as in :func:`prsr.sim.simulate_configuration`
        (``seed=`` is a deprecated alias).

    Returns
    -------
    prsr.sim.SimulatedScene
    """

    return simulate_configuration(real_configuration(), random_state=random_state, **MOCKUP_OPTIONS)


def simulated_experiment(
    scenes: Sequence,
    classifier=None,
    *,
    num_sets: int = 493,
    set_size: int = 5,
    protocol: str = "random",
    random_state=0,
    progress=None,
    extra_makers=None,
) -> Evaluation:
    """The paper's simulated evaluation (section V.B.1, Fig. 4).

    ``num_sets`` incomplete sets of ``set_size`` detected boxes, spread evenly over
    the test scenes (configurations never used to train ``classifier``), scored for
    every default decision maker.  ``protocol`` chooses random sets (the paper's) or
    local ones (:func:`prsr.scene.incomplete.draw_sets`).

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
    extra_makers : dict of str to DecisionMaker, optional
        Evaluated after the default makers in every set (e.g.
        :func:`prsr.experiments.evaluation.recommended_makers`).  The sets and the
        default makers' choices do not depend on them as long as they draw no random
        numbers (exact inference).

    Returns
    -------
    Evaluation
    """

    num_sets = check_positive_int(num_sets, "num_sets")
    check_protocol(protocol)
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
        picks = [draw_sets(scene, set_size, per_scene, draws, protocol) for scene in scenes]
        total = sum(len(p) for p in picks)
        capacity = sum(count_incomplete_sets(scene, set_size, protocol) for scene in scenes)
        if total >= num_sets or total >= capacity:
            break
        per_scene += 1
    if total < num_sets:
        raise InvalidInputError(
            f"the {len(scenes)} scenes hold only {total} distinct {protocol} sets of "
            f"{set_size} detectable boxes; num_sets = {num_sets}. Give more scenes."
        )
    # keep num_sets: round-robin over the scenes (every scene's first sets first)
    ranked = []
    for scene, p in zip(scenes, picks):
        for rank, one in enumerate(sets_from_scene(scene, p, scene_id=scene.seed)):
            ranked.append((rank, len(ranked), one))
    keep = sorted(ranked, key=lambda t: (t[0], t[1]))[:num_sets]
    sets = [one for _, _, one in sorted(keep, key=lambda t: t[1])]
    makers = default_makers(classifier, random_state=rng)
    for name, maker in dict(extra_makers or {}).items():
        if name in makers:
            raise InvalidInputError(
                f"extra_makers[{name!r}]: the default makers already hold that name; rename it."
            )
        makers[name] = maker
    return evaluate_sets(sets, makers, random_state=rng, progress=progress)


def registration_errors(
    boxes, position_sigma: float, yaw_sigma: float, random_state=None, size_sigma: float = 0.0
):
    """The boxes as a registration from a real scan might give them: poses with errors.

    Each centre moves by a Gaussian of ``position_sigma`` metres along every axis
    and each box turns about the vertical by a Gaussian of ``yaw_sigma`` degrees;
    with ``size_sigma`` > 0 each extent also changes by a Gaussian of that many
    metres (kept at 2 cm or more).  Models the cuboid fitting of the paper's Fig.
    6b, which the simulated pile does not have.

    Parameters
    ----------
    boxes : sequence of Box
    position_sigma : float
        Standard deviation (m) of the centre error per axis.
    yaw_sigma : float
        Standard deviation (degrees) of the yaw error.
    random_state : None, int or numpy.random.Generator
    size_sigma : float, default 0
        Standard deviation (m) of the error of each extent.

    Returns
    -------
    list of Box

    Examples
    --------
    >>> b = [Box((0.4, 0.4, 0.4), (0.0, 1.0, 0.2))]
    >>> registration_errors(b, 0.0, 0.0, random_state=0)[0].position == b[0].position
    True
    """

    for name, value in (
        ("position_sigma", position_sigma),
        ("yaw_sigma", yaw_sigma),
        ("size_sigma", size_sigma),
    ):
        if not (np.isfinite(value) and value >= 0):
            raise InvalidInputError(f"{name} must be a finite number >= 0; got {value!r}.")
    rng = check_random_state(random_state)
    out = []
    for b in check_boxes(boxes):
        shift = rng.normal(0.0, position_sigma, 3) if position_sigma > 0 else np.zeros(3)
        yaw = rng.normal(0.0, yaw_sigma) if yaw_sigma > 0 else 0.0
        q = Rotation.from_euler("z", yaw, degrees=True) * Rotation.from_quat(b.orientation)
        moved = b.moved(position=tuple(np.add(b.position, shift)), orientation=tuple(q.as_quat()))
        if size_sigma > 0:  # drawn after the pose, so that pose-only draws stay as they were
            size = np.maximum(np.add(b.size, rng.normal(0.0, size_sigma, 3)), 0.02)
            moved = Box(
                size=tuple(size),
                position=moved.position,
                orientation=moved.orientation,
                mass=b.mass,
            )
        out.append(moved)
    return out


def piles_experiment(
    piles,
    classifier,
    *,
    sizes: Sequence[int] = (3, 4, 5),
    registration: tuple[float, float, float] = (0.0, 0.0, 0.0),
    random_state=0,
) -> dict[int, Evaluation]:
    """Fig. 6c on several piles: every set of r boxes of every pile, pooled per r.

    Parameters
    ----------
    piles : sequence of prsr.sim.SimulatedScene
        E.g. the scenes of :func:`prsr.sim.piles.accepted_piles`.
    classifier : fitted classifier
    sizes : sequence of int, default (3, 4, 5)
    registration : (float, float, float), default (0, 0, 0)
        Position (m), yaw (degrees) and size (m) standard deviations of the
        registration errors the makers see (:func:`registration_errors`, one draw per
        pile); the ground truth stays that of the true boxes.
    random_state : int, default 0
        Seeds the registration errors and the random decision maker.

    Returns
    -------
    dict of int to Evaluation
        The sets of all piles for each r (``Evaluation.scene`` names the pile).
    """
    rng = check_random_state(random_state)
    position_sigma, yaw_sigma, size_sigma = registration
    seen = []
    for pile in piles:
        boxes = registration_errors(
            pile.boxes, position_sigma, yaw_sigma, random_state=rng, size_sigma=size_sigma
        )
        seen.append(
            SimpleNamespace(boxes=boxes, points=pile.points, support=pile.support, seed=pile.seed)
        )
    out = {}
    for r in sizes:
        sets = []
        for pile in seen:
            n = len(pile.boxes)
            if not 1 <= int(r) <= n:
                raise InvalidInputError(f"set sizes must lie in 1..{n}; got {r}.")
            sets.extend(sets_from_scene(pile, itertools.combinations(range(n), int(r)), pile.seed))
        out[int(r)] = evaluate_sets(sets, default_makers(classifier, rng), random_state=rng)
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
