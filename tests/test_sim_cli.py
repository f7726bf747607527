"""Tests of the ``prsr simulate`` command."""

from __future__ import annotations

import json

import numpy as np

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
