"""Tests of the ground-truth labellers of prsr.sim: hand-built cases, recorded rule, bad input."""

from __future__ import annotations

import concurrent.futures
import json

import networkx as nx
import numpy as np
import pytest

from prsr import Box
from prsr.cli import main
from prsr.exceptions import InvalidInputError
from prsr.sim import (
    GroundTruthOptions,
    SimulatedScene,
    generate_dataset,
    generate_scene,
    load_dataset,
    nontransitive_fraction,
    settle,
    simulate_configuration,
    support_ground_truth,
)
from prsr.sim import physics as sim_physics
from prsr.sim._cases import hand_built_cases
from prsr.sim.dataset import MANIFEST_NAME
from prsr.sim.labels import transitive_closure

CASES = hand_built_cases()
TINY = {"min_boxes": 6, "max_boxes": 8, "resolution": (40, 30)}
OTHER = {"removal": "contact", "contact": "removal"}[GroundTruthOptions().labeller]


@pytest.fixture(scope="module")
def settled_cases():
    return {name: settle(boxes).boxes for name, (boxes, _, _) in CASES.items()}


@pytest.mark.parametrize("name", list(CASES))
def test_contact_labeller_labels_hand_built_cases_as_a_person(name, settled_cases):
    _, person, _ = CASES[name]
    gt = support_ground_truth(settled_cases[name], labeller="contact")
    assert gt.labeller == "contact"
    np.testing.assert_array_equal(gt.support, person)
    # the labels are the transitive closure of direct support
    np.testing.assert_array_equal(gt.support, transitive_closure(gt.direct))


def test_hand_built_cases_rest_where_they_were_built(settled_cases):
    # a case whose boxes fell apart while settling would test something else
    for name, (boxes, _, _) in CASES.items():
        moved = [
            np.linalg.norm(np.subtract(a.position, b.position))
            for a, b in zip(boxes, settled_cases[name], strict=True)
        ]
        assert max(moved) < 0.01, name


def test_leaning_box_force_is_sideways_and_checked_by_removal(settled_cases):
    gt = support_ground_truth(settled_cases["leaning"], labeller="contact")
    # the tall box pushes the plank sideways; it carries almost none of its weight
    assert gt.push[0, 1] > 0.05 and abs(gt.load[0, 1]) < 0.05
    assert np.isfinite(gt.displacement[0]).all() and gt.displacement[0, 1] > 0.02


def test_pinned_box_carries_the_load(settled_cases):
    gt = support_ground_truth(settled_cases["pinned under a load"], labeller="contact")
    # the small box holds up the 10 kg carton: twice its own 5 kg weight
    assert gt.load[0, 1] == pytest.approx(1.0, abs=0.02)
    assert gt.load[1, 0] == pytest.approx(-2.0, abs=0.04)


def test_transitive_closure_against_networkx(rng):
    for _ in range(20):
        n = int(rng.integers(1, 9))
        rel = rng.random((n, n)) < 0.2
        graph = nx.DiGraph(rel & ~np.eye(n, dtype=bool))
        graph.add_nodes_from(range(n))
        ref = nx.to_numpy_array(nx.transitive_closure(graph, reflexive=False), nodelist=range(n))
        ref = ref.astype(bool)
        np.fill_diagonal(ref, False)
        np.testing.assert_array_equal(transitive_closure(rel), ref)


def test_contact_labels_of_a_random_scene_are_transitive_and_recorded(tmp_path):
    s = generate_scene(5, labeller="contact", **TINY)
    assert s.labeller == "contact" and s.params["ground_truth"]["labeller"] == "contact"
    assert s.support.any() and not s.support.diagonal().any()
    frac = nontransitive_fraction(s.support)
    assert frac == 0.0 or np.isnan(frac)
    again = SimulatedScene.from_npz(s.to_npz(tmp_path / "s.npz"))
    assert again.labeller == "contact"
    np.testing.assert_array_equal(again.support, s.support)
    np.testing.assert_array_equal(again.displacement, s.displacement)  # NaN rows too


def test_contact_labels_are_bit_identical_across_runs_and_workers(tmp_path):
    a = generate_scene(7, labeller="contact", **TINY)
    generate_scene(8, **TINY)  # another simulation in between must not matter
    b = generate_scene(7, labeller="contact", **TINY)
    np.testing.assert_array_equal(a.support, b.support)
    np.testing.assert_array_equal(a.displacement, b.displacement)
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as ex:
        one = generate_dataset(
            tmp_path / "one", 3, 1, executor=ex, progress=False, labeller="contact", **TINY
        )
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as ex:
        two = generate_dataset(
            tmp_path / "two", 3, 1, executor=ex, progress=False, labeller="contact", **TINY
        )
    for x, y in zip(one, two, strict=True):
        np.testing.assert_array_equal(x.support, y.support)
        np.testing.assert_array_equal(x.points, y.points)


