"""Closed-loop unloading: the loop, the detection models, the metrics and the command."""

import dataclasses
import json
import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from prsr import Box, cli
from prsr.exceptions import InvalidInputError, SimulationError
from prsr.sim import generate_scene, removal_test, remove_box, simulate_configuration
from prsr.unload import (
    MIN_DETECTED_SIZE,
    POLICIES,
    DetectionModel,
    container_scenes,
    detection_model,
    mean_ci,
    plot_unloading,
    unload,
    unload_containers,
)

SMALL = {"min_boxes": 7, "max_boxes": 7, "resolution": (80, 60)}


@pytest.fixture(scope="module")
def small_scene():
    return generate_scene(4, **SMALL)


def _without_times(result) -> dict:
    d = result.to_dict()
    d.pop("stage_seconds")
    d["metrics"].pop("seconds_per_step")
    for s in d["steps"]:
        s.pop("times")
    return d


def _check_invariants(result, scene):
    removed = [s.chosen for s in result.steps]
    assert len(set(removed)) == len(removed)  # a box is taken out once
    fell = [i for s in result.steps for i in s.fell_out]
    # every box is taken out, fell out of the door, or is still there
    assert sorted(removed + fell + list(result.remaining)) == list(range(scene.n))
    for s in result.steps:
        assert s.chosen in s.detected
        assert set(s.detected) <= set(s.visible)
        assert set(s.fell_out) <= set(s.moved)
        assert all(d > 0 for d in s.displacement)
    if result.stop_reason == "empty":
        assert not result.remaining


@pytest.mark.parametrize("policy", POLICIES)
def test_every_policy_unloads_a_small_container_reproducibly(small_scene, policy):
    first = unload(small_scene, policy, "incomplete+noisy", random_state=7)
    again = unload(small_scene, policy, "incomplete+noisy", random_state=7)
    assert _without_times(first) == _without_times(again)
    _check_invariants(first, small_scene)
    assert first.steps and first.stop_reason in ("empty", "none visible")
    # Replay the recorded choices straight through the simulator: the loop's
    # bookkeeping of ids, moves and boxes that fell out must match it.
    boxes, ids = list(small_scene.boxes), list(range(small_scene.n))
    for s in first.steps:
        r = remove_box(boxes, ids.index(s.chosen))
        kept_ids = [ids[k] for k in r.kept]
        moved = {kept_ids[m] for m in np.flatnonzero(r.moved)}
        assert moved <= set(s.moved)
        assert set(s.moved) - moved <= set(s.fell_out)
        boxes = [b for b, i in zip(r.boxes, kept_ids, strict=True) if i not in s.fell_out]
        ids = [i for i in kept_ids if i not in s.fell_out]
    assert tuple(ids) == first.remaining


def test_another_seed_changes_the_random_parts(small_scene):
    a = unload(small_scene, "random", "incomplete", random_state=1)
    b = unload(small_scene, "random", "incomplete", random_state=2)
    assert [s.detected for s in a.steps] != [s.detected for s in b.steps] or [
        s.chosen for s in a.steps
    ] != [s.chosen for s in b.steps]


ORACLE_SEEDS = (0, 1, 2, 3)


@pytest.fixture(scope="module")
def oracle_and_random():
    runs = {}
    for seed in ORACLE_SEEDS:
        scene = generate_scene(seed, min_boxes=12, max_boxes=12, resolution=(80, 60))
        runs[seed] = (
            unload(scene, "oracle", random_state=seed),
            unload(scene, "random", random_state=seed),
        )
    return runs


@pytest.mark.parametrize("seed", ORACLE_SEEDS)
def test_oracle_does_no_worse_than_random(oracle_and_random, seed):
    oracle, rand = oracle_and_random[seed]
    assert oracle.metrics()["damage"] <= rand.metrics()["damage"]


def test_oracle_choice_is_the_minimum_of_all_removal_tests(small_scene):
    # the oracle stops at the first box (from the top) whose removal moves nothing;
    # testing every detected box must give the same choice
    first = unload(small_scene, "oracle", max_steps=1).steps[0]
    boxes = list(small_scene.boxes)
    costs = {i: int(removal_test(boxes, remove=i).moved.sum()) for i in first.detected}
    best = min(costs.values())
    ties = [i for i in first.detected if costs[i] == best]
    assert first.chosen == max(ties, key=lambda i: (boxes[i].position[2], -i))
    assert first.info["expected_cost"] == best
    assert 1 <= first.info["tested"] <= len(first.detected)


