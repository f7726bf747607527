import itertools

import numpy as np
import pytest

from prsr import Box
from prsr.evaluation import (
    IncompleteSet,
    default_makers,
    evaluate_sets,
    fig4_edges,
    sets_from_scene,
)
from prsr.exceptions import InvalidInputError
from prsr.metrics import (
    average_entropy,
    balanced_error_rate,
    random_expected_mse,
    success_rate,
)
from prsr.policies import (
    HeightDecisionMaker,
    IndependentDecisionMaker,
    OracleDecisionMaker,
    PayoffDecisionMaker,
    RandomDecisionMaker,
)

CARTON = (0.4, 0.4, 0.4)


class LowerSupportsHigher:
    """A stand-in classifier: P(SUPP(X, Y)) = p_hit when X is below Y in the same column.

    Features 1 and 3 of :func:`prsr.features.pair_features` are xmin(X) - xmin(Y)
    and zmin(X) - zmin(Y).
    """

    classes_ = np.array([False, True])

    def __init__(self, p_hit=0.9, p_miss=0.1):
        self.p_hit, self.p_miss = p_hit, p_miss
        self.calls = 0

    def predict_proba(self, F):
        self.calls += 1
        p = np.where((F[:, 3] < -0.1) & (np.abs(F[:, 1]) < 0.1), self.p_hit, self.p_miss)
        return np.column_stack([1 - p, p])


def tower_scene(n, x=0.0):
    boxes = [Box(CARTON, (x, 1.0, 0.2 + 0.4 * k)) for k in range(n)]
    support = np.triu(np.ones((n, n), bool), k=1)
    return boxes, support


class Scene:
    def __init__(self, boxes, support):
        self.boxes = boxes
        self.support = support
        self.points = np.zeros((0, 3))


@pytest.fixture
def two_towers():
    """Two towers of three side by side: box k of tower A supports the boxes above it."""
    a, sa = tower_scene(3, x=-0.5)
    b, sb = tower_scene(3, x=0.5)
    support = np.zeros((6, 6), bool)
    support[:3, :3] = sa
    support[3:, 3:] = sb
    return Scene(a + b, support)


def all_sets(scene, r):
    return sets_from_scene(scene, itertools.combinations(range(len(scene.boxes)), r), scene_id=7)


def test_sets_from_scene_takes_the_ground_truth_among_the_set(two_towers):
    (s,) = sets_from_scene(two_towers, [(0, 2, 4)], scene_id=3)
    assert s.indices == (0, 2, 4) and s.scene == 3
    # box 0 carries box 2 (same tower); box 4 is in the other tower
    np.testing.assert_array_equal(s.support, [[0, 1, 0], [0, 0, 0], [0, 0, 0]])
    assert s.costs.tolist() == [1, 0, 0]


@pytest.mark.parametrize("bad", [(0, 0), (0, 6), (-1,), ()])
def test_sets_from_scene_rejects_bad_indices(two_towers, bad):
    with pytest.raises(InvalidInputError, match="distinct box indices"):
        sets_from_scene(two_towers, [bad])


def test_incomplete_set_checks_support_shape():
    boxes, support = tower_scene(3)
    with pytest.raises(InvalidInputError, match="3 boxes"):
        IncompleteSet(boxes, np.zeros((0, 3)), support[:2, :2])


