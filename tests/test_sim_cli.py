"""Tests of the ``prsr simulate`` command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _schema import check_against_schema

from prsr.cli import main
from prsr.sim import generate_scene, load_dataset


def test_simulate_writes_a_dataset(tmp_path, capsys):
    out = tmp_path / "ds"
    argv = [
        "simulate",
        "--scenes",
        "2",
        "--seed",
        "3",
        "--out",
        str(out),
        "--min-boxes",
        "4",
        "--max-boxes",
        "5",
        "--resolution",
        "24x18",
        "--workers",
        "1",
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "2 scenes in" in printed
    ds = load_dataset(out)
    assert len(ds) == 2 and ds.complete
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["params"]["sensor"]["resolution"] == [24, 18]
    ref = generate_scene(
        manifest["scenes"][1]["seed"], min_boxes=4, max_boxes=5, resolution=(24, 18)
    )
    np.testing.assert_array_equal(ds[1].support, ref.support)
    assert main([*argv, "--quiet"]) == 0  # resumes: nothing to do, nothing printed
    assert capsys.readouterr().out == ""


def test_simulate_bad_input_exits_2(tmp_path, capsys):
    argv = [
        "simulate",
        "--scenes",
        "1",
        "--out",
        str(tmp_path),
        "--min-boxes",
        "9",
        "--max-boxes",
        "3",
        "--quiet",
    ]
    assert main(argv) == 2
    assert "max_boxes must be >= min_boxes" in capsys.readouterr().err
    assert main(["simulate", "--scenes", "0", "--out", str(tmp_path), "--quiet"]) == 2
    assert main(["simulate", "--scenes", "1", "--out", str(tmp_path), "--workers", "0"]) == 2


# --------------------------------------------------------------------------- --scene


def _tower_scene(path, top_z=1.0, **extra_boxes):
    """A tower of three 40 cm cubes (bottom, middle, top) and a carton beside it."""
    boxes = [
        {"id": "bottom", "size": [0.4, 0.4, 0.4], "position": [0.0, 3.0, 0.2], "mass": 5},
        {"id": "middle", "size": [0.4, 0.4, 0.4], "position": [0.0, 3.0, 0.6], "mass": 5},
        {"id": "top", "size": [0.4, 0.4, 0.4], "position": [0.0, 3.0, top_z], "mass": 5},
        {"id": "side", "size": [0.6, 0.4, 0.4], "position": [0.8, 3.0, 0.2], "mass": 10},
    ]
    for box_id, box in extra_boxes.items():
        boxes.append({"id": box_id, **box})
    doc = {"schema": "prsr.scene/1", "boxes": boxes, "metadata": {"source": "test"}}
    path.write_text(json.dumps(doc))
    return path


def _simulate_scene(tmp_path, capsys, top_z):
    scene = _tower_scene(tmp_path / "scene.json", top_z=top_z)
    out = tmp_path / "out"
    argv = ["simulate", "--scene", str(scene), "--out", str(out), "--resolution", "40x30"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    report = json.loads((out / "simulation.json").read_text())
    return scene, out, report, captured


def test_simulate_scene_at_rest(tmp_path, capsys):
    from plyfile import PlyData

    from prsr.io import load_points, load_scene
    from prsr.sim import SimulatedScene

    scene, out, report, captured = _simulate_scene(tmp_path, capsys, top_z=1.0)
    assert report["format"] == "prsr.simulation/1"
    assert report["ids"] == ["bottom", "middle", "top", "side"]
    # removal tests: the bottom cube carries the two above it, the middle one the top one
    support = {k: set(v) for k, v in report["support"].items()}
    assert support == {"bottom": {"middle", "top"}, "middle": {"top"}, "top": set(), "side": set()}
    assert "'bottom' supports 'middle', 'top'" in captured.out
    # given at rest: nothing moved while settling, no warning
    for box_id, move in report["settling"].items():
        assert move["translation"] < 0.005 and move["rotation"] < 1.0, box_id
        assert not move["moved"]
    assert report["warnings"] == [] and "warning" not in captured.err
    # the files read back: the settled scene (same ids, poses within 5 mm of the given
    # ones), the full record, and the cloud (x, y, z and the box of each point)
    check_against_schema(json.loads((out / "settled.json").read_text()), "scene")
    given, settled = load_scene(scene), load_scene(out / "settled.json")
    assert settled.ids == given.ids and settled.metadata == {"source": "test"}
    assert settled.frame == {"width": 2.35, "length": 4.0, "height": 2.39}
    for a, b in zip(given.boxes, settled.boxes, strict=True):
        assert np.allclose(a.position, b.position, atol=0.005)
        assert a.size == b.size and a.mass == b.mass
    record = SimulatedScene.from_npz(out / "scene.npz")
    np.testing.assert_array_equal(record.support.astype(int), report["support_matrix"])
    for a, b in zip(record.boxes, settled.boxes, strict=True):
        assert np.allclose(a.position, b.position, rtol=0, atol=1e-12)
    points = load_points(out / "cloud.ply")
    np.testing.assert_array_equal(points, record.points)
    vertex = PlyData.read(str(out / "cloud.ply"))["vertex"]
    np.testing.assert_array_equal(vertex["box"], record.point_box)
    assert report["points"]["count"] == len(points) > 0
    per_box = np.bincount(record.point_box[record.point_box >= 0], minlength=4)
    assert list(report["points"]["per_box"].values()) == per_box.tolist()


def test_simulate_scene_reports_a_box_given_above_its_support(tmp_path, capsys):
    from prsr.io import load_scene

    _, out, report, captured = _simulate_scene(tmp_path, capsys, top_z=1.05)
    moves = report["settling"]
    assert moves["top"]["translation"] == pytest.approx(0.05, abs=0.005)
    assert moves["top"]["moved"]
    for other in ("bottom", "middle", "side"):
        assert moves[other]["translation"] < 0.005 and not moves[other]["moved"]
    # it fell onto the middle cube, whose top face is at z = 0.8
    top = load_scene(out / "settled.json").boxes[2]
    assert top.position[2] == pytest.approx(1.0, abs=0.005)
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("prsr simulate: warning: 1 of 4 boxes moved")
    assert "'top' 5.0 cm" in err[0] and "not at rest" in err[0]
    assert report["warnings"] == [err[0]]


def test_unload_scene_runs_and_reports(tmp_path, capsys):
    scene = _tower_scene(tmp_path / "scene.json", top_z=1.0)
    out = tmp_path / "u"
    argv = ["unload", "--scene", str(scene), "--policy", "height", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "height, perfect: took 'top', 'middle'" in printed
    results = json.loads((out / "unload_results.json").read_text())
    ids = results["scene"]["ids"]
    assert ids == ["bottom", "middle", "top", "side"]
    (run,) = results["results"]
    order = [ids[s["chosen"]] for s in run["steps"]]
    # the highest first: the tower from the top down, nothing knocked over
    assert order[:2] == ["top", "middle"] and sorted(order) == sorted(ids)
    assert all(not s["moved"] for s in run["steps"])
    assert run["stop_reason"] == "empty"


def test_a_box_the_sensor_never_sees_is_named_by_simulate_and_unload(tmp_path, capsys):
    """A carton on the floor just inside the door lies below the sensor's field of view."""
    doorstep = {"size": [0.4, 0.4, 0.4], "position": [0.0, 0.6, 0.2], "mass": 5}
    scene = _tower_scene(tmp_path / "scene.json", doorstep=doorstep)
    out = tmp_path / "s"
    assert main(["simulate", "--scene", str(scene), "--out", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("prsr simulate: warning: 1 of 5 boxes are not seen")
    assert "'doorstep'" in err[0] and "field of view" in err[0]
    report = json.loads((out / "simulation.json").read_text())
    assert report["warnings"] == err and "doorstep" not in report["detectable"]
    argv = ["unload", "--scene", str(scene), "--policy", "height", "--out", str(tmp_path / "u")]
    assert main([*argv, "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "prsr unload: warning: 1 of 5 boxes are not seen" in captured.err
    assert "(none visible); left: 'doorstep'" in captured.out  # the one box never taken
    results = json.loads((tmp_path / "u" / "unload_results.json").read_text())
    assert results["scene"]["warnings"] == [
        line for line in captured.err.splitlines() if line.startswith("prsr unload: warning")
    ]


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if pybullet settles anything."""
    from prsr.sim import labels, physics

    def refuse(*args, **kwargs):
        raise AssertionError("the simulation ran before the input was checked")

    monkeypatch.setattr(physics, "settle_boxes", refuse)
    monkeypatch.setattr(physics, "run_removal", refuse)
    monkeypatch.setattr(labels, "run_removal", refuse)


_OUTSIDE = {"size": [0.4, 0.4, 0.4], "position": [5.0, 3.0, 0.2]}
_THROUGH_WALL = {"size": [0.4, 0.4, 0.4], "position": [1.025, 1.0, 0.2]}
_OVERLAP = {"size": [0.4, 0.4, 0.4], "position": [0.1, 3.0, 0.2]}
_MILLIMETRES = {"size": [400.0, 400.0, 400.0], "position": [0.0, 3000.0, 200.0]}


@pytest.mark.parametrize(
    ("command", "extra", "options", "message"),
    [
        ("simulate", {"far": _OUTSIDE}, [], "box 'far' (boxes[4]) lies outside the container"),
        ("simulate", {"far": _OUTSIDE}, [], "its centre (5.0, 3.0, 0.2) is not in the interior"),
        ("simulate", {"mm": _MILLIMETRES}, [], "box 'mm' (boxes[4]) is 400 m long"),
        ("unload", {"mm": _MILLIMETRES}, [], "in millimetres or centimetres? prsr reads metres"),
        ("simulate", {"wall": _THROUGH_WALL}, [], "box 'wall' (boxes[4]) pokes 5.0 cm through"),
        ("simulate", {"twin": _OVERLAP}, [], "box 'bottom' (boxes[0]) and box 'twin'"),
        ("simulate", {"bottom": _OUTSIDE}, [], 'boxes[4].id: duplicate id "bottom"'),
        ("simulate", {}, ["--width", "1.0"], "'side' (boxes[3]) lies outside the container"),
        ("simulate", {}, ["--scenes", "3"], "--scenes applies to random containers"),
        ("simulate", {}, ["--workers", "2"], "--workers applies to random containers"),
        ("unload", {"far": _OUTSIDE}, [], "box 'far' (boxes[4]) lies outside the container"),
        ("unload", {}, ["--min-boxes", "3"], "--min-boxes applies to random containers"),
        ("unload", {}, ["--report", "--out", "r"], "drop --report"),
    ],
)
def test_scene_bad_input_fails_before_simulating(
    tmp_path, capsys, no_simulation, command, extra, options, message
):
    import time

    scene = _tower_scene(tmp_path / "scene.json", **extra)
    argv = [command, "--scene", str(scene), *options]
    if command == "simulate":
        argv += ["--out", str(tmp_path / "out")]
    start = time.perf_counter()
    assert main(argv) == 2
    assert time.perf_counter() - start < 5
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"prsr {command}: error: ") and message in err
    assert not (tmp_path / "out").exists()


def test_simulate_scene_frame_conflict(tmp_path, capsys, no_simulation):
    doc = json.loads(_tower_scene(tmp_path / "scene.json").read_text())
    doc["frame"] = {"width": 2.0, "length": 4.0, "height": 2.39}
    (tmp_path / "scene.json").write_text(json.dumps(doc))
    argv = ["simulate", "--scene", str(tmp_path / "scene.json"), "--out", str(tmp_path / "o")]
    assert main([*argv, "--width", "2.5"]) == 2
    assert "--width 2.5 disagrees with frame.width = 2 m" in capsys.readouterr().err


def test_simulate_scene_separate_pushes_registered_boxes_apart(tmp_path, capsys):
    # 'east' reaches 1 cm into the bottom cube: a registration error
    east = {"size": [0.4, 0.4, 0.4], "position": [-0.39, 3.0, 0.2], "mass": 5}
    scene = _tower_scene(tmp_path / "scene.json", east=east)
    argv = ["simulate", "--scene", str(scene), "--out", str(tmp_path / "o"), "--quiet"]
    assert main([*argv, "--resolution", "40x30"]) == 2
    err = capsys.readouterr().err
    assert "box 'bottom' (boxes[0]) and box 'east' (boxes[4]) interpenetrate by 1.0 cm" in err
    assert "pass --separate" in err
    assert main([*argv, "--resolution", "40x30", "--separate"]) == 0
    moves = json.loads((tmp_path / "o" / "simulation.json").read_text())["settling"]
    # each of the pair is pushed half the depth (plus a 0.5 mm gap) apart
    assert moves["east"]["separation"] == pytest.approx(0.00525, abs=5e-4)
    assert moves["bottom"]["separation"] == pytest.approx(0.00525, abs=5e-4)
    assert moves["side"]["separation"] == 0.0


def test_simulate_needs_scenes_or_scene(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / "o")]) == 2
    assert "give --scenes N (random containers) or --scene FILE" in capsys.readouterr().err
    argv = ["simulate", "--scenes", "1", "--out", str(tmp_path / "o"), "--separate"]
    assert main(argv) == 2
    assert "--separate applies to --scene FILE" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
