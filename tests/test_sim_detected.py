"""The removal check on the detected boxes only (issue 16): known physical configurations."""

import numpy as np
import pytest

from prsr import Box
from prsr.exceptions import InvalidInputError
from prsr.sim import Container, removal_test
from prsr.sim.detected import DetectedRemovalCheck

CARTON = (0.4, 0.4, 0.4)
NOISE = {"pos_noise": 0.02, "yaw_noise": 3.0, "size_noise": 0.01}


def _tower_and_lone():
    return [
        Box(CARTON, (0.0, 2.0, 0.2)),
        Box(CARTON, (0.0, 2.0, 0.6)),
        Box(CARTON, (0.6, 2.0, 0.2)),
    ]


def test_removing_the_bottom_of_a_tower_moves_the_top_and_nothing_else_moves():
    boxes = _tower_and_lone()
    movers = DetectedRemovalCheck()(boxes, [0, 1, 2])
    np.testing.assert_array_equal(movers, [1.0, 0.0, 0.0])
    # with every box detected, the check is the simulator's own removal test
    for k in range(3):
        assert movers[k] == removal_test(boxes, remove=k).moved.sum()


def test_two_boxes_side_by_side_nothing_moves():
    pair = [Box(CARTON, (-0.21, 2.0, 0.2)), Box(CARTON, (0.21, 2.0, 0.2))]  # touching
    np.testing.assert_array_equal(DetectedRemovalCheck()(pair, [0, 1]), [0.0, 0.0])


def test_a_box_resting_on_an_undetected_one_is_not_blamed_on_the_candidate():
    """floor -> low -> (undetected) middle -> top; only low and top are detected."""
    low, top = Box(CARTON, (0.0, 2.0, 0.2)), Box(CARTON, (0.0, 2.0, 1.0))
    detected = [low, top]
    # rebuilt without its support, the top box falls whatever is removed: a naive
    # removal test on the detected boxes blames the low box for it
    assert removal_test(detected, remove=0).moved.tolist() == [True]
    np.testing.assert_array_equal(DetectedRemovalCheck()(detected, [0, 1]), [0.0, 0.0])
    # on a wide low box, the undetected middle box with the top one on it, and a
    # detected box beside them: removing the low box is blamed for that one only
    wide = Box((1.0, 0.4, 0.4), (0.0, 2.0, 0.2))
    top = Box(CARTON, (-0.25, 2.0, 1.0))
    beside = Box(CARTON, (0.25, 2.0, 0.6))
    np.testing.assert_array_equal(DetectedRemovalCheck()([wide, top, beside], [0, 2]), [1.0, 0.0])


def test_under_pose_noise_the_tower_bottom_is_still_blamed_and_the_seed_fixes_the_result():
    boxes = _tower_and_lone()
    check = DetectedRemovalCheck(**NOISE, samples=3)
    runs = [check(boxes, [0, 1, 2], random_state=s) for s in range(3)]
    for movers in runs:
        assert movers[0] >= 2 / 3  # the top box falls in at least two draws of three
        np.testing.assert_array_equal(movers[1:], [0.0, 0.0])
    np.testing.assert_array_equal(check(boxes, [0, 1, 2], random_state=1), runs[1])
    # without noise the draws are skipped: one scene, an integer count
    assert DetectedRemovalCheck(samples=5)(boxes, [0], random_state=3).tolist() == [1.0]


def test_a_check_in_another_container_uses_its_walls():
    narrow = Container(width=0.5)
    boxes = [Box(CARTON, (0.0, 2.0, 0.2)), Box(CARTON, (0.0, 2.0, 0.6))]
    np.testing.assert_array_equal(DetectedRemovalCheck(narrow)(boxes, [0, 1]), [1.0, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"duration": 0}, "duration must be > 0 seconds; got 0"),
        ({"pos_noise": -0.1}, "pos_noise must be a finite number >= 0; got -0.1"),
        ({"yaw_noise": float("nan")}, "yaw_noise must be a finite number >= 0"),
        ({"samples": 0}, "samples must be an integer >= 1; got 0"),
        ({"samples": True}, "samples must be an integer >= 1; got True"),
        ({"container": {"width": 2.0}}, "container must be a prsr.sim.Container; got dict"),
        ({"workers": 0}, "workers must be an integer >= 1; got 0. .*use 1 to run them"),
        ({"workers": 2.0}, "workers must be an integer >= 1; got 2.0"),
    ],
)
def test_bad_options_are_refused(kwargs, message):
    with pytest.raises(InvalidInputError, match=message):
        DetectedRemovalCheck(**kwargs)


