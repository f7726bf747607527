"""Phantom boxes from the unexplained cloud (issue 16): known geometry, scanned by the
simulator's sensor."""

import numpy as np
import pytest

from prsr import Box
from prsr.exceptions import InvalidInputError
from prsr.scene.phantoms import (
    PHANTOM_DEFAULTS,
    carton_counts,
    check_phantom_options,
    phantom_boxes,
)
from prsr.sim import Container, scan

CARTON = (0.4, 0.4, 0.4)
BOUNDS = Container().bounds
PHANTOM_GAP = PHANTOM_DEFAULTS["gap"]


def _three_boxes():
    """A low box carrying a middle one, and a box beside the low one."""
    return Box(CARTON, (0.0, 2.0, 0.2)), Box(CARTON, (0.0, 2.0, 0.6)), Box(CARTON, (0.6, 2.0, 0.2))


@pytest.fixture(scope="module")
def cloud():
    low, top, beside = _three_boxes()
    points, _ = scan([low, top, beside], random_state=3)
    return points


def test_an_undetected_box_on_a_detected_one_gives_one_phantom_where_it_is(cloud):
    low, top, beside = _three_boxes()
    phantoms = phantom_boxes([low, beside], cloud, bounds=BOUNDS)
    assert len(phantoms) == 1
    a, truth = np.asarray(phantoms[0].aabb), np.asarray(top.aabb)
    # the seen faces: front (y), sides (x) and top (z) within a few centimetres
    np.testing.assert_allclose(a[[0, 3]], truth[[0, 3]], atol=0.04)
    np.testing.assert_allclose(a[[1, 5]], truth[[1, 5]], atol=0.04)
    # resting on the detected box below, not floating, not cutting into it
    assert low.aabb[5] <= a[2] <= low.aabb[5] + 0.01
    # the unseen depth: the detected boxes' median depth
    assert a[4] - a[1] == pytest.approx(0.4, abs=0.02)
    assert carton_counts(phantoms, [low, beside]).tolist() == [1.0]


def test_no_unexplained_points_no_phantoms(cloud):
    assert phantom_boxes(list(_three_boxes()), cloud, bounds=BOUNDS) == []
    assert phantom_boxes(list(_three_boxes()), np.empty((0, 3))) == []


def test_walls_floor_and_ceiling_never_become_phantoms():
    empty, owner = scan([], random_state=0)
    assert len(empty) > 1000 and np.all(owner == -1)  # the container's surfaces only
    assert phantom_boxes([], empty, bounds=BOUNDS) == []
    # without the wall margins the same points would be clusters: the margins do the work
    assert phantom_boxes([], empty, bounds=BOUNDS, wall_margin=0.0, floor_margin=0.0, margin=0.0)


def test_a_wide_cluster_is_split_into_cartons_and_phantoms_do_not_overlap():
    row = [Box(CARTON, (x, 2.0, 0.2)) for x in (-0.42, 0.0, 0.42)]
    detected = [Box(CARTON, (0.6, 2.6, 0.2))]
    points, _ = scan([*row, *detected], random_state=1)
    phantoms = phantom_boxes(detected, points, bounds=BOUNDS)
    assert len(phantoms) == 3  # one cluster 1.24 m wide, three cartons
    np.testing.assert_allclose(sorted(p.position[0] for p in phantoms), [-0.42, 0, 0.42], atol=0.05)
    aabbs = np.array([p.aabb for p in phantoms + detected])
    for i in range(len(aabbs)):
        for j in range(i + 1, len(aabbs)):
            over = np.minimum(aabbs[i, 3:], aabbs[j, 3:]) - np.maximum(aabbs[i, :3], aabbs[j, :3])
            assert np.any(over <= 0)
    assert carton_counts(phantoms, detected).tolist() == [1.0, 1.0, 1.0]


def test_same_input_same_phantoms(cloud):
    low, _, beside = _three_boxes()
    a = phantom_boxes([low, beside], cloud, bounds=BOUNDS)
    b = phantom_boxes([low, beside], cloud.copy(), bounds=BOUNDS)
    assert [p.aabb.tolist() for p in a] == [p.aabb.tolist() for p in b]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"voxel": 0.0}, "phantom option voxel must be a finite number > 0"),
        ({"margin": -0.1}, "phantom option margin must be"),
        ({"min_points": 0}, "phantom option min_points must be an integer >= 1"),
        ({"split": "yes"}, "phantom option split must be True or False"),
        ({"voxels": 0.05}, "unknown phantom option(s) ['voxels']"),
    ],
)
def test_bad_options_are_refused_in_one_line_naming_the_option(options, message):
    with pytest.raises(InvalidInputError) as err:
        check_phantom_options(**options)
    assert message in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(InvalidInputError, match="phantom option"):
        phantom_boxes([], np.zeros((20, 3)), **options)


def test_bad_bounds_are_refused():
    with pytest.raises(InvalidInputError, match="bounds must be 6 finite numbers"):
        phantom_boxes([], np.zeros((20, 3)), bounds=(0, 0, 0, 1, 1))


def test_depth_back_reaches_the_back_wall_or_the_detected_box_behind(cloud):
    low, _, beside = _three_boxes()
    [deep] = phantom_boxes([low, beside], cloud, bounds=BOUNDS, depth="back")
    assert deep.aabb[4] == pytest.approx(BOUNDS[4] - PHANTOM_GAP, abs=1e-6)
    behind = Box(CARTON, (0.0, 3.0, 0.6))  # detected, hidden behind the undetected box
    [cut] = phantom_boxes([low, beside, behind], cloud, bounds=BOUNDS, depth="back")
    assert cut.aabb[4] <= behind.aabb[1]
    assert cut.aabb[4] == pytest.approx(behind.aabb[1] - PHANTOM_GAP, abs=1e-6)
    with pytest.raises(InvalidInputError, match="phantom option depth must be 'median' or 'back'"):
        phantom_boxes([low], cloud, depth="front")
