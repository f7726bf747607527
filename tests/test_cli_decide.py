import itertools
import json
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from _schema import check_against_schema
from plyfile import PlyData, PlyElement

from prsr import cli
from prsr.exceptions import ModelFileError

ROOT = Path(__file__).resolve().parents[1]

# Three boxes: "base" on the floor, "top" on it, "side" next to the base.
SCENE = {
    "schema": "prsr.scene/1",
    "frame": {"width": 2.35, "length": 5.9, "height": 2.39},
    "boxes": [
        {"id": "base", "size": [0.6, 0.4, 0.4], "position": [0.0, 1.0, 0.2]},
        {
            "id": "top",
            "size": [0.6, 0.4, 0.4],
            "position": [0.0, 1.0, 0.6],
            "orientation": [0, 0, 0, 1],
        },
        {"id": 3, "size": [0.4, 0.3, 0.3], "position": [0.7, 1.0, 0.15], "mass": 2.0},
    ],
}
IDS = ["base", "top", "3"]
P_TEST = np.array([[0.0, 0.9, 0.2], [0.1, 0.0, 0.05], [0.3, 0.4, 0.0]])


def brute_force_marginals(P):
    """Posterior marginals by filtering all 2^(n(n-1)) worlds for transitivity."""
    n = len(P)
    pairs = [(i, j) for i in range(n) for j in range(n) if i != j]
    total, acc = 0.0, np.zeros((n, n))
    for bits in itertools.product((0, 1), repeat=len(pairs)):
        w = np.zeros((n, n), dtype=bool)
        for (i, j), b in zip(pairs, bits):
            w[i, j] = b
        if any(
            w[i, j] and w[j, k] and not w[i, k] for i, j, k in itertools.permutations(range(n), 3)
        ):
            continue
        weight = np.prod([P[i, j] if w[i, j] else 1 - P[i, j] for i, j in pairs])
        total += weight
        acc += weight * w
    return acc / total


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(SCENE))
    return path


@pytest.fixture
def cloud(rng):
    return rng.uniform([-0.3, 0.8, 0.0], [0.9, 0.8, 0.8], size=(200, 3))


@pytest.fixture
def fake_classifier(monkeypatch):
    """Stand-in for prsr.learning.probabilities: records its inputs and returns P_TEST."""
    calls = []

    def support_probabilities(boxes, points, classifier=None):
        calls.append((list(boxes), np.array(points)))
        return P_TEST.copy()

    module = types.ModuleType("prsr.learning.probabilities")
    module.support_probabilities = support_probabilities
    monkeypatch.setitem(sys.modules, "prsr.learning.probabilities", module)
    return calls


def run_cli(capsys, *args):
    # these tests check the paper's payoff path; test_recommended_cli checks the default
    policy = () if "--policy" in args else ("--policy", "payoff")
    code = cli.main(["decide", *map(str, args), *policy])
    out, err = capsys.readouterr()
    if code == 0 and out.strip():  # every report on stdout holds to the shipped schema
        check_against_schema(json.loads(out), "decision")
    return code, out, err


def write_cloud(tmp_path, cloud, fmt):
    if fmt == "npy":
        path = tmp_path / "cloud.npy"
        np.save(path, cloud)
    elif fmt == "npz":
        path = tmp_path / "cloud.npz"
        np.savez(path, points=cloud)
    elif fmt in ("pcd-ascii", "pcd-binary"):
        from pypcd4 import Encoding, PointCloud

        path = tmp_path / f"cloud_{fmt}.pcd"
        pc = PointCloud.from_points(cloud, ("x", "y", "z"), (np.float64,) * 3)
        pc.save(path, encoding=Encoding.ASCII if fmt == "pcd-ascii" else Encoding.BINARY)
    elif fmt in ("csv", "xyz"):
        path = tmp_path / f"cloud.{fmt}"
        sep = "," if fmt == "csv" else " "
        rows = [sep.join(repr(float(v)) for v in p) for p in cloud]
        path.write_text("\n".join([sep.join("xyz"), *rows]) + "\n")
    else:
        path = tmp_path / f"cloud_{fmt}.ply"
        vertex = np.empty(len(cloud), dtype=[("x", "f8"), ("y", "f8"), ("z", "f8")])
        vertex["x"], vertex["y"], vertex["z"] = cloud.T
        PlyData([PlyElement.describe(vertex, "vertex")], text=fmt == "ascii").write(str(path))
    return path