def test_evaluation_with_a_perfect_classifier(two_towers):
    sets = all_sets(two_towers, 3)
    clf = LowerSupportsHigher()
    ev = evaluate_sets(sets, default_makers(clf, random_state=0))
    assert ev.num_sets == 20
    # P is computed once per set, shared by the payoff and independent makers
    assert clf.calls == 20
    # The classifier is right on every pair, so the model-based makers are optimal.
    for name in ("SVM+payoff", "independent", "oracle", "height"):
        assert ev.mse(name) == 0.0
        assert ev.correct_rate(name) == 1.0
    np.testing.assert_array_equal(ev.success_rate, 1.0)
    np.testing.assert_array_equal(ev.balanced_error_rate, 0.0)
    # Direct reference for the per-set criteria and the closed form.
    for k, s in enumerate(sets):
        z = np.array([b.position[2] for b in s.boxes])
        x = np.array([b.position[0] for b in s.boxes])
        below = (z[:, None] < z[None, :] - 0.1) & (x[:, None] == x[None, :])
        P = np.where(below, 0.9, 0.1)
        np.fill_diagonal(P, 0)
        assert ev.average_entropy[k] == pytest.approx(average_entropy(P))
        assert ev.random_expected[k] == pytest.approx(random_expected_mse(s.support))
        assert ev.min_costs[k] == s.costs.min()
    pooled = ev.classifier_summary()
    supp = sum(int(s.support.sum()) for s in sets)
    assert pooled["pairs"] == 20 * 6 and pooled["supp_pairs"] == supp
    assert pooled["supp_success"] == 1.0 and pooled["not_supp_success"] == 1.0


def test_height_fails_where_the_payoff_succeeds():
    # A tall box with a carton leaning on its side: the tall box is the highest, but
    # removing it drops the leaning carton (ground truth by construction).
    tall = Box((0.4, 0.4, 1.4), (0.0, 1.0, 0.7))
    leaning = Box(CARTON, (0.45, 1.0, 0.25), (0, np.sin(-0.2), 0, np.cos(-0.2)))
    support = np.array([[False, True], [False, False]])
    s = IncompleteSet([tall, leaning], np.zeros((0, 3)), support)

    class Fixed(LowerSupportsHigher):
        def predict_proba(self, F):
            self.calls += 1
            p = np.array([0.8, 0.1])  # pairs (0, 1) and (1, 0)
            return np.column_stack([1 - p, p])

    makers = {
        "payoff": PayoffDecisionMaker(Fixed()),
        "height": HeightDecisionMaker(),
        "oracle": OracleDecisionMaker(),
    }
    ev = evaluate_sets([s], makers)
    assert ev.chosen["height"].tolist() == [0]
    assert ev.chosen["payoff"].tolist() == [1] == ev.chosen["oracle"].tolist()
    assert ev.mse("height") == 1.0 and ev.mse("payoff") == 0.0


def test_evaluation_metrics_match_direct_computation(two_towers, rng):
    """A noisy classifier: every number of the evaluation against the metric functions."""

    class Noisy(LowerSupportsHigher):
        def predict_proba(self, F):
            self.calls += 1
            p = super().predict_proba(F)[:, 1] + rng.normal(0, 0.25, len(F))
            p = np.clip(p, 0, 1)
            return np.column_stack([1 - p, p])

    sets = all_sets(two_towers, 4)
    makers = default_makers(Noisy(0.7, 0.3), random_state=5)
    ev = evaluate_sets(sets, makers)
    summary = ev.summary()
    for name in ev.makers:
        gaps = ev.chosen_costs[name] - ev.min_costs
        assert summary["makers"][name]["mse"] == pytest.approx(np.mean(gaps**2))
        assert summary["makers"][name]["correct_rate"] == pytest.approx(np.mean(gaps == 0))
        # the recorded chosen cost is the true cost of the recorded index
        for k, s in enumerate(sets):
            assert ev.chosen_costs[name][k] == s.costs[ev.chosen[name][k]]
    assert summary["makers"]["oracle"]["mse"] == 0.0
    assert summary["random_expected_mse"] == pytest.approx(
        np.mean([random_expected_mse(s.support) for s in sets])
    )
    assert np.all((ev.success_rate >= 0) & (ev.success_rate <= 1))
    assert np.all((ev.average_entropy >= 0) & (ev.average_entropy <= np.log(2) + 1e-12))


def test_criteria_come_from_the_shared_P(two_towers):
    sets = all_sets(two_towers, 3)[:4]
    seen = []

    class Recording(LowerSupportsHigher):
        def predict_proba(self, F):
            out = super().predict_proba(F)
            seen.append(out[:, 1].copy())
            return out

    clf = Recording(p_hit=0.6, p_miss=0.45)
    ev = evaluate_sets(sets, [PayoffDecisionMaker(clf), IndependentDecisionMaker(clf)])
    assert len(seen) == 4
    for k, s in enumerate(sets):
        rows, cols = np.nonzero(~np.eye(3, dtype=bool))
        P = np.zeros((3, 3))
        P[rows, cols] = seen[k]
        assert ev.success_rate[k] == pytest.approx(success_rate(P, s.support))
        assert ev.balanced_error_rate[k] == pytest.approx(balanced_error_rate(P, s.support))
        assert ev.average_entropy[k] == pytest.approx(average_entropy(P))


