"""Seeded 7-carton piles and their acceptance rule."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from prsr.evaluation import MOCKUP_OPTIONS, REAL_BOX_TYPES
from prsr.sim.piles import (
    PILE_ACCEPTANCE,
    PILE_BOX_TYPES,
    PILE_CONTAINER,
    accepted_piles,
    pile_acceptance,
    random_pile,
)


def test_piles_use_the_rebuilt_configurations_cartons_and_container():
    assert PILE_BOX_TYPES == REAL_BOX_TYPES
    assert all(MOCKUP_OPTIONS[k] == v for k, v in PILE_CONTAINER.items())


def test_random_pile_is_seeded_and_inside_the_container():
    draws = []
    for seed in range(40):
        try:
            draws.append((seed, random_pile(seed)))
        except Exception:  # a draw that does not fit is refused, never returned
            continue
    assert len(draws) >= 10
    seed, boxes = draws[0]
    assert [b.position for b in random_pile(seed)] == [b.position for b in boxes]
    sizes = set()
    for _, boxes in draws:
        assert len(boxes) == 7
        for b in boxes:
            lo, hi = b.aabb[:3], b.aabb[3:]
            assert lo[0] >= -1.0 and hi[0] <= 1.0 and lo[1] >= 0 and hi[1] <= 1.5
            assert lo[2] > 0 and hi[2] <= 1.3
            sizes.add(b.size)
    assert sizes == {t[0] for t in PILE_BOX_TYPES}


def _brute_random_mse(support, r):
    """Mean over all r-subsets of the mean squared gap of a uniform choice, by loops."""
    n = len(support)
    values = []
    for s in itertools.combinations(range(n), r):
        costs = [sum(bool(support[i][j]) for j in s if j != i) for i in s]
        values.append(np.mean([(c - min(costs)) ** 2 for c in costs]))
    return float(np.mean(values))


@pytest.mark.parametrize("seed", range(5))
def test_acceptance_reads_the_cost_structure(seed):
    rng = np.random.default_rng(seed)
    support = np.triu(rng.random((7, 7)) < 0.5, 1)
    scene = SimpleNamespace(support=support, detectable=np.arange(7))
    r = pile_acceptance(scene)
    want = _brute_random_mse(support, 5)
    assert r["random_mse_r5"] == pytest.approx(want)
    assert r["largest_cost"] == support.sum(axis=1).max()
    lo, hi = PILE_ACCEPTANCE["random_mse_r5"]
    assert r["accepted"] == (r["largest_cost"] >= 4 and lo <= want <= hi)
    hidden = SimpleNamespace(support=support, detectable=np.arange(6))
    assert not pile_acceptance(hidden)["accepted"]
    moved = pile_acceptance(scene, settle_displacement=[0.0] * 6 + [0.2])
    assert not moved["accepted"] and not moved["at_rest"]


def test_accepted_pile_is_at_rest_and_has_a_box_on_two_others():
    ((k, scene, record),) = accepted_piles(random_state=0, count=1, resolution=(160, 120))
    assert record["accepted"] and record["candidates_tried"] == k + 1
    assert len(scene.boxes) == 7 and len(scene.detectable) == 7
    assert max(scene.diagnostics["settle_displacement"]) <= 0.05
    s = scene.support
    # a bridge: some box rests on two boxes neither of which supports the other
    assert any(
        s[a, j] and s[b, j] and not s[a, b] and not s[b, a]
        for j in range(7)
        for a, b in itertools.combinations(range(7), 2)
    )
    assert pile_acceptance(scene)["random_mse_r5"] == pytest.approx(_brute_random_mse(s, 5))
    again = accepted_piles(random_state=0, count=1, resolution=(160, 120))[0][1]
    np.testing.assert_array_equal(again.support, s)
