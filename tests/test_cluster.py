"""``--scheduler ADDRESS``: the commands' scenes on a Dask cluster (prsr/_commands/_cluster.py).

A cluster of two worker processes with one thread each, on 127.0.0.1 only, is
started once for the module; every result made there must be bit-identical to
the serial run with the same seed.
"""

from __future__ import annotations

import json
import socket
import sys
import time

import numpy as np
import pytest

from prsr.cli import main
from prsr.sim import SimulatedScene, derive_seed, generate_scene, load_dataset

distributed = pytest.importorskip("distributed")  # a dev dependency; the extra 'prsr[dask]'

TINY = ["--min-boxes", "4", "--max-boxes", "5", "--resolution", "24x18"]


@pytest.fixture(scope="module")
def scheduler():
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",  # not 8787: other test runs may hold it
    ) as cluster:
        yield cluster.scheduler_address


@pytest.fixture
def closed_port():
    """A port on 127.0.0.1 where nothing listens."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"tcp://127.0.0.1:{port}"


def _same_scene(a: SimulatedScene, b: SimulatedScene) -> bool:
    arrays = ("points", "point_box", "support", "displacement", "rotation", "separation")
    return (
        a.seed == b.seed
        and a.params == b.params
        and a.diagnostics == b.diagnostics
        and [x.to_dict() for x in a.boxes] == [x.to_dict() for x in b.boxes]
        # NaN marks the rows the contact labeller did not removal-test: equal when both are
        and all(np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True) for k in arrays)
    )


def test_simulate_on_the_cluster_is_bit_identical_to_serial(scheduler, tmp_path, capsys):
    out = tmp_path / "ds"
    argv = ["simulate", "--scenes", "4", "--seed", "42", "--out", str(out), *TINY]
    assert main([*argv, "--scheduler", scheduler, "--quiet"]) == 0
    ds = load_dataset(out)
    assert len(ds) == 4 and ds.complete
    for k, scene in enumerate(ds):
        # the serial reference: scene k made here, in this process
        ref = generate_scene(derive_seed(42, k), min_boxes=4, max_boxes=5, resolution=(24, 18))
        assert _same_scene(scene, ref), k


def _without_times(results: dict) -> dict:
    """Everything but the wall-clock seconds (of the stages, per step)."""
    for run in results["results"]:
        run.pop("stage_seconds")
        run["metrics"].pop("seconds_per_step")
        for step in run["steps"]:
            step.pop("times")
    results.pop("summary")  # means of the metrics, seconds included
    return results


@pytest.mark.slow
def test_unload_on_the_cluster_is_bit_identical_to_serial(scheduler, tmp_path, capsys):
    argv = ["unload", "--containers", "3", "--policy", "height,random,oracle", "--seed", "5"]
    argv += ["--min-boxes", "4", "--max-boxes", "4", "--quiet"]
    assert main([*argv, "--out", str(tmp_path / "serial")]) == 0
    assert main([*argv, "--out", str(tmp_path / "dask"), "--scheduler", scheduler]) == 0
    serial, dask = (
        _without_times(json.loads((tmp_path / d / "unload_results.json").read_text()))
        for d in ("serial", "dask")
    )
    assert len(serial["results"]) == 9 and sum(len(r["steps"]) for r in serial["results"]) > 9
    assert dask == serial


@pytest.mark.slow
def test_train_on_the_cluster_is_bit_identical_to_serial(scheduler, tmp_path, capsys):
    from prsr.classifier import load_classifier

    argv = ["train", "--scenes", "3", "--seed", "2", "--min-boxes", "8", "--max-boxes", "9"]
    argv += ["--C", "1", "--gamma", "1", "--cv", "2", "--num-sets", "2", "--quiet"]
    serial = [*argv, "--data", str(tmp_path / "d1"), "--out", str(tmp_path / "m1.skops")]
    dask = [*argv, "--data", str(tmp_path / "d2"), "--out", str(tmp_path / "m2.skops")]
    assert main([*serial, "--workers", "1"]) == 0
    assert main([*dask, "--scheduler", scheduler]) == 0
    for a, b in zip(load_dataset(tmp_path / "d1"), load_dataset(tmp_path / "d2"), strict=True):
        assert _same_scene(a, b)
    m1, m2 = (load_classifier(tmp_path / f"m{k}.skops") for k in (1, 2))
    x = np.random.default_rng(0).normal(size=(50, m1.n_features_in_))
    np.testing.assert_array_equal(m1.predict_proba(x), m2.predict_proba(x))


def test_evaluation_scenes_on_the_cluster_are_bit_identical(scheduler, tmp_path):
    from prsr.evaluation import generate_scenes

    options = {"min_boxes": 4, "max_boxes": 5, "resolution": (24, 18)}
    seeds = [11, 12, 13]
    with distributed.Client(scheduler, set_as_default=False) as client:
        made = generate_scenes(
            seeds, options, executor=client.get_executor(pure=False), cache_dir=tmp_path
        )
    serial = generate_scenes(seeds, options, processes=1)
    assert all(_same_scene(a, b) for a, b in zip(made, serial, strict=True))
    # the cache is written here, by the caller, and read back on a rerun
    cached = generate_scenes(seeds, options, processes=1, cache_dir=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"scene-{s}.npz" for s in seeds]
    assert all(_same_scene(a, b) for a, b in zip(cached, serial, strict=True))


COMMANDS = {
    "simulate": ["simulate", "--scenes", "1", "--out", "{tmp}/ds", "--quiet"],
    "train": ["train", "--data", "{tmp}/ds", "--scenes", "1", "--quiet"],
    "evaluate": ["evaluate", "--out", "{tmp}/ev", "--small", "--quiet"],
    "unload": ["unload", "--containers", "1", "--quiet"],
}


def _argv(command: str, tmp_path, *extra) -> list[str]:
    return [a.format(tmp=tmp_path) for a in COMMANDS[command]] + list(extra)


def _one_error_line(capsys, command: str) -> str:
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in captured.err, captured.err
    assert err[0].startswith(f"prsr {command}: error: --scheduler ")
    return err[0]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_unreachable_scheduler_is_one_line_exit_2(command, closed_port, tmp_path, capsys):
    start = time.perf_counter()
    assert main(_argv(command, tmp_path, "--scheduler", closed_port)) == 2
    assert time.perf_counter() - start < 2  # refused at once, not after the 3 s timeout
    line = _one_error_line(capsys, command)
    assert f"--scheduler {closed_port}: no Dask scheduler answered: nothing listens" in line
    assert "Connection refused" in line
    assert "dask scheduler" in line
    assert not (tmp_path / "ds").exists() and not (tmp_path / "ev").exists()


@pytest.mark.parametrize(
    ("command", "local"),
    [
        ("simulate", ["--workers", "2"]),
        ("train", ["--workers", "2"]),
        ("evaluate", ["--processes", "2"]),
        ("unload", ["--jobs", "2"]),
    ],
)
def test_scheduler_with_a_local_process_count_is_refused(command, local, tmp_path, capsys):
    # refused before any connection is tried: the address is never reached
    start = time.perf_counter()
    argv = _argv(command, tmp_path, "--scheduler", "tcp://192.0.2.1:8786", *local)
    assert main(argv) == 2
    assert time.perf_counter() - start < 2
    line = _one_error_line(capsys, command)
    assert f"so {local[0]} {local[1]} has no meaning there; drop {local[0]}" in line


@pytest.mark.parametrize(
    ("address", "message"),
    [
        ("http://127.0.0.1:8786", "not an address of a Dask scheduler (unknown address scheme"),
        ("127.0.0.1:port", "not an address of a Dask scheduler"),
    ],
)
def test_malformed_address(address, message, tmp_path, capsys):
    assert main(_argv("simulate", tmp_path, "--scheduler", address)) == 2
    assert message in _one_error_line(capsys, "simulate")


@pytest.mark.parametrize("reply", [b"HTTP/1.1 400 Bad Request\r\n\r\n" * 4, b""])
def test_something_else_at_the_address(reply, tmp_path, capsys):
    """A server that is not a Dask scheduler: it answers bytes of its own, or nothing."""
    import threading

    server = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()

    def serve():
        server.settimeout(0.2)
        held = []
        while not stop.is_set():
            try:
                conn, _ = server.accept()
            except OSError:
                continue
            if reply:
                conn.sendall(reply)
            held.append(conn)  # kept open, silent after the reply
        for conn in held:
            conn.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        start = time.perf_counter()
        assert main(_argv("simulate", tmp_path, "--scheduler", address)) == 2
        assert time.perf_counter() - start < 10  # bounded by twice the 3 s timeout
    finally:
        stop.set()
        thread.join()
        server.close()
    line = _one_error_line(capsys, "simulate")
    assert "is not a Dask scheduler" in line or "no Dask scheduler answered" in line


def test_missing_distributed_names_the_extra(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    assert main(_argv("simulate", tmp_path, "--scheduler", "tcp://127.0.0.1:8786")) == 2
    line = _one_error_line(capsys, "simulate")
    assert "not installed" in line and "pip install 'prsr[dask]'" in line


def test_a_cluster_without_workers(tmp_path, capsys, monkeypatch):
    from prsr._commands import _cluster

    monkeypatch.setattr(_cluster, "WORKER_TIMEOUT", 1.0)
    with distributed.LocalCluster(
        n_workers=0, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0"
    ) as cluster:
        argv = _argv("simulate", tmp_path, "--scheduler", cluster.scheduler_address)
        assert main(argv) == 2
    line = _one_error_line(capsys, "simulate")
    assert "the cluster has no worker after 1 s; start one with `dask worker" in line


@pytest.mark.slow
def test_reproduction_on_the_cluster_is_bit_identical_to_serial(scheduler, tmp_path):
    """``prsr evaluate --scheduler``'s path: reproduce() with the cluster's executor."""
    from test_experiments_evaluation import TINY  # the reduced settings of the reproduction tests

    from prsr.evaluation import reproduce

    options = {"small": True, "settings": TINY, "classifier": "train", "quiet": True}
    serial = reproduce(tmp_path / "serial", processes=1, **options)
    with distributed.Client(scheduler, set_as_default=False) as client:
        dask = reproduce(tmp_path / "dask", executor=client.get_executor(pure=False), **options)
    # as text: NaN (empty bins) equals NaN there
    for part in ("simulated", "simulated_local", "real"):
        assert json.dumps(dask[part], sort_keys=True) == json.dumps(serial[part], sort_keys=True)
    cached = sorted(p.name for p in (tmp_path / "dask" / "cache").rglob("*.npz"))
    assert cached == sorted(p.name for p in (tmp_path / "serial" / "cache").rglob("*.npz"))
    assert len(cached) == 3 + 4 + 4
