import itertools
import json
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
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
    """Stand-in for prsr.classifier: records its inputs and returns P_TEST."""
    calls = []

    def support_probabilities(boxes, points, classifier=None):
        calls.append((list(boxes), np.array(points)))
        return P_TEST.copy()

    module = types.ModuleType("prsr.classifier")
    module.support_probabilities = support_probabilities
    monkeypatch.setitem(sys.modules, "prsr.classifier", module)
    return calls


def run_cli(capsys, *args):
    code = cli.main(["decide", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


def write_cloud(tmp_path, cloud, fmt):
    if fmt == "npy":
        path = tmp_path / "cloud.npy"
        np.save(path, cloud)
    elif fmt == "npz":
        path = tmp_path / "cloud.npz"
        np.savez(path, points=cloud)
    else:
        path = tmp_path / f"cloud_{fmt}.ply"
        vertex = np.empty(len(cloud), dtype=[("x", "f8"), ("y", "f8"), ("z", "f8")])
        vertex["x"], vertex["y"], vertex["z"] = cloud.T
        PlyData([PlyElement.describe(vertex, "vertex")], text=fmt == "ascii").write(str(path))
    return path


@pytest.mark.parametrize("fmt", ["npy", "npz", "ascii", "binary"])
def test_decide_from_points(tmp_path, capsys, scene_file, cloud, fake_classifier, fmt):
    cloud_file = write_cloud(tmp_path, cloud, fmt)
    code, out, err = run_cli(capsys, scene_file, "--points", cloud_file)
    assert code == 0, err
    ((boxes, points),) = fake_classifier
    np.testing.assert_allclose(points, cloud, rtol=1e-12 if fmt != "ascii" else 1e-7)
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
        (lambda d: (np.save(d / "c.npy", np.full((5, 3), np.nan)), d / "c.npy")[1], "not finite"),
        (lambda d: (d / "c.xyz").touch() or d / "c.xyz", "unknown point-cloud format"),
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
        cli.main(["decide", str(scene_file)])  # neither --points nor --probabilities
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        cli.main(["decide", str(scene_file), "--probabilities", "a.npy", "--points", "b.npy"])
    assert exc.value.code == 2
    assert "not allowed with" in capsys.readouterr().err


def test_classifier_failure_exit_1(tmp_path, capsys, scene_file, cloud, monkeypatch):
    module = types.ModuleType("prsr.classifier")

    def support_probabilities(boxes, points, classifier=None):
        raise ModelFileError("default model file is corrupt")

    module.support_probabilities = support_probabilities
    monkeypatch.setitem(sys.modules, "prsr.classifier", module)
    out_file = tmp_path / "decision.json"
    code, _, err = run_cli(
        capsys, scene_file, "--points", write_cloud(tmp_path, cloud, "npy"), "--out", out_file
    )
    assert code == 1 and "prsr decide: failed: default model file is corrupt" in err
    assert not out_file.exists()


def test_classifier_missing_exit_1(tmp_path, capsys, scene_file, cloud, monkeypatch):
    monkeypatch.setitem(sys.modules, "prsr.classifier", None)  # import raises ImportError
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
    from prsr import classifier
    from prsr.io import load_scene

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