def test_random_knocks_boxes_over_in_these_containers(oracle_and_random):
    # keeps the test above from being vacuous: on its containers, random damages some
    assert sum(r.metrics()["damage"] for _, r in oracle_and_random.values()) > 0


def test_tower_is_unloaded_top_first_without_damage_by_the_payoff_policy():
    tower = [Box((0.6, 0.4, 0.4), (0.0, 3.0, 0.2 + 0.4 * k)) for k in range(4)]
    scene = simulate_configuration(tower)
    # removal tests agree that each box carries every box above it
    assert np.array_equal(scene.support, np.triu(np.ones((4, 4), bool), 1))
    result = unload(scene, "payoff", "perfect")
    assert [s.chosen for s in result.steps] == [3, 2, 1, 0]
    assert result.metrics()["damage"] == 0
    assert result.stop_reason == "empty"
    # and taking the bottom box first (what the height rule avoids) does damage
    assert remove_box(list(scene.boxes), 0).moved.all()


def test_the_recommended_policy_with_memory_recalls_boxes_missed_now_and_is_reproducible(
    small_scene,
):
    runs = [
        unload(small_scene, "recommended", "incomplete", random_state=2, memory=True)
        for _ in range(2)
    ]
    assert _without_times(runs[0]) == _without_times(runs[1])
    _check_invariants(runs[0], small_scene)
    recalled = [s.info["recalled"] for s in runs[0].steps]
    assert recalled[0] == 0 and sum(recalled) > 0  # nothing to remember at the first scan
    seen, gone = set(), set()
    for s in runs[0].steps:
        # a recalled box was detected before, is missed now and has not been taken out
        assert s.info["recalled"] <= len(seen - set(s.detected) - gone)
        assert s.chosen in s.detected  # remembered boxes are context, never chosen
        seen |= set(s.detected)
        gone |= {s.chosen, *s.fell_out}


@pytest.mark.parametrize(("policy", "memory"), [("height", True), ("recommended", "yes")])
def test_memory_is_refused_where_it_does_not_apply(small_scene, policy, memory):
    with pytest.raises(InvalidInputError, match="memory must be True or False, for the rec"):
        unload(small_scene, policy, "incomplete", memory=memory)


def test_step_limit_stops_the_loop(small_scene):
    r = unload(small_scene, "height", max_steps=2)
    assert len(r.steps) == 2 and r.stop_reason == "step limit"
    assert len(r.remaining) == small_scene.n - 2 - sum(len(s.fell_out) for s in r.steps)
    assert r.unreachable == 0


# ------------------------------------------------------------------ detection models


def _row(n):
    return [Box((0.4, 0.4, 0.4), (-1.0 + 0.45 * k, 2.0, 0.2)) for k in range(n)]


def test_perfect_detection_reports_every_visible_box_as_it_is():
    boxes = _row(5)
    idx, det = DetectionModel().detect(boxes, [4, 1, 3], random_state=0)
    assert idx.tolist() == [1, 3, 4]
    assert det == [boxes[1], boxes[3], boxes[4]]


def test_incomplete_detection_rate_and_at_least_one():
    boxes = _row(10)
    model = detection_model("incomplete", rate=0.3)
    rng = np.random.default_rng(0)
    counts = np.array([len(model.detect(boxes, range(10), rng)[0]) for _ in range(3000)])
    assert counts.min() >= 1
    # mean of Binomial(10, 0.3) conditioned on >= 1 (the empty draw becomes one box)
    p0 = 0.7**10
    expected = 10 * 0.3 + p0
    sd = math.sqrt(10 * 0.3 * 0.7 / 3000)
    assert abs(counts.mean() - expected) < 5 * sd
    few = detection_model("incomplete", rate=0.01)
    assert all(len(few.detect(boxes, [2, 5], s)[0]) == 1 for s in range(50))