@pytest.mark.parametrize(
    "fmt", ["npy", "npz", "ascii", "binary", "pcd-ascii", "pcd-binary", "csv", "xyz"]
)
def test_decide_from_points(tmp_path, capsys, scene_file, cloud, fake_classifier, fmt):
    cloud_file = write_cloud(tmp_path, cloud, fmt)
    code, out, err = run_cli(capsys, scene_file, "--points", cloud_file)
    assert code == 0, err
    ((boxes, points),) = fake_classifier
    # ASCII PLY and PCD print a fixed number of digits.
    ascii_ = fmt in ("ascii", "pcd-ascii")
    np.testing.assert_allclose(points, cloud, rtol=1e-7 if ascii_ else 1e-12, atol=1e-9)
    assert [b.position for b in boxes] == [tuple(map(float, b["position"])) for b in SCENE["boxes"]]
    report = json.loads(out)
    assert report["schema"] == "prsr.decision/1"
    assert report["probabilities_source"] == "classifier"
    assert report["ids"] == IDS
    ref = brute_force_marginals(P_TEST)
    for a, i in zip(IDS, range(3)):
        for b, j in zip(IDS, range(3)):
            if i != j:
                assert report["marginals"][a][b] == pytest.approx(ref[i, j], abs=1e-12)
        assert report["expected_costs"][a] == pytest.approx(ref[i].sum(), abs=1e-12)
    assert report["chosen"] == IDS[int(np.argmin(ref.sum(axis=1)))]
    assert report["method"] == "exact"
    assert report["diagnostics"]["num_worlds"] == 29
    assert report["probabilities"]["base"]["top"] == 0.9
    assert "remove" in err and report["chosen"] in err


def test_decide_with_probabilities_to_out(tmp_path, capsys, scene_file):
    np.save(tmp_path / "P.npy", P_TEST)
    out_file = tmp_path / "decision.json"
    code, out, err = run_cli(
        capsys, scene_file, "--probabilities", tmp_path / "P.npy", "--out", out_file, "--quiet"
    )
    assert code == 0, err
    assert out == "" and err == ""
    report = json.loads(out_file.read_text())
    ref = brute_force_marginals(P_TEST)
    assert report["chosen"] == IDS[int(np.argmin(ref.sum(axis=1)))]
    assert report["probabilities_source"] == str(tmp_path / "P.npy")
    # Only the report is left behind: no temporary file.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["P.npy", "decision.json", "scene.json"]


def test_same_seed_same_report(tmp_path, capsys, scene_file):
    np.save(tmp_path / "P.npy", P_TEST)
    reports = [
        run_cli(capsys, scene_file, "--probabilities", tmp_path / "P.npy", "--seed", 3)[1]
        for _ in range(2)
    ]
    assert reports[0] == reports[1]


@pytest.mark.parametrize(
    ("scene_text", "fragment"),
    [
        ('{"schema": "prsr.scene/1", "boxes": [', "not valid JSON"),
        (json.dumps({**SCENE, "camera": "kinect"}), "camera: unknown field"),
        (
            json.dumps({**SCENE, "boxes": [{**SCENE["boxes"][0], "size": [1, 1, -1]}]}),
            "boxes[0].size: must be positive",
        ),
    ],
)
def test_bad_scene_exit_2_and_nothing_written(
    tmp_path, capsys, cloud, fake_classifier, scene_text, fragment
):
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(scene_text)
    out_file = tmp_path / "decision.json"
    code, out, err = run_cli(
        capsys, scene_file, "--points", write_cloud(tmp_path, cloud, "npy"), "--out", out_file
    )
    assert code == 2
    assert err.startswith("prsr decide: error: ") and fragment in err
    assert out == ""
    assert not out_file.exists()
    assert not fake_classifier  # failed before any estimation