def test_binned_mse_matches_a_loop(two_towers, rng):
    sets = all_sets(two_towers, 3)
    ev = evaluate_sets(sets, {"random": RandomDecisionMaker(3), "oracle": OracleDecisionMaker()})
    assert np.all(np.isnan(ev.success_rate))  # no maker read P
    # Bin an arbitrary criterion by hand to check the binning.
    fake = ev.subset(np.arange(ev.num_sets))
    object.__setattr__(fake, "average_entropy", rng.uniform(0, 0.69, ev.num_sets))
    edges, mse, counts = fake.binned("average_entropy", "random")
    np.testing.assert_array_equal(edges, fig4_edges("average_entropy", fake.average_entropy))
    assert edges[0] <= fake.average_entropy.min() and edges[-1] >= fake.average_entropy.max()
    for b in range(len(edges) - 1):
        last = b == len(edges) - 2
        inside = (fake.average_entropy >= edges[b]) & (
            (fake.average_entropy <= edges[b + 1])
            if last
            else (fake.average_entropy < edges[b + 1])
        )
        assert counts[b] == inside.sum()
        if inside.any():
            gaps = fake.chosen_costs["random"][inside] - fake.min_costs[inside]
            assert mse[b] == pytest.approx(np.mean(gaps**2))
        else:
            assert np.isnan(mse[b])


def test_evaluate_sets_rejects_bad_input(two_towers):
    sets = all_sets(two_towers, 3)
    with pytest.raises(InvalidInputError, match="empty"):
        evaluate_sets([], {"oracle": OracleDecisionMaker()})
    with pytest.raises(InvalidInputError, match="IncompleteSet"):
        evaluate_sets(["set"], {"oracle": OracleDecisionMaker()})
    with pytest.raises(InvalidInputError, match="named 'random'"):
        evaluate_sets(sets, [RandomDecisionMaker(0), RandomDecisionMaker(1)])
    with pytest.raises(InvalidInputError, match="DecisionMaker"):
        evaluate_sets(sets, {"x": object()})
    ev = evaluate_sets(sets, {"oracle": OracleDecisionMaker()})
    with pytest.raises(InvalidInputError, match="no decision maker"):
        ev.mse("random")
    with pytest.raises(InvalidInputError, match="criterion"):
        ev.binned("accuracy", "oracle")


# ------------------------------------------------------------ with the simulator


def test_real_configuration_has_the_designed_support():
    """The rebuilt Fig. 6a pile, labelled by removal tests, has the relations it was built for."""
    from prsr.evaluation import REAL_BOX_TYPES, real_configuration, real_configuration_scene

    boxes = real_configuration()
    assert {b.size for b in boxes} == {size for size, _ in REAL_BOX_TYPES}
    scene = real_configuration_scene()
    # Boxes numbered 1..7 as in the docs: 1 and 2 carry the bridge 3 and the box 4 on it,
    # 2 carries the carton 6 leaning on its side, 1 and 5 carry the tilted carton 7.
    designed = {(1, 3), (1, 4), (1, 7), (2, 3), (2, 4), (2, 6), (3, 4), (5, 7)}
    got = {(int(i) + 1, int(j) + 1) for i, j in np.argwhere(scene.support)}
    assert got == designed
    assert scene.detectable.tolist() == list(range(7))
    # settling barely moves the registered poses (they are at rest)
    moved = [
        np.linalg.norm(np.subtract(a.position, b.position)) for a, b in zip(boxes, scene.boxes)
    ]
    assert max(moved) < 0.01


