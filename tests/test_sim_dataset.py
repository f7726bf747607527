"""Tests of prsr.sim data sets: generation (parallel, resumable), loading, incomplete sets."""

from __future__ import annotations

import concurrent.futures
import json
import math

import numpy as np
import pytest

from prsr.exceptions import InvalidInputError
from prsr.sim import (
    SimulatedScene,
    dataset_pairs,
    derive_seed,
    generate_dataset,
    generate_scene,
    incomplete_sets,
    labelled_pairs,
    load_dataset,
    nontransitive_fraction,
)
from prsr.sim.dataset import MANIFEST_NAME, scene_file_name

TINY = {"min_boxes": 6, "max_boxes": 8, "resolution": (40, 30)}


def _same(a: SimulatedScene, b: SimulatedScene) -> bool:
    return (
        a.n == b.n
        and np.array_equal(a.points, b.points)
        and np.array_equal(a.support, b.support)
        and all(x.position == y.position for x, y in zip(a.boxes, b.boxes, strict=True))
    )


@pytest.fixture(scope="module")
def serial_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as ex:
        ds = generate_dataset(out, 3, 42, executor=ex, progress=False, **TINY)
    return ds


def test_dataset_files_and_manifest(serial_dataset):
    ds = serial_dataset
    assert len(ds) == 3 and ds.complete and ds.seed == 42
    manifest = json.loads((ds.directory / MANIFEST_NAME).read_text())
    assert manifest["format"] == "prsr.sim.dataset" and manifest["format_version"] == 1
    assert set(manifest["versions"]) == {"prsr", "pybullet", "numpy"}
    assert manifest["params"]["layout"]["min_boxes"] == 6
    for k, entry in enumerate(manifest["scenes"]):
        assert entry["file"] == scene_file_name(k)
        assert entry["seed"] == derive_seed(42, k)
        # scene k is generate_scene(derive_seed(seed, k), ...): rebuild it independently
        assert _same(ds[k], generate_scene(entry["seed"], **TINY))


def test_default_process_pool_gives_the_same_scenes(serial_dataset, tmp_path):
    ds = generate_dataset(tmp_path, 3, 42, progress=False, **TINY)
    assert all(_same(a, b) for a, b in zip(ds, serial_dataset, strict=True))


def test_dask_local_cluster_executor(serial_dataset, tmp_path):
    import distributed  # a dev dependency: the Dask executor path must be exercised

    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        ds = generate_dataset(
            tmp_path, 3, 42, executor=client.get_executor(), progress=False, **TINY
        )
    assert all(_same(a, b) for a, b in zip(ds, serial_dataset, strict=True))


def test_generation_resumes(tmp_path):
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as ex:
        generate_dataset(tmp_path, 2, 5, executor=ex, progress=False, **TINY)
        first = tmp_path / scene_file_name(0)
        stamp = first.stat().st_mtime_ns
        (tmp_path / scene_file_name(1)).write_bytes(b"truncated")  # a broken file is redone
        ds = generate_dataset(tmp_path, 3, 5, executor=ex, progress=False, **TINY)
    assert first.stat().st_mtime_ns == stamp  # kept, not regenerated
    assert len(ds) == 3 and ds.complete
    assert ds[1].seed == derive_seed(5, 1)
    with pytest.raises(InvalidInputError, match="other parameters"):
        generate_dataset(tmp_path, 3, 6, progress=False, **TINY)


def test_load_dataset_errors(tmp_path):
    with pytest.raises(InvalidInputError, match="not a prsr data set"):
        load_dataset(tmp_path)
    (tmp_path / MANIFEST_NAME).write_text("{")
    with pytest.raises(InvalidInputError, match="not valid JSON"):
        load_dataset(tmp_path)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"num_scenes": 0}, "num_scenes must be an integer >= 1"),
        ({"random_state": -2}, "random_state must be a non-negative int"),
        ({"executor": "pool"}, "executor must be a concurrent.futures.Executor"),
        ({"boxes": 3}, "unknown option 'boxes'"),
    ],
)
def test_generate_dataset_bad_input(tmp_path, kwargs, match):
    args = {"out_dir": tmp_path, "num_scenes": 1, "random_state": 0, "progress": False, **kwargs}
    with pytest.raises(InvalidInputError, match=match):
        generate_dataset(**args)


def test_incomplete_sets_and_pairs(serial_dataset):
    scene = max(serial_dataset, key=lambda s: len(s.detectable))
    c = set(scene.detectable.tolist())
    k = len(c)
    assert k > 3
    sets = incomplete_sets(scene, size=3, num_sets=4, random_state=0)
    assert len({tuple(s) for s in sets}) == 4
    for s in sets:
        assert len(s) == 3 and set(s.tolist()) <= c and list(s) == sorted(s)
    again = incomplete_sets(scene, size=3, num_sets=4, random_state=0)
    assert all(np.array_equal(a, b) for a, b in zip(sets, again, strict=True))
    everything = incomplete_sets(scene, size=3, num_sets=math.comb(k, 3), random_state=1)
    assert len({tuple(s) for s in everything}) == math.comb(k, 3)
    pairs = labelled_pairs(scene, sets[0])
    assert pairs.shape == (6, 3)
    # independent loop over the support matrix
    for i, j, label in pairs:
        assert i != j and label == int(scene.support[i, j])
    with pytest.raises(InvalidInputError, match="strict subset"):
        incomplete_sets(scene, size=k)
    with pytest.raises(InvalidInputError, match="exceeds"):
        incomplete_sets(scene, size=3, num_sets=math.comb(k, 3) + 1)
    with pytest.raises(InvalidInputError, match="distinct"):
        labelled_pairs(scene, [0, 0])


def test_dataset_pairs(serial_dataset):
    rows = dataset_pairs(serial_dataset, size=3, sets_per_scene=2, random_state=0)
    assert rows.shape[1] == 5
    eligible = sum(len(s.detectable) > 3 for s in serial_dataset)
    assert len(rows) == eligible * 2 * 6
    for scene_idx, _, i, j, label in rows:
        assert label == int(serial_dataset[int(scene_idx)].support[i, j])


def test_nontransitive_fraction_against_a_loop(rng):
    for _ in range(20):
        n = int(rng.integers(3, 8))
        s = rng.random((n, n)) < 0.4
        np.fill_diagonal(s, False)
        chains = broken = 0
        for i in range(n):
            for j in range(n):
                for k in range(n):
                    if len({i, j, k}) == 3 and s[i, j] and s[j, k]:
                        chains += 1
                        broken += not s[i, k]
        got = nontransitive_fraction(s)
        if chains:
            assert got == pytest.approx(broken / chains)
        else:
            assert math.isnan(got)