@pytest.mark.parametrize(
    ("make_cloud", "fragment"),
    [
        (lambda d: d / "missing.npy", "point-cloud file not found"),
        (lambda d: (np.save(d / "c.npy", np.zeros((5, 2))), d / "c.npy")[1], "got shape (5, 2)"),
        (lambda d: (np.save(d / "c.npy", np.zeros((2, 3, 4))), d / "c.npy")[1], "(H, W, 3)"),
        (lambda d: (d / "c.las").touch() or d / "c.las", "unknown point-cloud format"),
        (lambda d: (d / "c.csv").write_text("x,y,z\n1,2,3\n1,2\n") and d / "c.csv", "c.csv"),
        (lambda d: (d / "c.pcd").write_bytes(b"VERSION 0.7\nnonsense\n") and d / "c.pcd", "PCD"),
    ],
)
def test_bad_cloud_exit_2(tmp_path, capsys, scene_file, fake_classifier, make_cloud, fragment):
    out_file = tmp_path / "decision.json"
    out_file.write_text("previous report")
    code, _, err = run_cli(capsys, scene_file, "--points", make_cloud(tmp_path), "--out", out_file)
    assert code == 2 and fragment in err
    assert out_file.read_text() == "previous report"  # untouched


def test_bad_arguments_exit_2(tmp_path, capsys, scene_file):
    np.save(tmp_path / "P.npy", P_TEST)
    np.save(tmp_path / "P4.npy", np.full((4, 4), 0.5))
    cases = [
        ([tmp_path / "nope.json", "--probabilities", tmp_path / "P.npy"], "scene file not found"),
        ([scene_file, "--probabilities", tmp_path / "P4.npy"], "must be (3, 3)"),
        (
            [scene_file, "--probabilities", tmp_path / "P.npy", "--out", tmp_path / "x" / "o.json"],
            "does not exist",
        ),
        ([scene_file, "--probabilities", tmp_path / "P.npy", "--out", tmp_path], "is a folder"),
        (
            [
                scene_file,
                "--probabilities",
                tmp_path / "P.npy",
                "--method",
                "exact",
                "--samples",
                "10",
            ],
            "--samples",
        ),
        ([scene_file, "--probabilities", tmp_path / "P.npy", "--seed", "-1"], "--seed"),
    ]
    for args, fragment in cases:
        code, out, err = run_cli(capsys, *args)
        assert code == 2, (args, err)
        assert fragment in err, (fragment, err)
        assert out == ""


def test_usage_errors_exit_2(capsys, scene_file):
    with pytest.raises(SystemExit) as exc:
        cli.main(["decide", str(scene_file), "--probabilities", "a.npy", "--points", "b.npy"])
    assert exc.value.code == 2
    assert "not allowed with" in capsys.readouterr().err


def test_classifier_failure_exit_1(tmp_path, capsys, scene_file, cloud, monkeypatch):
    module = types.ModuleType("prsr.learning.probabilities")

    def support_probabilities(boxes, points, classifier=None):
        raise ModelFileError("default model file is corrupt")

    module.support_probabilities = support_probabilities
    monkeypatch.setitem(sys.modules, "prsr.learning.probabilities", module)
    out_file = tmp_path / "decision.json"
    code, _, err = run_cli(
        capsys, scene_file, "--points", write_cloud(tmp_path, cloud, "npy"), "--out", out_file
    )
    assert code == 1 and "prsr decide: failed: default model file is corrupt" in err
    assert not out_file.exists()