TINY = {
    "sim_test_scenes": 3,
    "sim_num_sets": 20,
    "sim_train_scenes": 4,
    "sim_train_sets_per_scene": 10,
    "sim_layout": {"min_boxes": 10, "max_boxes": 14},
    "real_train_scenes": 4,
    "piles": 1,
    "pile_sensor": {"resolution": [160, 120]},
    "classifier_options": {"param_grid": {"C": [10.0], "gamma": [0.03]}, "cv": 2},
}


@pytest.fixture(scope="module")
def tiny_reproduction(tmp_path_factory):
    from prsr.evaluation import reproduce

    out = tmp_path_factory.mktemp("evaluation")
    return out, reproduce(out, small=True, settings=TINY, classifier="train", quiet=True)


def _check_directions(summary, random_expected):
    makers = summary["makers"]
    # the oracle is best, and perfect
    assert makers["oracle"]["mse"] == 0.0 and makers["oracle"]["correct_rate"] == 1.0
    for m in makers.values():
        assert m["mse"] >= makers["oracle"]["mse"]
        assert m["correct_rate"] <= 1.0
    # the paper's decision maker beats a random choice (its exact expectation)
    assert makers["SVM+payoff"]["mse"] < random_expected


@pytest.mark.slow
def test_reduced_reproduction_end_to_end(tiny_reproduction):
    import json

    out, results = tiny_reproduction
    assert json.loads((out / "results.json").read_text())["settings"]["sim_num_sets"] == 20
    md = (out / "results.md").read_text()
    assert md.startswith("## Simulated evaluation, random sets (20 sets")
    assert "## Simulated evaluation, local sets (20 sets" in md
    assert "| SVM+payoff - random |" in md and "913 not-SUPP and 457 SUPP" in md
    for name in ("eval_fig4.png", "eval_fig4_local.png", "eval_fig6.png"):
        assert (out / "figures" / name).stat().st_size > 10_000
    supp_share = {}
    for key in ("simulated", "simulated_local"):
        sim = results[key]["summary"]
        assert sim["sets"] == 20
        _check_directions(sim, sim["random_expected_mse"])
        c = sim["classifier"]
        supp_share[key] = c["supp_pairs"] / c["pairs"]
        assert results[key]["classifier"]["pairs_from"] == f"{results[key]['protocol']} sets"
        # the paired counts, recomputed from the per-set record
        sets = results[key]["sets"]
        gap = {
            k: (np.array(v) - np.array(sets["min_costs"])) ** 2
            for k, v in sets["chosen_costs"].items()
        }
        for comp in results[key]["paired"]:
            d = gap[comp["maker"]] - gap[comp["baseline"]]
            assert (comp["a_better"], comp["b_better"]) == (int((d < 0).sum()), int((d > 0).sum()))
            assert comp["mean_difference"] == pytest.approx(d.mean())
            assert comp["ci"][0] <= comp["mean_difference"] <= comp["ci"][1]
            assert 0 <= comp["sign_test_p"] <= 1 and 0 <= comp["wilcoxon_p"] <= 1
    # neighbours rest on each other: local sets hold more SUPP pairs
    assert supp_share["simulated_local"] > supp_share["simulated"]
    real = results["real"]
    assert real["true_costs"] == [3, 3, 1, 0, 1, 0, 0]
    counts = {}
    for r, entry in real["per_size"].items():
        s = entry["summary"]
        counts[r] = s["sets"]
        _check_directions(s, s["random_expected_mse"])
    assert counts == {"3": 35, "4": 35, "5": 21}
    assert real["worst_mse"]["SVM+payoff"] < real["worst_mse"]["random_expected"]
    # the drawn piles: accepted by their cost structure, every set of every pile
    piles = results["piles"]
    assert len(piles["piles"]) == 1 and piles["piles"][0]["accepted"]
    assert max(piles["piles"][0]["true_costs"]) >= 4
    assert (out / "figures" / "eval_fig6_piles.png").stat().st_size > 10_000
    assert "## Fig. 6 on 1 drawn piles" in md
    for cond in piles["conditions"].values():
        for r, entry in cond["per_size"].items():
            s = entry["summary"]
            assert s["sets"] == {"3": 35, "4": 35, "5": 21}[r]
            assert s["makers"]["oracle"]["mse"] == 0.0
            for m, per_pile in entry["per_pile_mse"].items():
                assert per_pile == [pytest.approx(s["makers"][m]["mse"])]  # one pile
    r5 = piles["conditions"]["exact boxes"]["per_size"]["5"]["summary"]
    assert r5["random_expected_mse"] == pytest.approx(piles["piles"][0]["random_mse_r5"])


