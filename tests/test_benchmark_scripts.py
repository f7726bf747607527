"""The pure parts of the development-run scripts of ``benchmarks/`` that regenerate
sections of docs/decisions.md: markers, seeds, the ablation's paired statistics and
the failure analysis's causes and totals."""

import collections
import doctest
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats


@pytest.fixture(scope="module")
def scripts(benchmark_scripts):
    return benchmark_scripts(
        shared="_shared",
        ablation="ablation_recommended",
        analysis="analyse_decisions",
        undetected="analyse_undetected",
        upper="upper_bound_phantoms",
    )


def test_the_doctests_of_the_shared_helpers_pass(scripts):
    assert doctest.testmod(scripts.shared).failed == 0


def test_a_block_replaces_only_what_lies_between_its_markers(scripts, tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# T\n\nbefore\n<!-- a:start -->\nold\n<!-- a:end -->\nafter\n")
    scripts.shared.replace_block(page, "a", "new\ntable")
    assert page.read_text() == (
        "# T\n\nbefore\n<!-- a:start -->\n\nnew\ntable\n\n<!-- a:end -->\nafter\n"
    )
    scripts.shared.replace_block(page, "b", "other")  # absent: appended
    assert page.read_text().endswith("after\n\n<!-- b:start -->\n\nother\n\n<!-- b:end -->\n")
    page.write_text("<!-- a:start -->\n<!-- a:end -->\n<!-- a:start -->\n")
    with pytest.raises(SystemExit, match="once each"):
        scripts.shared.replace_block(page, "a", "x")


@pytest.mark.parametrize("text", ["1616:30", "7:6,5150:30", "7:0", "7-6"])
def test_the_evaluation_seeds_and_bad_items_are_refused(scripts, text):
    with pytest.raises(SystemExit, match="--seeds"):
        scripts.shared.parse_seeds(text)


def test_the_ablation_pairs_by_container_as_a_paired_t_test_does(scripts, rng):
    keys = [(7, s) for s in range(9)]
    full = rng.integers(0, 10, size=9)
    other = full + rng.integers(-3, 4, size=9)
    damage = {
        ("perfect", "recommended"): dict(zip(keys, full.tolist())),
        ("perfect", "no unseen load"): dict(zip(keys, other.tolist())),
    }
    # a container that one variant did not unload (a failed run) is left out
    damage[("perfect", "no unseen load")][(8, 99)] = 3
    rows, dropped = scripts.ablation.paired_rows(
        damage, ["perfect"], ["recommended", "no unseen load"]
    )
    assert dropped == {"perfect": [(8, 99)]}
    base, row = rows
    assert base["damage"] == pytest.approx(full.mean()) and "difference" not in base
    ci = stats.ttest_rel(other, full).confidence_interval(0.95)
    mean, lo, hi = row["difference"]
    assert mean == pytest.approx((other - full).mean())
    assert (lo, hi) == pytest.approx((ci.low, ci.high))
    d = other - full
    assert (row["fewer"], row["equal"], row["more"]) == (
        int((d < 0).sum()),
        int((d == 0).sum()),
        int((d > 0).sum()),
    )
    table = scripts.ablation.format_rows(rows)
    assert f"{row['fewer']} / {row['equal']} / {row['more']}" in table.splitlines()[-1]


def test_each_moved_box_gets_the_cause_the_truth_and_p_give(scripts):
    # state of 5 boxes (ids 10..14); 10 chosen; detected 10, 11, 12, 13 (14 is not).
    # truth: 10 directly supports 11 and 12, 12 supports 13 (so 10 supports 13 through 12)
    ids = [10, 11, 12, 13, 14]
    pos = {b: k for k, b in enumerate(ids)}
    direct = np.zeros((5, 5), bool)
    direct[0, 1] = direct[0, 2] = direct[2, 3] = True
    support = direct.copy()
    support[0, 3] = True
    truth = SimpleNamespace(support=support, direct=direct)
    detected = [10, 11, 12, 13]
    P = np.full((4, 4), 0.1)
    P[0, 2] = 0.8  # 10 -> 12 estimated; 10 -> 11 missed; 10 -> 13 (chain) under 0.5
    moved = (11, 12, 13, 14)
    causes = scripts.analysis.classify(moved, 10, detected, truth, P, pos)
    assert causes == collections.Counter(
        {"SUPP missed": 1, "supported, estimated": 1, "propagation": 1, "undetected": 1}
    )
    # a detected box the chosen one does not support: a label artefact
    truth.support[0, 3] = False
    causes = scripts.analysis.classify((13,), 10, detected, truth, P, pos)
    assert causes == collections.Counter({"label artefact": 1})
    # a state without labels (not at rest): only the undetected boxes get a cause
    causes = scripts.analysis.classify(moved, 10, detected, None, P, pos)
    assert causes == collections.Counter({"unlabelled": 3, "undetected": 1})


def test_the_totals_add_up_over_containers(scripts):
    rec = {
        "detection": "perfect",
        "policy": "height",
        "damage": 3,
        "move_steps": 2,
        "failures": [
            {
                "moved": 3,
                "oracle_moved": 0,
                "causes": {"undetected": 2, "label artefact": 1},
                "spurious": True,
            },
        ],
    }
    other = {**rec, "damage": 1, "move_steps": 1, "failures": []}
    table = scripts.analysis.aggregate([rec, other, {**rec, "policy": "payoff"}])
    agg = table[("perfect", "height")]
    assert (agg["containers"], agg["damage"], agg["move steps"]) == (2, 4, 3)
    assert (agg["failure steps"], agg["boxes moved"], agg["undetected"]) == (1, 3, 2)
    assert agg["spurious SUPP"] == 1 and agg["SUPP missed"] == 0
    line = scripts.analysis.format_table(table).splitlines()[2]
    assert line == "| perfect | height | 2 | 4 | 3 | 1 | 3 | 0 | 2 | 1 | 0 | 0 | 0 | 0 | 1 |"
    assert "height 3 (2 undetected, 1 label artefact)" in scripts.analysis.shares(table)


def test_a_state_key_tells_states_and_detected_sets_apart(scripts):
    from prsr import Box

    a = [Box((0.4, 0.4, 0.4), (0, 2, 0.2)), Box((0.4, 0.4, 0.4), (0, 2, 0.6))]
    moved = [a[0], Box((0.4, 0.4, 0.4), (0, 2, 0.6001))]
    key = scripts.analysis.state_key
    assert key(a, [0, 1]) == key(list(a), np.array([0, 1]))
    assert key(a, [0, 1]) != key(moved, [0, 1])
    assert key(a, [0, 1]) != key(a, [1])


def test_undetected_boxes_are_placed_against_the_chosen_box(scripts):
    from prsr import Box

    u = scripts.undetected
    chosen = u._aabb(Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.6)))  # z from 0.4 to 0.8
    row = {"dz": -0.8, "top": 0.0, "gap": 0.0}  # the box under it, touching
    assert u.place(row) == "below"
    assert u.place({"dz": 0.0, "top": 0.8, "gap": 0.0}) == "above"  # on its top
    assert u.place({"dz": -0.4, "top": 0.4, "gap": 0.005}) == "beside"
    assert u.place({"dz": -0.4, "top": 0.4, "gap": 0.2}) == "apart"
    under = u._aabb(Box((0.4, 0.4, 0.4), (0.1, 2.0, 0.2)))
    aside = u._aabb(Box((0.4, 0.4, 0.4), (0.5, 2.0, 0.6)))
    assert u._overlaps(chosen, under) and not u._overlaps(chosen, aside)
    rows = [
        {**row, "visible": True, "on_chosen": False, "load_seen": False, "phantom": True},
        {"dz": -0.4, "top": 0.4, "gap": 0.0, "visible": True, "on_chosen": True,
         "load_seen": True, "phantom": False},
        {"dz": -0.4, "top": 0.4, "gap": 0.3, "visible": False, "on_chosen": None,
         "load_seen": False, "phantom": False},
    ]  # fmt: skip
    record = {"detection": "incomplete", "policy": "recommended", "undetected": rows}
    lines = u.table([record]).splitlines()
    assert lines[0].split(" | ")[3:6] == ["boxes", "on chosen", "not on chosen"]
    # hidden: 1 box, unlabelled, apart; visible: 2 boxes, one on the chosen box (beside
    # it, load seen), one not (below it, under a phantom)
    assert (
        lines[2] == "| incomplete | recommended | hidden | 1 | 0 | 0 | 1 | 0 | 0 | 0 | 1 | 0 | 0 |"
    )
    assert (
        lines[3] == "| incomplete | recommended | visible | 2 | 1 | 1 | 0 | 0 | 1 | 1 | 0 | 1 | 1 |"
    )