@pytest.mark.parametrize("candidates", [[3], [-1], [0.5]])
def test_bad_candidates_are_refused(candidates):
    with pytest.raises(InvalidInputError, match=r"candidates must be indices in \[0, 2\]"):
        DetectedRemovalCheck()(_tower_and_lone(), candidates)


def _carried_and_beside():
    """Detected: a low box and one beside it; the low box carries an undetected one."""
    low, beside = Box(CARTON, (0.0, 2.0, 0.2)), Box(CARTON, (0.6, 2.0, 0.2))
    return low, Box(CARTON, (0.0, 2.0, 0.6)), beside


def test_with_phantoms_removing_a_box_that_carries_an_undetected_one_costs_at_least_one():
    from prsr.scene.phantoms import carton_counts, phantom_boxes
    from prsr.sim import scan

    low, hidden, beside = _carried_and_beside()
    points, _ = scan([low, hidden, beside], random_state=4)
    detected = [low, beside]
    check = DetectedRemovalCheck()
    # without phantoms the detected-only scene sees no load on the low box
    np.testing.assert_array_equal(check(detected, [0, 1]), [0.0, 0.0])
    phantoms = phantom_boxes(detected, points, bounds=Container().bounds)
    weights = carton_counts(phantoms, detected)
    movers = check(detected, [0, 1], phantoms=phantoms, phantom_weights=weights)
    assert movers[0] >= 1.0 and movers[1] == 0.0
    # the simulator's own removal test on the true scene agrees: the hidden box falls
    assert removal_test([low, hidden, beside], remove=0).moved.sum() >= 1
    # a phantom that would fall anyway is held: it is not blamed on any candidate
    floating = Box(CARTON, (-0.6, 2.0, 1.2))
    np.testing.assert_array_equal(check(detected, [0, 1], phantoms=[floating]), [0.0, 0.0])
    # weights count: one phantom standing for three cartons counts three
    np.testing.assert_array_equal(
        check(detected, [0, 1], phantoms=phantoms, phantom_weights=[3.0] * len(phantoms)),
        [3.0 * len(phantoms), 0.0],
    )


def test_phantoms_under_pose_noise_are_reproducible():
    low, hidden, beside = _carried_and_beside()
    check = DetectedRemovalCheck(**NOISE, samples=2)
    runs = [check([low, beside], [0, 1], random_state=7, phantoms=[hidden]) for _ in range(2)]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert runs[0][0] >= 0.5


@pytest.mark.parametrize("weights", [[1.0, 2.0], [-1.0], [float("nan")]])
def test_bad_phantom_weights_are_refused(weights):
    low, hidden, beside = _carried_and_beside()
    with pytest.raises(InvalidInputError, match=r"phantom_weights must be one finite number"):
        DetectedRemovalCheck()([low, beside], [0], phantoms=[hidden], phantom_weights=weights)


def test_a_phantom_that_settles_by_half_the_thresholds_in_the_control_run_is_held():
    low, hidden, beside = _carried_and_beside()
    check = DetectedRemovalCheck()
    resting = hidden.moved(position=(0.0, 2.0, 0.6 + 0.001))
    assert check([low, beside], [0], phantoms=[resting]).tolist() == [1.0]
    # dropped from 1.5 cm (under the 2 cm threshold, over half of it): a guess that does
    # not rest where it was put is held, as a detected box moving in the control run
    dropped = hidden.moved(position=(0.0, 2.0, 0.6 + 0.015))
    assert check([low, beside], [0], phantoms=[dropped]).tolist() == [0.0]


def _two_towers_and_lone():
    tower = [Box(CARTON, (-0.7, 2.0, z)) for z in (0.2, 0.6, 1.0)]
    return [*_tower_and_lone(), *tower]