def test_classifier_missing_exit_1(tmp_path, capsys, scene_file, cloud, monkeypatch):
    monkeypatch.setitem(
        sys.modules, "prsr.learning.probabilities", None
    )  # import raises ImportError
    code, _, err = run_cli(capsys, scene_file, "--points", write_cloud(tmp_path, cloud, "npy"))
    assert code == 1 and "--probabilities" in err


def test_subprocess_exit_codes_and_clean_stdout(tmp_path, scene_file):
    np.save(tmp_path / "P.npy", P_TEST)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}

    def prsr_decide(*args):
        cmd = [sys.executable, "-m", "prsr", "decide", str(scene_file), *args]
        return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)

    ok = prsr_decide("--probabilities", str(tmp_path / "P.npy"))
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["chosen"] in IDS  # stdout is the report only
    bad = prsr_decide("--points", str(tmp_path / "none.ply"))
    assert bad.returncode == 2 and bad.stdout == ""
    assert "point-cloud file not found" in bad.stderr and "Traceback" not in bad.stderr


def test_sampler_path(tmp_path, capsys, rng):
    n = 9  # past the exact limit of method="auto"
    scene = {
        "schema": "prsr.scene/1",
        "boxes": [
            {"id": f"b{k}", "size": [0.4, 0.3, 0.3], "position": [0.5 * k, 1.0, 0.15]}
            for k in range(n)
        ],
    }
    (tmp_path / "s.json").write_text(json.dumps(scene))
    P = rng.uniform(0.01, 0.3, size=(n, n))
    np.save(tmp_path / "P.npy", P)
    args = [tmp_path / "s.json", "--probabilities", tmp_path / "P.npy", "--seed", 5, "--quiet"]
    code, out, err = run_cli(capsys, *args)
    assert code == 0, err
    report = json.loads(out)
    assert report["method"] == "mcmc"
    assert set(report["diagnostics"]["rhat"]) == {f"b{k}" for k in range(n)}
    marg = np.array(
        [[report["marginals"][a].get(b, 0.0) for b in report["ids"]] for a in report["ids"]]
    )
    assert np.all((marg >= 0) & (marg <= 1))
    again = json.loads(run_cli(capsys, *args)[1])  # same seed, same result (timings aside)
    for key in ("chosen", "expected_costs", "marginals"):
        assert again[key] == report[key]
    assert again["diagnostics"]["rhat"] == report["diagnostics"]["rhat"]


def test_default_classifier_end_to_end(tmp_path, capsys, scene_file, cloud):
    from prsr.io import load_scene
    from prsr.learning import probabilities as classifier

    cloud_file = write_cloud(tmp_path, cloud, "binary")
    code, out, err = run_cli(capsys, scene_file, "--points", cloud_file, "--quiet")
    assert code == 0, err
    report = json.loads(out)
    # The report carries exactly what the library computes from the same inputs.
    P = classifier.support_probabilities(list(load_scene(scene_file).boxes), cloud)
    for i, a in enumerate(IDS):
        for j, b in enumerate(IDS):
            if i != j:
                assert report["probabilities"][a][b] == pytest.approx(P[i, j], abs=1e-12)
    assert report["probabilities_source"] == "classifier"


def test_single_box_and_bom(tmp_path, capsys):
    scene = {"schema": "prsr.scene/1", "boxes": [SCENE["boxes"][0]]}
    (tmp_path / "one.json").write_bytes(b"\xef\xbb\xbf" + json.dumps(scene).encode())
    np.savetxt(tmp_path / "P.csv", [[0.0]], delimiter=",")
    code, out, err = run_cli(capsys, tmp_path / "one.json", "--probabilities", tmp_path / "P.csv")
    assert code == 0, err
    report = json.loads(out)
    assert report["chosen"] == "base" and report["expected_costs"] == {"base": 0.0}
    assert report["marginals"] == {"base": {}}


# --------------------------------------------------------------------------- input checks


