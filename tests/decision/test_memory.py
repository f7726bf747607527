"""Detections remembered across an unloading's steps (prsr.decision.memory)."""

import numpy as np
import pytest

from prsr import Box
from prsr.decision.memory import DetectionMemory, surface_counts
from prsr.exceptions import InvalidInputError
from prsr.policies import recommended
from prsr.sim import scan

CARTON = (0.4, 0.4, 0.4)
ROW = [Box(CARTON, (x, 2.0, 0.2)) for x in (-0.5, 0.0, 0.5)]


def test_a_missed_box_still_in_place_is_recalled_and_a_moved_one_is_not():
    points, _ = scan(ROW, random_state=0)  # the simulated sensor, with its noise
    memory = DetectionMemory()
    assert memory.recall(ROW, points) == []  # nothing remembered before the first scan
    assert memory.recall(ROW[:2], points) == [ROW[2]]  # missed now, seen where it was
    assert memory.recall(ROW[:2], points) == [ROW[2]]  # and again
    # the box slid 10 cm back (a neighbour's fall pushed it): its old place is empty
    slid = [*ROW[:2], ROW[2].moved(position=(0.5, 2.1, 0.2))]
    moved_points, _ = scan(slid, random_state=1)
    assert memory.recall(ROW[:2], moved_points) == []
    # a box detected at its new place replaces the old; one taken out is forgotten
    assert memory.recall(slid, moved_points) == []
    memory.forget(slid[2])
    assert memory.recall(ROW[:2], moved_points) == []


def test_a_box_taken_out_is_forgotten_though_the_cloud_is_stale():
    points, _ = scan(ROW, random_state=0)
    memory = DetectionMemory()
    memory.recall(ROW, points)
    memory.forget(ROW[1])
    assert memory.recall([ROW[0]], points) == [ROW[2]]


def test_surface_points_of_a_scanned_box_lie_on_it_and_not_inside():
    points, ids = scan(ROW, random_state=0)
    for k, box in enumerate(ROW):
        surface, deep = surface_counts(box, points)
        assert surface >= 0.9 * np.sum(ids == k) > 15
        assert deep <= 0.05 * surface


def test_choosable_limits_the_choice_and_keeps_the_rest_as_context():
    tower = [Box(CARTON, (0.0, 2.0, 0.2 + 0.4 * k)) for k in range(3)]
    P = np.zeros((3, 3))
    for i in range(2):
        P[i, i + 1 :] = 0.9  # each box holds those above it
    dm = recommended()
    assert dm.decide(P, tower, random_state=0).action == 2
    # the top box is context (remembered, not detected now): the middle one is taken,
    # and its cost counts the remembered box it holds
    d = dm.decide(P, tower, random_state=0, choosable=2)
    assert d.action == 1 and d.expected_costs[1] > 0.5
    assert np.isnan(d.physics_movers[2])  # context is never tested
    d = dm.decide(P, tower, random_state=0, choosable=1)
    assert d.action == 0


@pytest.mark.parametrize("bad", [0, 4, 1.5, True, "2"])
def test_bad_choosable_is_refused(bad):
    tower = [Box(CARTON, (0.0, 2.0, 0.2 + 0.4 * k)) for k in range(3)]
    with pytest.raises(InvalidInputError, match="choosable must be"):
        recommended(physics=False).decide(np.zeros((3, 3)), tower, choosable=bad)


def test_a_remembered_box_that_cuts_into_a_detection_now_is_not_recalled():
    # Box 2 is detected 30 cm taller at the next scan (its size estimate changed, or it
    # was merged with what lies on it), so its centre moved 15 cm: not the same detection.
    # Its old pose still passes the surface test (the new box's front face covers the old
    # one, nothing lies inside it), but it cuts 40 cm into the detection now: a ghost that
    # would put the box into the decision twice.
    tall = Box((0.4, 0.4, 0.7), (0.5, 2.0, 0.35))
    points, _ = scan(ROW, random_state=0)
    tall_points, _ = scan([*ROW[:2], tall], random_state=1)
    memory = DetectionMemory()
    memory.recall(ROW, points)
    old, _ = surface_counts(ROW[2], points)
    still, deep = surface_counts(ROW[2], tall_points)
    assert still >= 0.5 * old and deep == 0  # the surface test alone would recall it
    assert memory.recall([*ROW[:2], tall], tall_points) == []
    assert memory.recall(ROW[:2], tall_points) == [tall]  # missed now: the latest pose only
