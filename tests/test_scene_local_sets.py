"""Local incomplete sets against a brute-force reading of their definition."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from prsr import Box
from prsr.exceptions import InvalidInputError
from prsr.scene.local_sets import local_incomplete_sets, local_sets


def _brute_force(centres, detected, size):
    """Every set {a} + (size - 1) detected boxes such that no box left out is nearer to a."""
    c = np.asarray(centres, float)
    sets = set()
    for a in detected:
        others = [b for b in detected if b != a]
        d = {b: np.linalg.norm(c[b] - c[a]) for b in others}
        for combo in itertools.combinations(others, size - 1):
            outside = [b for b in others if b not in combo]
            if not outside or max(d[b] for b in combo) <= min(d[b] for b in outside):
                sets.add(tuple(sorted((a, *combo))))
    return sets


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("size", [2, 3, 5])
def test_each_set_is_an_anchor_and_its_nearest_detected_boxes(seed, size):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0, 3, size=(14, 3))
    detected = np.sort(rng.choice(14, size=9, replace=False))
    got = local_sets(centres, detected, size=size)
    as_tuples = [tuple(s.tolist()) for s in got]
    assert len(set(as_tuples)) == len(as_tuples)  # distinct
    assert all(len(t) == size and set(t) <= set(detected.tolist()) for t in as_tuples)
    # random real centres have no distance ties: the brute force is unique per anchor
    assert set(as_tuples) == _brute_force(centres, detected.tolist(), size)


def test_num_sets_draws_distinct_sets_reproducibly():
    rng = np.random.default_rng(3)
    centres = rng.uniform(0, 3, size=(20, 3))
    everything = {tuple(s.tolist()) for s in local_sets(centres, range(20))}
    a = local_sets(centres, range(20), num_sets=4, random_state=7)
    b = local_sets(centres, range(20), num_sets=4, random_state=7)
    assert [s.tolist() for s in a] == [s.tolist() for s in b]
    assert len({tuple(s.tolist()) for s in a}) == 4
    assert {tuple(s.tolist()) for s in a} <= everything
    draws = {
        tuple(tuple(s.tolist()) for s in local_sets(centres, range(20), 4, 4, k)) for k in range(5)
    }
    assert len(draws) > 1  # the seed matters


def test_boxes_mask_and_scene_wrapper_agree():
    centres = np.array([(x, 1.0, z) for x in (0.0, 0.5, 2.0) for z in (0.2, 0.6)])
    boxes = [Box((0.4, 0.4, 0.4), tuple(p)) for p in centres]
    mask = np.array([True, True, False, True, True, True])
    want = [s.tolist() for s in local_sets(centres, np.flatnonzero(mask), size=3)]
    assert [s.tolist() for s in local_sets(boxes, mask, size=3)] == want
    scene = SimpleNamespace(boxes=boxes, detectable=np.flatnonzero(mask))
    assert [s.tolist() for s in local_incomplete_sets(scene, size=3, num_sets=None)] == want


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"size": 5}, "size must be smaller than the 5 detected"),
        ({"size": 2, "num_sets": 99}, "num_sets=99 exceeds"),
        ({"detected": [0, 0, 1]}, "detected lists a box twice"),
        ({"detected": [0, 9]}, "detected must list indices in 0..5"),
        ({"centres": np.zeros((6, 2))}, "centres must be finite box centres"),
    ],
)
def test_bad_input_names_the_argument(kwargs, match):
    args = {"centres": np.arange(18.0).reshape(6, 3), "detected": [0, 1, 2, 3, 4], **kwargs}
    with pytest.raises(InvalidInputError, match=match):
        local_sets(**args)