@pytest.fixture
def sized_classifier(monkeypatch):
    """Stand-in for prsr.learning.probabilities for any n: P = 0.3 off the diagonal."""
    calls = []

    def support_probabilities(boxes, points, classifier=None):
        calls.append((list(boxes), np.array(points)))
        n = len(boxes)
        return 0.3 * (1 - np.eye(n))

    module = types.ModuleType("prsr.learning.probabilities")
    module.support_probabilities = support_probabilities
    monkeypatch.setitem(sys.modules, "prsr.learning.probabilities", module)
    return calls


def _scene_with(tmp_path, boxes, frame=None, name="s.json"):
    doc = {"schema": "prsr.scene/1", "boxes": boxes}
    if frame is not None:
        doc["frame"] = frame
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def test_decide_without_cloud(tmp_path, capsys, scene_file, fake_classifier):
    code, out, err = run_cli(capsys, scene_file)
    assert code == 0
    report = json.loads(out)
    assert report["input"]["points"] == 0 and report["input"]["dropped_points"] == 0
    (warning,) = report["input"]["warnings"]
    assert "no point cloud given" in warning and "geometry only" in warning
    assert f"prsr decide: warning: {warning}" in err
    ((boxes, points),) = fake_classifier
    assert points.shape == (0, 3) and len(boxes) == 3


def test_decide_with_probabilities_carries_no_cloud_fields(tmp_path, capsys, scene_file):
    np.save(tmp_path / "P.npy", P_TEST)
    code, out, _ = run_cli(capsys, scene_file, "--probabilities", tmp_path / "P.npy", "--quiet")
    assert code == 0
    assert json.loads(out)["input"] == {
        "points": None,
        "dropped_points": 0,
        "overlaps": [],
        "warnings": [],
    }


def test_nan_rows_dropped_and_counted(tmp_path, capsys, scene_file, cloud, fake_classifier):
    noisy = cloud.copy()
    noisy[[3, 50, 51]] = np.nan
    noisy[7, 2] = np.inf
    np.save(tmp_path / "c.npy", noisy)
    code, out, err = run_cli(capsys, scene_file, "--points", tmp_path / "c.npy")
    assert code == 0, err
    report = json.loads(out)
    assert report["input"]["dropped_points"] == 4
    assert report["input"]["points"] == len(cloud) - 4
    assert report["input"]["warnings"] == []  # the cloud lies on the boxes
    keep = np.ones(len(cloud), bool)
    keep[[3, 7, 50, 51]] = False
    np.testing.assert_array_equal(fake_classifier[0][1], cloud[keep])


def test_organised_cloud(tmp_path, capsys, scene_file, cloud, fake_classifier):
    grid = cloud.reshape(10, 20, 3).copy()
    grid[0, :5] = np.nan  # pixels without a return
    np.save(tmp_path / "organised.npy", grid)
    code, out, _ = run_cli(capsys, scene_file, "--points", tmp_path / "organised.npy", "--quiet")
    assert code == 0
    assert json.loads(out)["input"]["dropped_points"] == 5
    np.testing.assert_array_equal(fake_classifier[0][1], cloud[5:])


@pytest.mark.parametrize(
    ("transform", "fragment"),
    [
        (lambda c: 1000 * c, "millimetres (divide by 1000)?"),
        (lambda c: c + np.array([5.0, 0.0, 0.0]), "shifted or in another frame?"),
        (lambda c: c + np.array([0.0, 0.0, -5.0]), "shifted or in another frame?"),
    ],
)
def test_cloud_in_wrong_units_or_frame_warns(
    tmp_path, capsys, scene_file, cloud, fake_classifier, transform, fragment
):
    np.save(tmp_path / "c.npy", transform(cloud))
    code, out, err = run_cli(capsys, scene_file, "--points", tmp_path / "c.npy")
    assert code == 0
    (warning,) = json.loads(out)["input"]["warnings"]
    assert "wrong units or frame?" in warning and fragment in warning
    assert "only 0% of the 200 cloud points" in warning
    assert f"prsr decide: warning: {warning}" in err