def test_noisy_detection_errors_have_the_given_spread():
    box = Box((0.6, 0.4, 0.4), (0.0, 2.0, 0.2), orientation=(0.0, 0.0, 0.0, 1.0))
    model = DetectionModel(pos_noise=0.03, yaw_noise=4.0, size_noise=0.02)
    rng = np.random.default_rng(1)
    det = [model.detect([box], [0], rng)[1][0] for _ in range(4000)]
    dpos = np.array([d.position for d in det]) - np.asarray(box.position)
    dsize = np.array([d.size for d in det]) - np.asarray(box.size)
    yaw = np.degrees([Rotation.from_quat(d.orientation).as_rotvec()[2] for d in det])
    tilt = [Rotation.from_quat(d.orientation).as_rotvec()[:2] for d in det]
    for err, sigma in ((dpos, 0.03), (dsize, 0.02), (yaw[:, None], 4.0)):
        assert np.all(np.abs(err.mean(axis=0)) < 5 * sigma / math.sqrt(len(det)))
        assert np.allclose(err.std(axis=0), sigma, rtol=0.06)
    assert np.abs(tilt).max() < 1e-9  # yaw noise turns about the vertical only


def test_noisy_sizes_are_clipped_and_draws_are_seeded():
    box = Box((0.05, 0.05, 0.05), (0.0, 2.0, 0.025))
    model = DetectionModel(size_noise=1.0)
    det = [model.detect([box], [0], s)[1][0] for s in range(200)]
    assert min(min(d.size) for d in det) == MIN_DETECTED_SIZE
    assert model.detect([box], [0], 5)[1] == model.detect([box], [0], 5)[1]


def test_detection_names_and_defaults():
    assert detection_model("perfect") == DetectionModel()
    assert detection_model("incomplete").rate == 0.5
    noisy = detection_model("noisy", yaw_noise=1.0)
    assert (noisy.rate, noisy.pos_noise, noisy.yaw_noise, noisy.size_noise) == (1, 0.02, 1, 0.01)
    assert detection_model("incomplete+noisy", rate=0.2).name == "incomplete+noisy"
    assert DetectionModel(rate=0.5).label == "incomplete (rate 0.5)"


# ------------------------------------------------------------------ aggregation


