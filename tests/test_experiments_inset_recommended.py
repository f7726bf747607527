"""The recommended maker in the in-set evaluations (issue 16 item 4): opt-in beside the
paper's makers, whose numbers it leaves unchanged, and given the scene's cloud."""

from types import SimpleNamespace

import numpy as np
import pytest

from prsr import Box
from prsr.exceptions import InvalidInputError
from prsr.experiments.evaluation import default_makers, recommended_makers
from prsr.experiments.isets import IncompleteSet, evaluate_sets
from prsr.experiments.paired_stats import DEFAULT_COMPARISONS, compare_makers
from prsr.experiments.paper import simulated_experiment

CARTON = (0.4, 0.4, 0.4)


class LowerSupportsHigher:
    """Stand-in classifier: P(SUPP(X, Y)) = 0.9 when X is below Y in the same column
    (features 1 and 3 of :func:`prsr.features.pair_features`: xmin and zmin differences)."""

    classes_ = np.array([False, True])

    def predict_proba(self, F):
        p = np.where((F[:, 3] < -0.1) & (np.abs(F[:, 1]) < 0.1), 0.9, 0.1)
        return np.column_stack([1 - p, p])


def top_patch(box, k=7):
    """A k x k grid of cloud points on a box's top face (as the sensor would see it)."""
    x0, y0, _, x1, y1, z1 = box.aabb
    xs, ys = np.meshgrid(np.linspace(x0 + 0.05, x1 - 0.05, k), np.linspace(y0, y1 - 0.05, k))
    return np.column_stack([xs.ravel(), ys.ravel(), np.full(k * k, z1)])


def towers(seed, heights):
    """Columns of cartons side by side; each box supports the boxes above it."""
    boxes, support_blocks = [], []
    for c, h in enumerate(heights):
        boxes += [Box(CARTON, (-0.9 + 0.6 * c, 2.0, 0.2 + 0.4 * k)) for k in range(h)]
        support_blocks.append(np.triu(np.ones((h, h), bool), 1))
    n = len(boxes)
    support = np.zeros((n, n), bool)
    start = 0
    for block in support_blocks:
        support[start : start + len(block), start : start + len(block)] = block
        start += len(block)
    points = np.vstack([top_patch(b) for b in boxes])
    return SimpleNamespace(
        boxes=boxes, points=points, support=support, seed=seed, detectable=np.arange(n)
    )


@pytest.mark.parametrize("protocol", ["random", "local"])
def test_the_papers_makers_are_unchanged_beside_the_recommended_ones(protocol):
    scenes = [towers(30, [3, 2, 3, 1]), towers(31, [2, 3, 3, 2])]
    clf = LowerSupportsHigher()
    plain = simulated_experiment(scenes, clf, num_sets=12, protocol=protocol, random_state=4)
    both = simulated_experiment(
        scenes,
        clf,
        num_sets=12,
        protocol=protocol,
        random_state=4,
        extra_makers=recommended_makers(clf),
    )
    assert both.makers == (*plain.makers, "recommended", "recommended, no unseen load")
    assert both.indices == plain.indices
    np.testing.assert_array_equal(both.min_costs, plain.min_costs)
    for name in plain.makers:  # random included: its draws are not shifted
        np.testing.assert_array_equal(both.chosen[name], plain.chosen[name])
        assert both.summary()["makers"][name] == plain.summary()["makers"][name]
    # the comparisons of the paper's makers are the same numbers; the new ones follow
    old, new = compare_makers(plain, random_state=4), compare_makers(both, random_state=4)
    assert new[: len(old)] == old
    assert [(c["maker"], c["baseline"]) for c in new[len(old) :]] == list(DEFAULT_COMPARISONS[5:])
    # and the new makers' costs are the in-set costs of the boxes they chose
    for name in ("recommended", "recommended, no unseen load"):
        for k in range(both.num_sets):
            sc = scenes[[s.seed for s in scenes].index(both.scene[k])]
            idx = list(both.indices[k])
            in_set = sc.support[np.ix_(idx, idx)].sum(axis=1)
            assert both.chosen_costs[name][k] == in_set[both.chosen[name][k]]


def test_extra_makers_may_not_shadow_a_default_maker():
    with pytest.raises(InvalidInputError, match="extra_makers\\['height'\\]"):
        simulated_experiment(
            [towers(30, [3, 2, 3, 1])],
            LowerSupportsHigher(),
            num_sets=2,
            extra_makers={"height": default_makers()["height"]},
        )


def test_the_recommended_maker_reads_the_cloud_of_the_whole_scene():
    # column A: a0 on the floor, a1 on it (both in the set) and a2 on a1, not in the set;
    # column B: b0 with b1 on it, both in the set; a1 and b1 are the free tops of the set,
    # a1 the higher (taller carton).  The cloud sees a2's top over a1.
    a0 = Box(CARTON, (-0.3, 2.0, 0.2))
    a1 = Box((0.4, 0.4, 0.5), (-0.3, 2.0, 0.65))
    a2 = Box(CARTON, (-0.3, 2.0, 1.1))
    b0 = Box(CARTON, (0.3, 2.0, 0.2))
    b1 = Box(CARTON, (0.3, 2.0, 0.6))
    points = np.vstack([top_patch(b) for b in (a1, a2, b1)])
    support = np.zeros((4, 4), bool)
    support[0, 1] = support[2, 3] = True  # a0 -> a1, b0 -> b1 (a2 is outside the set)
    s = IncompleteSet((a0, a1, b0, b1), points, support)
    clf = LowerSupportsHigher()
    ev = evaluate_sets([s], recommended_makers(clf))
    # without the cloud's evidence: the free tops tie and the higher one, a1, is taken;
    # with it a1 carries one unseen box (a2), so b1 is taken.  Both cost 0 in the set.
    assert ev.chosen["recommended, no unseen load"].tolist() == [1]
    assert ev.chosen["recommended"].tolist() == [3]
    assert ev.chosen_costs["recommended"].tolist() == [0]