def test_box_below_the_floor_refused(tmp_path, capsys, cloud, sized_classifier):
    boxes = [
        {"id": "ok", "size": [0.6, 0.4, 0.4], "position": [0.0, 1.0, 0.2]},
        {"id": "far", "size": [0.6, 0.4, 0.4], "position": [5, 20, -3]},
    ]
    path = _scene_with(tmp_path, boxes)
    np.save(tmp_path / "c.npy", cloud)
    code, out, err = run_cli(capsys, path, "--points", tmp_path / "c.npy")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "box 'far' (boxes[1]) pokes 320.0 cm through the container's floor (z = 0)" in err
    assert "--allow-outside" in err
    assert not sized_classifier
    code, out, err = run_cli(capsys, path, "--points", tmp_path / "c.npy", "--allow-outside")
    assert code == 0
    warnings = json.loads(out)["input"]["warnings"]
    assert any("box 'far'" in w and "Allowed by --allow-outside" in w for w in warnings)


def test_camera_frame_poses_refused(tmp_path, capsys, sized_classifier):
    # A stack in the container frame, then the same poses in a camera frame at the door
    # (0, -0.3, 1.2): x right, y down, z forward.  The upper boxes come out in front of
    # the door (y < 0) and the whole stack floats.
    world = [(0.0, 2.0, 0.2), (0.0, 2.0, 0.6), (0.0, 2.0, 1.0), (0.0, 2.0, 1.4)]
    camera = [(x, -(z - 1.2), y + 0.3) for x, y, z in world]
    boxes = [{"id": f"b{k}", "size": [0.6, 0.4, 0.4], "position": p} for k, p in enumerate(camera)]
    code, _, err = run_cli(capsys, _scene_with(tmp_path, boxes), "--quiet")
    assert code == 2
    assert "box 'b3' (boxes[3]) pokes 40.0 cm through the container's door plane (y = 0)" in err
    assert "camera's, y down" in err


def test_frame_is_used(tmp_path, capsys, sized_classifier):
    boxes = [{"id": "A", "size": [0.6, 0.4, 0.4], "position": [1.1, 1.0, 0.2]}]
    frame = {"width": 2.35, "length": 5.9, "height": 2.39}
    # x in [0.8, 1.4] pokes 22.5 cm through the right wall at x = 1.175.
    code, _, err = run_cli(capsys, _scene_with(tmp_path, boxes, frame), "--quiet")
    assert (
        code == 2 and "box 'A' (boxes[0]) pokes 22.5 cm through the container's right wall" in err
    )
    # Without a frame, only the floor and the door bound the scene.
    code, _, err = run_cli(capsys, _scene_with(tmp_path, boxes), "--quiet")
    assert code == 0, err
    tall = [{"id": "T", "size": [0.4, 0.4, 0.4], "position": [0.0, 1.0, 2.3]}]
    code, _, err = run_cli(capsys, _scene_with(tmp_path, tall, frame), "--quiet")
    assert code == 2 and "roof (z = height)" in err