@pytest.mark.parametrize("noise", [{}, NOISE])
def test_worker_processes_give_the_numbers_of_one_process(noise):
    boxes = _two_towers_and_lone()
    candidates = [0, 1, 2, 3, 4, 5]
    here = DetectedRemovalCheck(**noise)(boxes, candidates, random_state=4)
    spread = DetectedRemovalCheck(**noise, workers=3)(boxes, candidates, random_state=4)
    assert here[0] >= 2 / 3 and here[3] >= 1  # boxes fall: a comparison with content
    np.testing.assert_array_equal(spread, here)


def test_a_broken_worker_pool_is_replaced_and_the_check_still_answers():
    from prsr.sim import _pool

    boxes = _two_towers_and_lone()
    check = DetectedRemovalCheck(workers=2)
    first = check(boxes, [0, 3, 4])
    for pool in list(_pool._POOLS.values()):  # kill the workers, as an OOM killer would
        for proc in list(pool._processes.values()):
            proc.kill()
            proc.join()
    np.testing.assert_array_equal(check(boxes, [0, 3, 4]), first)
    np.testing.assert_array_equal(check(boxes, [0, 3, 4]), first)  # on a new pool


@pytest.mark.parametrize(
    "settings", [{"workers": 2}, {"workers": 1}, {**NOISE, "samples": 2, "workers": 2}]
)
def test_a_started_check_gives_the_numbers_of_a_call(settings):
    """Begun ahead (noise-free, two processes) or not: the movers of a plain call, with
    phantoms and their weights too."""
    boxes = _two_towers_and_lone()
    check = DetectedRemovalCheck(**settings)
    candidates = [0, 1, 2, 3, 4]
    here = check(boxes, candidates, random_state=4)
    assert here[0] >= 2 / 3 and here[3] >= 1  # boxes fall: a comparison with content
    np.testing.assert_array_equal(check.start(boxes)(candidates, random_state=4), here)
    low, hidden, beside = _carried_and_beside()
    extra = {"phantoms": [hidden], "phantom_weights": [2.5]}
    with_ghost = check([low, beside], [0, 1], random_state=3, **extra)
    assert with_ghost[0] > 0 and with_ghost[1] == 0.0  # the phantom falls (in some draws)
    started = check.start([low, beside], **extra)
    np.testing.assert_array_equal(started([0, 1], random_state=3), with_ghost)


def test_a_started_noise_free_check_runs_its_control_run_in_a_worker(monkeypatch):
    from prsr.sim import _pool, detected

    boxes = _two_towers_and_lone()
    check = DetectedRemovalCheck(workers=2)
    expected = check(boxes, [0, 3])  # the pool exists from here on (forked before the patch)
    here = []
    control = detected.DetectedRemovalCheck._control
    monkeypatch.setattr(
        detected.DetectedRemovalCheck, "_control", lambda *a: here.append(1) or control(*a)
    )
    started = check.start(boxes)
    assert len(_pool._POOLS) >= 1 and here == []  # not run here
    np.testing.assert_array_equal(started([0, 3]), expected)
    assert here == []
    check.with_options(workers=1).start(boxes)([0, 3])
    assert here == [1]  # one process: the control run is this process's


def test_a_started_check_refuses_bad_input_at_once_or_with_the_candidates():
    check = DetectedRemovalCheck(workers=2)
    with pytest.raises(InvalidInputError, match="phantom_weights must be one finite number"):
        check.start(_tower_and_lone(), phantoms=[Box(CARTON, (0.6, 2.0, 0.6))],
                    phantom_weights=[-1.0])  # fmt: skip
    started = check.start(_tower_and_lone())
    with pytest.raises(InvalidInputError, match=r"candidates must be indices in \[0, 2\]"):
        started([3])


def test_a_started_check_survives_a_broken_worker_pool():
    from prsr.sim import _pool

    boxes = _two_towers_and_lone()
    check = DetectedRemovalCheck(workers=2)
    first = check(boxes, [0, 3, 4])
    started = check.start(boxes)
    started([0])  # its control run done: the pool is idle
    for pool in list(_pool._POOLS.values()):  # kill the workers, as an OOM killer would
        for proc in list(pool._processes.values()):
            proc.kill()
            proc.join()
    np.testing.assert_array_equal(check.start(boxes)([0, 3, 4]), first)
    np.testing.assert_array_equal(check.start(boxes)([0, 3, 4]), first)  # on a new pool