def test_the_upper_bound_hands_the_check_the_true_undetected_boxes(scripts):
    from prsr import Box

    boxes = [Box((0.4, 0.4, 0.4), (x, 2.0, 0.2)) for x in (0.0, 0.5, 1.0)]
    g = np.linspace(-0.15, 0.15, 5)
    face = np.array([(0.5 + u, 1.8, 0.2 + v) for u in g for v in g])  # 25 points on box 1
    step = SimpleNamespace(boxes=boxes, detected_index=np.array([0]), points=face)
    # box 1 shows 25 points, box 2 none: visible holds box 1, all holds both
    assert scripts.upper.true_phantoms(step, "visible") == [boxes[1]]
    assert scripts.upper.true_phantoms(step, "all") == boxes[1:]
    few = SimpleNamespace(**{**vars(step), "points": face[: scripts.upper.MIN_POINTS - 1]})
    assert scripts.upper.true_phantoms(few, "visible") == []


def test_a_variants_check_fields_reach_the_loops_check_and_only_while_inside(
    benchmark_scripts,
):
    study = benchmark_scripts(study="study_recommended").study
    from prsr.experiments._loop_policies import make_policy

    with study._check_fields({"duration": 1.0}):
        inside = make_policy("recommended", None, "auto", {})
    after = make_policy("recommended", None, "auto", {})
    assert inside.check.check.duration == 1.0
    assert after.check.check.duration == 0.5  # the shipped CHECK_DURATION again


def test_the_fidelity_tables_oracle_takes_the_highest_still_box_else_the_least(
    benchmark_scripts,
):
    fidelity = benchmark_scripts(fidelity="check_fidelity").fidelity

    def rows(counts, heights):
        return [{"box": k, "height": h, "c": c} for k, (c, h) in enumerate(zip(counts, heights))]

    assert fidelity._oracle(rows([0, 2, 0], [0.2, 1.0, 0.6]), "c") == 2  # highest of the still
    assert fidelity._oracle(rows([0, 0, 1], [0.6, 0.6, 1.0]), "c") == 0  # equal: first
    assert fidelity._oracle(rows([3, 1, 1], [1.0, 0.2, 0.6]), "c") == 2  # none still: least
