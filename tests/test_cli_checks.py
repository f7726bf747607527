"""Every command checks its input before the work: one line, exit 2, no traceback, fast.

Each case below is something that used to run the classifier, the simulator or
inference before failing (or failed with a traceback).  The CLI runs in this
process (``prsr.cli.main``) with the heavy modules imported beforehand, so the
time bound measures the command's own work, not Python's imports.
"""

from __future__ import annotations

import json
import os
import stat
import time
from pathlib import Path

import numpy as np
import pytest
import skops.io as sio

from prsr.cli import main

#: The checks run before any expensive step; every case must fail within this.
TIME_LIMIT_S = 2.0


@pytest.fixture(scope="module", autouse=True)
def _imported():
    """Import what the commands import lazily, so that timings are of the checks only."""
    import prsr.classifier
    import prsr.decision
    import prsr.exact
    import prsr.mcmc
    import prsr.sim
    import prsr.training
    import prsr.unload

    prsr.classifier.load_default_classifier()


def _grid_boxes(n: int, size: float = 0.1) -> list[dict]:
    """n non-overlapping cubes inside the default container (x across, y from the door)."""
    step = size * 1.1
    nx, ny = int(2.2 // step), int(3.9 // step)
    boxes = []
    for k in range(n):
        i, j, layer = k % nx, (k // nx) % ny, k // (nx * ny)
        boxes.append(
            {
                "id": f"b{k}",
                "size": [size, size, size],
                "position": [-1.1 + step * (i + 0.5), step * (j + 0.5), size * (layer + 0.5)],
            }
        )
    return boxes


def _scene(tmp_path, boxes, name="scene.json", **extra) -> str:
    path = tmp_path / name
    path.write_text(json.dumps({"schema": "prsr.scene/1", "boxes": boxes, **extra}))
    return str(path)


def _cloud(tmp_path, n=200) -> str:
    path = tmp_path / "cloud.npy"
    np.save(path, np.random.default_rng(0).uniform([-1, 0, 0], [1, 4, 2], (n, 3)))
    return str(path)


def _simulate(tmp_path, *options) -> list[str]:
    """``prsr simulate`` of one scene into a new folder, with ``options``."""
    return ["simulate", "--scenes", "1", "--out", str(tmp_path / "d"), *options]


def _two_boxes():
    return [
        {"id": "A", "size": [0.6, 0.4, 0.4], "position": [0.0, 3.0, 0.2]},
        {"id": "B", "size": [0.6, 0.4, 0.4], "position": [0.0, 3.0, 0.6]},
    ]


def _in_millimetres(boxes):
    return [
        {**b, "size": [1000 * v for v in b["size"]], "position": [1000 * v for v in b["position"]]}
        for b in boxes
    ]


def _model_of_20_features(tmp_path) -> str:
    """A model file as another prsr (or a hand-made script) could write: 20 columns."""
    import prsr.learning.model_file as C
    from prsr.learning import SupportClassifier

    rng = np.random.default_rng(0)
    X = np.r_[rng.normal(size=(10, 20)), rng.normal(size=(10, 20)) + 3]
    clf = SupportClassifier(C=1.0, gamma="scale", cv=2).fit(X, np.r_[[False] * 10, [True] * 10])
    names = [f"f{k}" for k in range(20)]
    path = tmp_path / "wide.skops"
    payload = {
        "format": C.FILE_FORMAT,
        "format_version": C.FILE_FORMAT_VERSION,
        "metadata": {
            "features": {"d": 1.0, "sigma": 0.5, "normaliser": "density"},
            "feature_set": {"version": 1, "names": names},
            "versions": C._versions(),
        },
        "classifier": clf,
    }
    sio.dump(payload, path)
    return str(path)


def _ply_with_list_x(tmp_path) -> str:
    path = tmp_path / "cloud.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty list uchar float x\n"
        "property float y\nproperty float z\nend_header\n2 0.1 0.2 1.0 0.5\n1 0.3 1.0 0.5\n"
    )
    return str(path)


def _deep_scene(tmp_path, depth=100_000) -> str:
    boxes = json.dumps(_two_boxes())
    path = tmp_path / "deep.json"
    path.write_text(
        f'{{"schema": "prsr.scene/1", "boxes": {boxes}, "metadata": {{"x": '
        + "[" * depth
        + "]" * depth
        + "}}"
    )
    return str(path)


def _boxes(n: int) -> list[str]:
    return ["--min-boxes", str(n), "--max-boxes", str(n)]


def _a_file(tmp_path, name="taken") -> str:
    path = tmp_path / name
    path.write_text("not a folder\n")
    return str(path)


# (argv builder, words the one line must contain)
CASES = {
    "decide: 65 boxes, over the sampler's 64": (
        lambda t: ["decide", _scene(t, _grid_boxes(65)), "--points", _cloud(t)],
        ["65 boxes", "at most 64"],
    ),
    "decide: a scene in millimetres, no cloud, before features": (
        lambda t: ["decide", _scene(t, _in_millimetres(_two_boxes()))],
        ["box 'A'", "600 m long", "millimetres", "--allow-outside"],
    ),
    "decide: 2000 boxes with a cloud, before features": (
        lambda t: ["decide", _scene(t, _grid_boxes(2000)), "--points", _cloud(t, 20_000)],
        ["2000 boxes", "at most 64"],
    ),
    "decide: 9 boxes with --method exact": (
        lambda t: ["decide", _scene(t, _grid_boxes(9)), "--points", _cloud(t), "--method", "exact"],
        ["--method exact", "at most 8"],
    ),
    "decide: a 400-digit integer coordinate": (
        lambda t: [
            "decide",
            _scene(t, [{"id": "A", "size": [1, 1, 1], "position": [0, 10**399, 0.5]}]),
            "--points",
            _cloud(t),
        ],
        ["boxes[0].position[1]", "out of range"],
    ),
    "decide: 100k nested arrays in metadata": (
        lambda t: ["decide", _deep_scene(t), "--points", _cloud(t)],
        ["deep.json", "nested too deeply"],
    ),
    "decide: a position of 1e300 with a cloud": (
        lambda t: [
            "decide",
            _scene(t, [*_two_boxes(), {"id": "far", "size": [1, 1, 1], "position": [0, 1e300, 1]}]),
            "--points",
            _cloud(t),
        ],
        ["boxes[2].position[1]", "out of range", "1e+300"],
    ),
    "decide: a PLY whose x is a list property": (
        lambda t: ["decide", _scene(t, _two_boxes()), "--points", _ply_with_list_x(t)],
        ["cloud.ply", "'x'", "lists"],
    ),
    "decide: --out where the system refuses a file": (
        lambda t: [
            "decide",
            _scene(t, _two_boxes()),
            "--points",
            _cloud(t),
            "--out",
            "/proc/prsr-report.json",
        ],
        ["--out /proc/prsr-report.json", "cannot write"],
    ),
    "decide: --out name too long for the file system": (
        lambda t: [
            "decide",
            _scene(t, _two_boxes()),
            "--points",
            _cloud(t),
            "--out",
            str(t / ("r" * 300 + ".json")),
        ],
        ["--out", "305 bytes", "allows 255", "shorter name"],
    ),
    "decide: --out in a folder that does not exist": (
        lambda t: [
            "decide",
            _scene(t, _two_boxes()),
            "--points",
            _cloud(t),
            "--out",
            str(t / "no" / "such" / "r.json"),
        ],
        ["--out", "does not exist"],
    ),
    "decide: --out names the scene file": (
        lambda t: ["decide", _scene(t, _two_boxes()), "--out", str(t / "scene.json")],
        ["--out", "is the file of SCENE.json", "would replace it", "another file name"],
    ),
    "decide: --out names the cloud file": (
        lambda t: ["decide", _scene(t, _two_boxes()), "--points", _cloud(t), "--out", "cloud.npy"],
        ["--out cloud.npy", "is the file of --points", "would replace it"],
    ),
    "decide: --figure names --out's file": (
        lambda t: ["decide", _scene(t, _two_boxes()), "--out", "d.svg", "--figure", "d.svg"],
        ["--figure d.svg", "is the file of --out", "one would overwrite the other"],
    ),
    "simulate: --out names an existing file": (
        lambda t: ["simulate", "--scenes", "1", "--out", _a_file(t)],
        ["--out", "is a file"],
    ),
    "simulate: --out below a file": (
        lambda t: ["simulate", "--scenes", "1", "--out", os.path.join(_a_file(t), "sub")],
        ["--out", "cannot create the folder"],
    ),
    "simulate: more boxes than fit in the container": (
        lambda t: ["simulate", "--scenes", "1", "--out", str(t / "d"), *_boxes(1000)],
        ["min_boxes=1000", "cannot fit"],
    ),
    "simulate: --max-boxes past what the container holds, before simulating": (
        lambda t: _simulate(t, "--max-boxes", "5000"),
        ["max_boxes=5000", "cannot fit", "at most 624"],
    ),
    "simulate: a removal test of 1e9 simulated seconds": (
        lambda t: _simulate(t, "--duration", "1e9"),
        ["GroundTruthOptions.duration must be <= 60.0", "got 1000000000.0"],
    ),
    "simulate: a sensor of ten billion rays, before simulating": (
        lambda t: _simulate(t, "--resolution", "100000x100000"),
        ["resolution 100000x100000", "10,000,000,000 rays", "at most 2048 x 2048"],
    ),
    "simulate: a container width in millimetres": (
        lambda t: _simulate(t, "--width", "2350"),
        ["Container.width must be <= 100.0", "got 2350.0"],
    ),
    "simulate: a rotation threshold past a half turn": (
        lambda t: _simulate(t, "--rotation-threshold", "500"),
        ["rotation_threshold must be <= 180.0"],
    ),
    "simulate: a position threshold no box can pass": (
        lambda t: _simulate(t, "--position-threshold", "1e9"),
        ["position_threshold must be <= 1.0"],
    ),
    "unload: two billion containers": (
        lambda t: ["unload", "--containers", "2000000000"],
        ["--containers must be at most 100000", "got 2000000000"],
    ),
    "unload: --samples whose draws do not fit in memory, before simulating": (
        lambda t: ["unload", "--containers", "1", "--samples", "2000000000"],
        ["--samples 2000000000", "GB of draws", "Ask for at most"],
    ),
    "decide: --samples whose draws do not fit in memory, before features": (
        lambda t: [
            "decide",
            _scene(t, _grid_boxes(10)),
            "--method",
            "mcmc",
            "--samples",
            "2000000000",
        ],
        ["--samples 2000000000", "GB of draws (4 chains of 10 objects)", "Ask for at most"],
    ),
    "train: --data names an existing file": (
        lambda t: ["train", "--data", _a_file(t), "--out", str(t / "m.skops")],
        ["--data", "is a file"],
    ),
    "train: --C 0 before simulating": (
        lambda t: ["train", "--data", str(t / "new"), "--scenes", "2", "--C", "0"],
        ["--C", "> 0", "got 0.0"],
    ),
    "train: --out the system refuses, before simulating": (
        lambda t: ["train", "--data", str(t / "new"), "--scenes", "2", "--out", "/proc/m.skops"],
        ["--out /proc/m.skops", "cannot write"],
    ),
    "unload: 1000 boxes, before simulating": (
        lambda t: ["unload", "--containers", "1", *_boxes(1000)],
        ["--min-boxes", "1000", "cannot fit"],
    ),
    "unload: --model trained on another feature count": (
        lambda t: ["unload", "--containers", "1", "--model", _model_of_20_features(t)],
        ["--model", "wide.skops", "20 features", "19"],
    ),
    "unload: --model file missing": (
        lambda t: ["unload", "--containers", "1", "--model", str(t / "missing.skops")],
        ["--model", "missing.skops", "does not exist", "prsr train"],
    ),
    "unload: --out below a file": (
        lambda t: ["unload", "--containers", "1", "--out", os.path.join(_a_file(t), "sub")],
        ["--out", "cannot create"],
    ),
    "demo: 1000 boxes, before simulating": (
        lambda t: ["demo", "--boxes", "1000", "--no-figure"],
        ["--boxes 1000", "cannot fit"],
    ),
    "demo: --set-size over --boxes, before simulating": (
        lambda t: ["demo", "--boxes", "3", "--set-size", "10", "--no-figure"],
        ["--set-size 10", "holds 3 boxes", "--set-size all"],
    ),
    "demo: --set-size over the default container's boxes, before simulating": (
        lambda t: ["demo", "--set-size", "45", "--no-figure"],
        ["--set-size 45", "holds 30 to 40 boxes"],
    ),
    "demo: figure folder below a file": (
        lambda t: ["demo", "--boxes", "5", "--out", os.path.join(_a_file(t), "fig")],
        ["--out", "cannot create"],
    ),
    "evaluate: --out names an existing file": (
        lambda t: ["evaluate", "--small", "--out", _a_file(t)],
        ["--out", "is a file"],
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_fails_first_in_one_line(case, tmp_path, capfd, monkeypatch):
    build, words = CASES[case]
    monkeypatch.chdir(tmp_path)  # anything a command would create lands here
    argv = build(tmp_path)
    capfd.readouterr()
    t0 = time.perf_counter()
    code = main(argv)
    elapsed = time.perf_counter() - t0
    out, err = capfd.readouterr()
    lines = err.splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith(f"prsr {argv[0]}: error: "), err
    assert "Traceback" not in err + out
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert elapsed < TIME_LIMIT_S, f"{case}: {elapsed:.2f} s"
    # nothing was simulated or written
    made = {p.name for p in tmp_path.rglob("*")} - {"cloud.npy", "cloud.ply", "taken"}
    assert not any(n.endswith((".npz", ".skops", ".png", ".md")) for n in made - {"wide.skops"})
    assert not any(n.startswith(".") and n.endswith(".tmp") for n in made)


def test_an_output_that_names_an_input_leaves_the_input_as_it_was(tmp_path, capfd):
    """--out on the scene file (also through a symbolic link) is refused and the scene kept."""
    scene = Path(_scene(tmp_path, _two_boxes()))
    before = scene.read_bytes()
    (tmp_path / "link.json").symlink_to(scene)
    for out in (scene, tmp_path / "link.json", tmp_path / "." / "scene.json"):
        assert main(["decide", str(scene), "--out", str(out), "--quiet"]) == 2
        assert "is the file of SCENE.json" in capfd.readouterr().err
        assert scene.read_bytes() == before
    out = tmp_path / "r.json"
    assert main(["decide", str(scene), "--out", str(out), "--quiet", "--policy", "payoff"]) == 0
    assert json.loads(out.read_text())["schema"] == "prsr.decision/1"


def test_train_refuses_to_write_its_model_over_a_file_of_the_data_set(tmp_path, capfd):
    data = tmp_path / "d"
    data.mkdir()
    for name in ("manifest.json", "scene_00000.npz"):
        (data / name).write_text("kept\n")
        assert main(["train", "--data", str(data), "--out", str(data / name)]) == 2
        err = capfd.readouterr().err
        assert f"--out {data / name}: is a file of the data set --data {data}" in err
        assert (data / name).read_text() == "kept\n"


HUGE = "1" + "0" * 20  # 10**20

TOO_LARGE = [
    (["simulate", "--scenes", "1", "--out", "d", "--max-boxes", HUGE], "--max-boxes", "integer"),
    (["simulate", "--scenes", "1", "--out", "d", "--workers", "2147483647"], "--workers", "1024"),
    (["unload", "--containers", HUGE], "--containers", "integer"),
    (["unload", "--jobs", "5000"], "--jobs", "1024"),
    (["evaluate", "--small", "--processes", "2000"], "--processes", "1024"),
    (["train", "--scenes", "2", "--workers", HUGE], "--workers", "integer"),
    (["decide", "s.json", "--samples", HUGE], "--samples", "integer"),
]


@pytest.mark.parametrize(("argv", "flag", "bound"), TOO_LARGE)
def test_counts_too_large_for_the_machine_are_usage_errors(
    argv, flag, bound, tmp_path, capfd, monkeypatch
):
    """Each of these died with an OverflowError or a ValueError from numpy or a process
    pool, some after simulating a container."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    out, err = capfd.readouterr()
    assert exit_.value.code == 2
    assert "Traceback" not in out + err
    last = err.splitlines()[-1]
    assert last.startswith(f"prsr {argv[0]}: error: argument {flag}: must be "), last
    expected = "at most 1024 processes" if bound == "1024" else "integer of at most 2147483647"
    assert expected in last and argv[-1] in last
    assert list(tmp_path.iterdir()) == []


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_reports_honour_the_umask(tmp_path, capfd, umask):
    from prsr.io import atomic_write_text

    scene = _scene(tmp_path, _two_boxes())
    P = tmp_path / "P.csv"
    P.write_text("0,0.9\n0.1,0\n")
    out = tmp_path / "report.json"
    out.write_text("old")
    os.chmod(out, 0o600)
    old = os.umask(umask)
    try:
        assert main(["decide", scene, "--probabilities", str(P), "--out", str(out)]) == 0
        atomic_write_text(tmp_path / "new.txt", "x")
    finally:
        os.umask(old)
    # replacing a file gives the umask's mode too (the old file's mode is not kept)
    assert _mode(out) == 0o666 & ~umask
    assert _mode(tmp_path / "new.txt") == 0o666 & ~umask
    assert json.loads(out.read_text())["chosen"] == "B"


def test_the_command_line_starts_without_the_heavy_libraries():
    """Argument errors are found before scikit-learn, scipy, numba or pybullet load."""
    import subprocess
    import sys

    heavy = ("sklearn", "scipy", "numba", "pybullet", "matplotlib")
    code = (
        "import sys, prsr, prsr.cli; prsr.cli.build_parser();"
        f"print([m for m in {heavy!r} if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "prsr", "unload", "--min-boxes", "1000", "--max-boxes", "1000"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert len(bad.stderr.splitlines()) == 1 and "cannot fit" in bad.stderr