def test_mean_ci_is_the_student_t_interval():
    x = np.array([3.0, 1.0, 4.0, 1.0, 5.0, 9.0])
    mean, lo, hi = mean_ci(x, 0.9)
    ref = stats.t.interval(0.9, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    assert mean == pytest.approx(x.mean())
    assert (lo, hi) == pytest.approx(ref)
    assert math.isnan(mean_ci([2.0])[1])
    assert mean_ci([2.0, 2.0]) == (2.0, 2.0, 2.0)


def test_study_summary_matches_the_runs_and_pairs_containers():
    tiny = {**SMALL, "min_boxes": 4, "max_boxes": 4}
    study = unload_containers(
        3, ["height", "random"], ["perfect", "incomplete"], random_state=3, scene_options=tiny
    )
    assert len(study.results) == 12 and not study.failures
    rows = {(r["policy"], r["detection"]): r for r in study.summary()}
    assert set(rows) == {
        (p, d) for p in ("height", "random") for d in ("perfect", "incomplete (rate 0.5)")
    }
    runs = study.select("random", "incomplete (rate 0.5)")
    damage = [r.metrics()["damage"] for r in runs]
    assert rows[("random", "incomplete (rate 0.5)")]["damage"] == pytest.approx(mean_ci(damage))
    # the same three containers under every policy
    assert len({r.scene_seed for r in study.results}) == 3
    h = {r.scene_seed: r.metrics()["steps"] for r in study.select("height", "perfect")}
    q = {r.scene_seed: r.metrics()["steps"] for r in study.select("random", "perfect")}
    diff = study.paired_difference("steps", "height", "random", "perfect")
    assert diff == pytest.approx(mean_ci([h[s] - q[s] for s in h]))
    # given scenes: the same containers, the same runs
    scenes = container_scenes(3, random_state=3, scene_options=tiny)
    again = unload_containers(scenes, ["height"], ["perfect"], random_state=3)
    assert [_without_times(r) for r in again.results] == [
        _without_times(r) for r in study.select("height", "perfect")
    ]


def test_process_pool_gives_the_serial_results():
    kw = {"random_state": 5, "scene_options": {**SMALL, "min_boxes": 4, "max_boxes": 4}}
    serial = unload_containers(2, ["random", "height"], ["incomplete"], **kw)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        pooled = unload_containers(2, ["random", "height"], ["incomplete"], executor=pool, **kw)
    assert [_without_times(r) for r in serial.results] == [
        _without_times(r) for r in pooled.results
    ]


def test_plot_unloading_draws_one_panel_per_step(small_scene):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = unload(small_scene, "height", record_frames=True)
    assert len(r.frames) == len(r.steps) + 1
    fig = plot_unloading(r, steps=[0, 1, len(r.steps)])
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert len(shown) == 3
    assert len(shown[0].patches) == small_scene.n
    assert len(shown[2].patches) == len(r.remaining)
    plt.close(fig)
    with pytest.raises(InvalidInputError, match="record_frames=True"):
        plot_unloading(unload(small_scene, "height", max_steps=1))


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda s: unload(s, "greedy"), "policy must be one of payoff"),
        (lambda s: unload(s, detection="partial"), "detection must be one of perfect"),
        (lambda s: unload(s, max_steps=0), "max_steps"),
        (lambda s: unload(s, random_state=-1), "random_state must be a non-negative int"),
        (lambda s: unload(list(s.boxes)), "scene must be a prsr.sim.SimulatedScene"),
        (lambda s: unload(s, "height", num_samples=10), "apply to policy 'payoff' only"),
        (lambda s: unload(s, record_frames="yes"), "record_frames"),
        (lambda s: detection_model("perfect", rate=0.5), "rate applies to detection"),
        (lambda s: detection_model("incomplete", rate=0.0), r"rate must be in \(0.0, 1.0\]"),
        (lambda s: detection_model("incomplete", rate=1.5), r"rate must be in"),
        (lambda s: detection_model("noisy", pos_noise=-0.1), "pos_noise must be in"),
        (lambda s: detection_model("noisy", yaw_noise=math.nan), "yaw_noise must be a finite"),
        (
            lambda s: detection_model("incomplete", size_noise=0.1),
            "size_noise applies to detection 'noisy'",
        ),
        (lambda s: detection_model(DetectionModel(), rate=0.5), "on the DetectionModel itself"),
        (lambda s: unload_containers(0), "containers"),
        (lambda s: unload_containers(1, scene_options={"bogus": 1}), "unknown option 'bogus'"),
        (lambda s: unload_containers([s], scene_options={"min_boxes": 3}), "scene_options"),
        (lambda s: unload_containers(["x"]), "sequence of prsr.sim.SimulatedScene"),
        (lambda s: unload_containers(1, combinations=[("height",)]), "pairs"),
        (lambda s: mean_ci([]), "at least one value"),
        (lambda s: mean_ci([1.0, 2.0], confidence=1.5), "confidence"),
    ],
)
def test_bad_input_is_refused_clearly(small_scene, call, message):
    with pytest.raises(InvalidInputError, match=message):
        call(small_scene)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--policy", "greedy"], "--policy must be one of"),
        (["--detection", "perfect", "--rate", "0.5"], "--rate applies to --detection incomplete"),
        (["--detection", "incomplete", "--rate", "2"], "rate must be in"),
        (["--detection", "noisy", "--pos-noise", "-1"], "pos_noise must be in"),
        (["--detection", "perfect", "--yaw-noise", "2"], "--yaw-noise applies to --detection"),
        (["--detection", "perfect", "--yaw-noise", "2", "--size-noise", "1"], "noise apply to"),
        (["--containers", "0"], "--containers must be an integer >= 1"),
        (["--seed", "-3"], "--seed must be a non-negative integer"),
        (["--report"], "--report writes figures and tables: give --out"),
        (["--policy", "height", "--samples", "10"], "--samples applies to --policy payoff or"),
        (["--policy", "recommend"], "--policy must be one of payoff, independent, height, random"),
        (["--max-steps", "0"], "--max-steps must be an integer >= 1"),
        (["--min-boxes", "9", "--max-boxes", "5"], "max_boxes must be >= min_boxes"),
    ],
)
def test_command_refuses_bad_options(capsys, argv, message):
    assert cli.main(["unload", "--quiet", *argv]) == 2
    assert message in capsys.readouterr().err