def test_overlapping_boxes_refused_then_allowed(tmp_path, capsys, sized_classifier):
    # B is A moved 0.5 m along x: same 0.6 m wide boxes overlap by 0.6 - 0.5 = 0.1 m.
    # C is a unit-ish cube yawed 45 degrees, 1.2 m from D along x: D's half width 0.5
    # plus C's half diagonal sqrt(2)/2 minus 1.2 = 0.00711 m (reported, under 2 cm).
    boxes = [
        {"id": "A", "size": [0.6, 0.4, 0.4], "position": [0.0, 1.0, 0.2]},
        {"id": "B", "size": [0.6, 0.4, 0.4], "position": [0.5, 1.0, 0.2]},
        {"id": "D", "size": [1, 1, 1], "position": [-0.5, 3.0, 0.5]},
        {
            "id": "C",
            "size": [1, 1, 1],
            "position": [0.7, 3.0, 0.5],
            "orientation": [0, 0, np.sin(np.pi / 8), np.cos(np.pi / 8)],
        },
    ]
    path = _scene_with(tmp_path, boxes)
    code, out, err = run_cli(capsys, path)
    assert code == 2 and out == ""
    assert "box 'A' (boxes[0]) and box 'B' (boxes[1]) interpenetrate by 10.0 cm; 2 pairs" in err
    assert "--allow-overlap" in err and not sized_classifier
    code, out, err = run_cli(capsys, path, "--allow-overlap")
    assert code == 0
    overlaps = json.loads(out)["input"]["overlaps"]
    assert [o["boxes"] for o in overlaps] == [["A", "B"], ["D", "C"]]
    assert overlaps[0]["depth"] == pytest.approx(0.1, abs=1e-6)
    assert overlaps[1]["depth"] == pytest.approx(0.5 + np.sqrt(2) / 2 - 1.2, abs=1e-6)
    assert "interpenetrate" in err
    # Under the tolerance: reported, not refused.
    code, out, _ = run_cli(capsys, _scene_with(tmp_path, boxes[2:], name="t.json"), "--quiet")
    assert code == 0
    (o,) = json.loads(out)["input"]["overlaps"]
    assert o["boxes"] == ["D", "C"]


def test_wxyz_quaternions_get_a_hint(tmp_path, capsys, fake_classifier):
    yaws = [0.05, 0.3, -0.2]
    xyzw = [[0, 0, np.sin(a / 2), np.cos(a / 2)] for a in yaws]
    boxes = [
        {"id": f"b{k}", "size": [0.4, 0.3, 0.3], "position": [0.6 * k - 0.6, 1.0, 0.15]}
        for k in range(3)
    ]
    right = [{**b, "orientation": q} for b, q in zip(boxes, xyzw)]
    code, out, _ = run_cli(capsys, _scene_with(tmp_path, right), "--quiet")
    assert code == 0 and json.loads(out)["input"]["warnings"][1:] == []
    wrong = [{**b, "orientation": [q[3], *q[:3]]} for b, q in zip(boxes, xyzw)]
    code, out, err = run_cli(capsys, _scene_with(tmp_path, wrong))
    assert code == 0
    hints = [w for w in json.loads(out)["input"]["warnings"] if "did you give w, x, y, z?" in w]
    assert len(hints) == 1 and "box 'b0' (boxes[0]) and 2 more" in hints[0]
    assert "did you give w, x, y, z?" in err


def test_all_nan_cloud_is_an_empty_one(tmp_path, capsys, scene_file, fake_classifier):
    np.save(tmp_path / "c.npy", np.full((5, 3), np.nan))
    code, out, _ = run_cli(capsys, scene_file, "--points", tmp_path / "c.npy", "--quiet")
    assert code == 0
    checked = json.loads(out)["input"]
    assert checked["points"] == 0 and checked["dropped_points"] == 5
    (warning,) = checked["warnings"]
    assert warning.startswith("the point cloud has no points (5 were NaN or infinite")
    assert fake_classifier[0][1].shape == (0, 3)


def test_a_sampler_that_has_not_converged_is_said_in_the_commands_words(capsys, tmp_path):
    """The library's ConvergenceWarning came out raw: a file path, the source line, and
    advice in the API's names only."""
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(SCENE))
    np.save(tmp_path / "P.npy", np.full((3, 3), 0.5))
    args = (scene, "--probabilities", tmp_path / "P.npy", "--method", "mcmc", "--samples", "5")
    code, out, err = run_cli(capsys, *args)
    assert code == 0, err
    (line,) = [x for x in err.splitlines() if "converge" in x]  # 5 draws: too few to tell
    assert line.startswith("prsr decide: warning: too few draws to confirm convergence")
    assert "Here --samples N sets num_samples" in line
    assert ".py:" not in err and "sample_posterior(" not in err
    assert json.loads(out)["diagnostics"]["max_rhat"] > 1.01  # the report holds it
    code, out, err = run_cli(capsys, *args, "--quiet")
    assert code == 0 and err == ""