def test_legacy_files_read_as_removal_labels(tmp_path):
    s = simulate_configuration([Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2))], resolution=(8, 6))
    params = json.loads(json.dumps(s.params))
    for key in ("labeller", "support_fraction", "push_fraction"):
        del params["ground_truth"][key]
    old = SimulatedScene(
        boxes=s.boxes,
        points=s.points,
        point_box=s.point_box,
        support=s.support,
        displacement=s.displacement,
        rotation=s.rotation,
        separation=s.separation,
        seed=s.seed,
        params=params,
        kind=s.kind,
    )
    assert SimulatedScene.from_npz(old.to_npz(tmp_path / "old.npz")).labeller == "removal"


def test_loading_another_rule_is_an_explicit_choice(tmp_path):
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as ex:
        ds = generate_dataset(tmp_path, 1, 3, executor=ex, progress=False, labeller=OTHER, **TINY)
    assert ds.labeller == OTHER
    manifest = json.loads((tmp_path / MANIFEST_NAME).read_text())
    assert manifest["labeller"] == OTHER == manifest["params"]["ground_truth"]["labeller"]
    default = GroundTruthOptions().labeller
    with pytest.raises(InvalidInputError) as info:
        load_dataset(tmp_path)
    msg = str(info.value)
    assert f"labeller={OTHER!r}" in msg and f"labeller={default!r}" in msg
    assert f"accept_labeller={OTHER!r}" in msg and "\n" not in msg
    assert load_dataset(tmp_path, accept_labeller=OTHER).labeller == OTHER
    with pytest.raises(InvalidInputError, match="labeller must be one of"):
        load_dataset(tmp_path, accept_labeller="gravity")
    # resuming with the other rule is refused, naming both
    with pytest.raises(InvalidInputError, match=f"labeller={OTHER!r}.*labeller={default!r}"):
        generate_dataset(tmp_path, 1, 3, progress=False, **TINY)
    # a manifest written before the rule was recorded is a removal-labelled data set
    del manifest["labeller"]
    for key in ("labeller", "support_fraction", "push_fraction"):
        del manifest["params"]["ground_truth"][key]
    (tmp_path / MANIFEST_NAME).write_text(json.dumps(manifest))
    assert load_dataset(tmp_path, accept_labeller="removal").labeller == "removal"


@pytest.fixture
def no_simulation(monkeypatch):
    def refuse():
        raise AssertionError("a simulation started before the options were checked")

    monkeypatch.setattr(sim_physics._world, "physics_client", refuse)


@pytest.mark.parametrize(
    ("option", "match"),
    [
        ({"labeller": "gravity"}, r"labeller must be one of 'contact', 'removal'; got 'gravity'"),
        ({"labeller": 3}, "labeller must be one of"),
        ({"support_fraction": 0.0}, r"support_fraction must be > 0"),
        ({"support_fraction": 1.5}, r"support_fraction must be <= 1"),
        ({"push_fraction": -0.1}, r"push_fraction must be > 0"),
        ({"push_fraction": float("nan")}, r"push_fraction must be finite"),
    ],
)
def test_bad_labeller_options_are_refused_before_simulating(option, match, no_simulation):
    for call in (
        lambda: generate_scene(0, **option),
        lambda: support_ground_truth([Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2))], **option),
    ):
        with pytest.raises(InvalidInputError, match=match):
            call()


def test_cli_refuses_an_unknown_labeller(tmp_path, capsys, no_simulation):
    argv = ["simulate", "--scenes", "1", "--out", str(tmp_path / "d"), "--labeller", "gravity"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "labeller must be one of" in err
    assert not (tmp_path / "d").exists()


def test_evaluation_cache_labelled_by_another_rule_is_made_again(tmp_path):
    from prsr.evaluation import generate_scenes

    default = GroundTruthOptions().labeller
    path = tmp_path / "scene-9.npz"
    (first,) = generate_scenes([9], {"labeller": default, **TINY}, processes=1, cache_dir=tmp_path)
    assert first.labeller == default and path.exists()
    stamp = path.stat().st_mtime_ns
    (again,) = generate_scenes([9], {"labeller": default, **TINY}, processes=1, cache_dir=tmp_path)
    assert path.stat().st_mtime_ns == stamp  # read from the cache, not made again
    np.testing.assert_array_equal(again.support, first.support)
    (other,) = generate_scenes([9], {"labeller": OTHER, **TINY}, processes=1, cache_dir=tmp_path)
    assert other.labeller == OTHER
    assert SimulatedScene.from_npz(path).labeller == OTHER


def test_contact_labeller_labels_the_fig6a_pile_as_designed():
    from prsr.evaluation import MOCKUP_OPTIONS, real_configuration

    scene = simulate_configuration(real_configuration(), labeller="contact", **MOCKUP_OPTIONS)
    # boxes 1..7 of docs/reproduction.md: 1 and 2 carry the bridge 3 and the box 4 on it,
    # 2 carries the carton 6 leaning on its side, 1 and 5 carry the tilted carton 7
    designed = {(1, 3), (1, 4), (1, 7), (2, 3), (2, 4), (2, 6), (3, 4), (5, 7)}
    assert {(int(i) + 1, int(j) + 1) for i, j in np.argwhere(scene.support)} == designed