def test_command_reports_a_missing_model_file(tmp_path, capsys):
    missing = tmp_path / "none.skops"
    assert cli.main(["unload", "--quiet", "--model", str(missing)]) == 2  # bad input
    assert f"--model {missing}: does not exist" in capsys.readouterr().err


def test_command_writes_the_results_it_prints(tmp_path, capsys):
    argv = ["unload", "--containers", "2", "--policy", "height,random", "--detection",
            "incomplete", "--rate", "0.6", "--min-boxes", "4", "--max-boxes", "4", "--seed", "2",
            "--out", str(tmp_path), "--quiet"]  # fmt: skip
    assert cli.main(argv) == 0
    printed = capsys.readouterr().out
    data = json.loads((tmp_path / "unload_results.json").read_text())
    assert (tmp_path / "unload_summary.md").read_text().strip() == printed.strip()
    assert len(data["results"]) == 4
    assert {r["detection"]["rate"] for r in data["results"]} == {0.6}
    # the same study through the library
    study = unload_containers(
        2,
        ["height", "random"],
        [DetectionModel(rate=0.6)],
        random_state=2,
        scene_options={"min_boxes": 4, "max_boxes": 4},
    )
    assert [r["metrics"]["damage"] for r in data["results"]] == [
        r.metrics()["damage"] for r in study.results
    ]
    assert [[s["chosen"] for s in r["steps"]] for r in data["results"]] == [
        [s.chosen for s in r.steps] for r in study.results
    ]


@pytest.mark.slow
def test_report_writes_its_tables_and_figures(tmp_path):
    argv = ["unload", "--report", "--containers", "2", "--min-boxes", "4", "--max-boxes", "4",
            "--out", str(tmp_path), "--quiet"]  # fmt: skip
    assert cli.main(argv) == 0
    for name in (
        "unload_report.md",
        "unload_report.json",
        "unload_damage_vs_rate.png",
        "unload_damage_vs_noise.png",
        "unload_frames.png",
    ):
        assert (tmp_path / name).stat().st_size > 0, name
    text = (tmp_path / "unload_report.md").read_text()
    assert "| perfect | oracle | 2 |" in text
    assert "| noisy (pos 0.02 m, yaw 3 deg, size 0.01 m) | payoff | 2 |" in text


def _tower_of_three():
    return [
        Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2)),
        Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.6)),
        Box((0.4, 0.4, 0.4), (0.05, 2.0, 1.0)),
    ]


def test_remove_box_that_does_not_settle_raises_or_returns_the_state_reached():
    tower = _tower_of_three()
    with pytest.raises(SimulationError, match="did not settle within max_settle_time"):
        remove_box(tower, 0, max_settle_time=0.5)  # the two above settle after 0.75 s
    r = remove_box(tower, 0, max_settle_time=0.5, require_settled=False)
    assert not r.settled and r.moved.all()
    assert r.simulated_time == pytest.approx(0.5, abs=0.01)
    settled = remove_box(tower, 0)
    assert settled.settled and settled.simulated_time > 0.5
    with pytest.raises(InvalidInputError, match="require_settled must be True or False"):
        remove_box(tower, 0, require_settled="no")


def test_unload_goes_on_from_a_removal_that_did_not_settle():
    scene = simulate_configuration(_tower_of_three(), resolution=(40, 30))
    params = json.loads(json.dumps(scene.params))
    params["physics"]["max_settle_time"] = 0.5  # enough for a box taken off a top, too
    # short for boxes falling after their support was taken away (0.75 s)
    hurried = dataclasses.replace(scene, params=params)
    calm = unload(hurried, "height")  # takes the top box each time: nothing falls
    assert [s.settled for s in calm.steps] == [True] * 3 and calm.stop_reason == "empty"
    # random choices take a lower box in some runs: the boxes above are still falling
    # when max_settle_time is up, and the loop goes on from there (it used to raise)
    runs = [unload(hurried, "random", random_state=k) for k in range(6)]
    unsettled = [s for r in runs for s in r.steps if not s.settled]
    assert unsettled
    for s in unsettled:
        assert s.to_dict()["settled"] is False and s.moved
    assert all(not r.remaining or r.stop_reason == "none visible" for r in runs)