@pytest.mark.slow
def test_reduced_reproduction_reuses_its_scenes_and_repeats(tiny_reproduction):
    from prsr.evaluation import reproduce

    out, first = tiny_reproduction
    again = reproduce(out, small=True, settings=TINY, classifier="train", quiet=True)
    assert again["simulated"]["summary"] == first["simulated"]["summary"]
    assert again["simulated_local"]["paired"] == first["simulated_local"]["paired"]
    assert again["real"]["per_size"] == first["real"]["per_size"]
    # the second run simulated nothing: it read the cached scenes
    assert again["timing_s"]["simulated: test scenes"] < 0.5 * max(
        1.0, first["timing_s"]["simulated: test scenes"]
    )


@pytest.mark.slow
def test_reduced_reproduction_with_the_recommended_maker_keeps_the_papers_numbers(
    tiny_reproduction,
):
    from prsr.evaluation import reproduce

    out, first = tiny_reproduction
    extra = reproduce(
        out, small=True, settings=TINY, classifier="train", quiet=True, recommended=True
    )
    assert extra["settings"]["recommended"] is True and "recommended" not in first["settings"]
    for key in ("simulated", "simulated_local"):
        old, new = first[key], extra[key]
        assert list(new["summary"]["makers"]) == [
            *old["summary"]["makers"],
            "recommended",
            "recommended, no unseen load",
        ]
        for name, numbers in old["summary"]["makers"].items():
            assert new["summary"]["makers"][name] == numbers
        assert new["paired"][: len(old["paired"])] == old["paired"]
        assert {(c["maker"], c["baseline"]) for c in new["paired"][len(old["paired"]) :]} == {
            ("recommended", "SVM+payoff"),
            ("recommended, no unseen load", "SVM+payoff"),
            ("recommended", "height"),
        }
        for name, costs in old["sets"]["chosen_costs"].items():
            assert new["sets"]["chosen_costs"][name] == costs
    assert extra["real"]["per_size"] == first["real"]["per_size"]  # not evaluated there
    assert "| recommended - SVM+payoff |" in (out / "results.md").read_text()


def test_reproduce_rejects_bad_settings(tmp_path):
    from prsr.evaluation import reproduce

    with pytest.raises(InvalidInputError, match="unknown settings"):
        reproduce(tmp_path, settings={"scenes": 3}, quiet=True)
    with pytest.raises(InvalidInputError, match="classifier"):
        reproduce(tmp_path, classifier="svm", quiet=True)
    with pytest.raises(InvalidInputError, match="protocol must be"):
        reproduce(tmp_path, protocol="near", quiet=True)
    with pytest.raises(InvalidInputError, match="recommended must be True or False"):
        reproduce(tmp_path, recommended="yes", quiet=True)


def test_cli_evaluate_bad_input(capsys):
    from prsr.cli import main

    assert main(["evaluate", "--seed", "-1", "--quiet"]) == 2
    assert "--seed" in capsys.readouterr().err
    assert main(["evaluate", "--processes", "0", "--quiet"]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--classifier", "svm"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--protocol", "near"])
    assert exc.value.code == 2


def test_simulated_experiment_tops_up_from_scenes_with_more_sets():
    from types import SimpleNamespace

    from prsr.evaluation import simulated_experiment

    def scene(seed, n_detectable):
        boxes = [Box(CARTON, (0.5 * k, 1.0, 0.2)) for k in range(10)]
        return SimpleNamespace(
            boxes=boxes,
            points=np.zeros((0, 3)),
            support=np.zeros((10, 10), bool),
            seed=seed,
            detectable=np.arange(n_detectable),
        )

    # 6, 21 and 56 distinct sets of 5 (strict subsets): thirty sets need 6 + 12 + 12
    scenes = [scene(10, 6), scene(11, 7), scene(12, 8)]
    ev = simulated_experiment(scenes, LowerSupportsHigher(), num_sets=30, random_state=0)
    assert ev.num_sets == 30
    assert np.bincount(ev.scene - 10).tolist() == [6, 12, 12]
    assert len(set(zip(ev.scene.tolist(), ev.indices))) == 30  # all distinct
    with pytest.raises(InvalidInputError, match="only 83 distinct random sets"):
        simulated_experiment(scenes, LowerSupportsHigher(), num_sets=84)
    # local sets of boxes in a row: each box and its 4 nearest, distinct ones only
    from prsr.scene.local_sets import local_incomplete_sets

    local = simulated_experiment(
        scenes, LowerSupportsHigher(), num_sets=6, protocol="local", random_state=0
    )
    allowed = {
        (sc.seed, tuple(x.tolist())) for sc in scenes for x in local_incomplete_sets(sc, 5, None)
    }
    assert set(zip(local.scene.tolist(), local.indices)) <= allowed
    assert len(allowed) == 2 + 3 + 4  # rows of 6, 7 and 8 boxes
    with pytest.raises(InvalidInputError, match="only 9 distinct local sets"):
        simulated_experiment(scenes, LowerSupportsHigher(), num_sets=10, protocol="local")


def test_transitive_truth_is_recorded():
    boxes, _ = tower_scene(3)
    chain = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 0]], bool)  # 0 moves 1, 1 moves 2, 0 not 2
    sets = [
        IncompleteSet(boxes, np.zeros((0, 3)), chain),
        IncompleteSet(boxes, np.zeros((0, 3)), np.triu(np.ones((3, 3), bool), 1)),
    ]
    ev = evaluate_sets(sets, {"height": HeightDecisionMaker(), "oracle": OracleDecisionMaker()})
    assert ev.transitive_truth.tolist() == [False, True]
    summary = ev.summary()
    assert summary["transitive_truth_share"] == 0.5
    # height takes the top box in both: cost 0 in each
    assert summary["makers"]["height"]["mse_transitive_truth"] == 0.0


def test_registration_errors_have_the_requested_spread():
    from prsr.evaluation import registration_errors

    boxes = [Box(CARTON, (0.0, 1.0, 0.2))] * 2000
    seen = registration_errors(boxes, 0.02, 5.0, random_state=1)
    shift = np.array([b.position for b in seen]) - [0.0, 1.0, 0.2]
    # sd of 2000 draws is within 5 % of 0.02 (its relative standard error is 1.6 %)
    np.testing.assert_allclose(shift.std(axis=0), 0.02, rtol=0.05)
    yaw = np.degrees([2 * np.arctan2(b.orientation[2], b.orientation[3]) for b in seen])
    np.testing.assert_allclose(yaw.std(), 5.0, rtol=0.05)
    assert all(b.size == CARTON for b in seen)
    assert registration_errors(boxes[:3], 0.0, 0.0, random_state=0) == boxes[:3]
    with pytest.raises(InvalidInputError, match="position_sigma"):
        registration_errors(boxes, -1.0, 0.0)


def test_registration_errors_in_size_keep_the_pose_draws():
    from prsr.evaluation import registration_errors

    boxes = [Box(CARTON, (0.0, 1.0, 0.2))] * 2000
    pose_only = registration_errors(boxes, 0.02, 5.0, random_state=1)
    both = registration_errors(boxes, 0.02, 5.0, random_state=1, size_sigma=0.01)
    # the first box's pose is drawn before its size: identical
    assert both[0].position == pose_only[0].position
    sizes = np.array([b.size for b in both]) - np.asarray(CARTON)
    np.testing.assert_allclose(sizes.std(axis=0), 0.01, rtol=0.05)
    np.testing.assert_allclose(sizes.mean(axis=0), 0.0, atol=0.002)
    with pytest.raises(InvalidInputError, match="size_sigma"):
        registration_errors(boxes, 0.0, 0.0, size_sigma=-0.1)
