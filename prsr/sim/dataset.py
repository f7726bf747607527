"""Data sets of simulated scenes: generation (parallel, resumable).

:mod:`prsr.scene.dataset` reads them (no pybullet needed for that).

Layout on disk (documented in ``docs/simulation.md``)::

    out_dir/
        manifest.json        format, parameters, seeds, versions, one entry per scene
        scene_00000.npz      one SimulatedScene per file (SimulatedScene.to_npz)
        scene_00001.npz
        ...

Scene ``k`` of a data set with seed ``s`` is ``generate_scene(derive_seed(s, k), ...)``,
so a data set is reproducible scene by scene whatever executor made it and in
whatever order its scenes finished.
"""

from __future__ import annotations

import concurrent.futures
import json
import multiprocessing
import os
import time
from pathlib import Path

from tqdm.auto import tqdm

from .._files import check_output_folder
from .._validation import check_flag, check_positive_int, recorded_seed, seed_alias
from ..exceptions import InvalidInputError, PrsrError, SimulationError
from ..scene.dataset import (
    DATASET_FORMAT,
    DATASET_FORMAT_VERSION,
    MANIFEST_NAME,
    SimulatedDataset,
    load_dataset,
    read_manifest,
    scene_file_name,
)
from ..scene.simulated import (
    SCENE_FORMAT,
    SCENE_FORMAT_VERSION,
    SimulatedScene,
    derive_seed,
    write_bytes,
)
from ..scene.simulation_options import make_options
from .scene import generate_scene, versions


def _summary(index: int, scene: SimulatedScene, seconds: float | None) -> dict:
    return {
        "index": index,
        "file": scene_file_name(index),
        "seed": scene.seed,
        "num_boxes": scene.n,
        "num_detectable": len(scene.detectable),
        "num_points": len(scene.points),
        "num_supports": int(scene.support.sum()),
        "attempt": scene.diagnostics.get("attempt"),
        "seconds": seconds,
    }


def _generate_one(index: int, seed: int, params: dict) -> tuple[dict, bytes]:
    """Make one scene: its summary and its file's bytes (runs in a worker; module level
    so it pickles).  The caller writes the file, so that workers on other machines
    need no access to the caller's file system."""
    start = time.perf_counter()
    scene = generate_scene(random_state=seed, **params)
    return _summary(index, scene, time.perf_counter() - start), scene._npz_bytes()


def _existing(path: Path, seed: int, params: dict) -> dict | None:
    """Summary of a scene file already written with this seed and these parameters."""
    if not path.exists():
        return None
    try:
        scene = SimulatedScene.from_npz(path)
    except (InvalidInputError, KeyError, ValueError):
        return None
    if scene.seed != seed or scene.params != params:
        return None
    index = int(path.stem.split("_")[1])
    return _summary(index, scene, None)


def _write_manifest(out: Path, manifest: dict) -> None:
    tmp = out / (MANIFEST_NAME + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=1, sort_keys=True))
    os.replace(tmp, out / MANIFEST_NAME)


def default_executor(max_workers: int | None = None) -> concurrent.futures.Executor:
    """A process pool over the cores, started with ``spawn`` (safe with threaded parents)."""
    return concurrent.futures.ProcessPoolExecutor(
        max_workers=max_workers or os.cpu_count() or 1,
        mp_context=multiprocessing.get_context("spawn"),
    )


@seed_alias
def generate_dataset(
    out_dir,
    num_scenes: int,
    random_state,
    *,
    executor: concurrent.futures.Executor | None = None,
    progress: bool = True,
    **options,
) -> SimulatedDataset:
    """Generate ``num_scenes`` random scenes into ``out_dir``, in parallel and resumably.

    Scenes already in ``out_dir`` with the same seed and parameters are kept; the
    others are generated through ``executor`` and written one file each, with a
    ``manifest.json`` recording the parameters, seeds and versions.  An
    interrupted run is resumed by calling again with the same arguments.

    Parameters
    ----------
    out_dir : path
        Directory (created if needed).
    num_scenes : int
        Number of scenes (the paper's protocol: 200).
    random_state : int or numpy.random.Generator
        Seed of the data set, recorded in the manifest: an int, or a Generator
        from which one int is drawn (``integers(2**63)``); scene k has seed
        ``derive_seed(seed, k)``.  ``seed=`` is a deprecated alias.
    executor : concurrent.futures.Executor, optional
        Where scenes are made: any Executor, e.g. a Dask ``client.get_executor()``
        (the workers send each scene back; this process writes the files).
        Default: a process pool over the cores (shut down afterwards; a given
        executor is left running).
    progress : bool, default True
        Show a tqdm progress bar.
    **options
        Options of :func:`generate_scene`.

    Returns
    -------
    SimulatedDataset

    Raises
    ------
    InvalidInputError
        ``out_dir`` holds a data set made with another seed or other parameters.
    SimulationError
        Some scenes could not be made (the others are written; the message lists them).

    References
    ----------
    Mojtahedzadeh et al., ICRA 2014, Section V-A: 200 simulated configurations of 30
    to 40 carton boxes.
    """
    num_scenes = check_positive_int(num_scenes, "num_scenes", minimum=1)
    seed = recorded_seed(random_state)
    progress = check_flag(progress, "progress")
    if executor is not None and not isinstance(executor, concurrent.futures.Executor):
        raise InvalidInputError(
            f"executor must be a concurrent.futures.Executor (or None for a process pool); "
            f"got {type(executor).__name__}."
        )
    params = make_options(options, where="generate_dataset").to_dict()
    out = check_output_folder(out_dir, option="out_dir")
    manifest_path = out / MANIFEST_NAME
    if manifest_path.exists():
        old = read_manifest(out)
        if old["labeller"] != params["ground_truth"]["labeller"]:
            raise InvalidInputError(
                f"{out} holds a data set labelled with labeller={old['labeller']!r}; this run "
                f"labels with labeller={params['ground_truth']['labeller']!r}. Resume it with "
                f"labeller={old['labeller']!r}, or use another directory."
            )
        if old["seed"] != seed or old["params"] != params:
            raise InvalidInputError(
                f"{out} holds a data set made with seed={old['seed']} and other parameters; "
                "resume it with the same seed and options, or use another directory."
            )
    seeds = [derive_seed(seed, k) for k in range(num_scenes)]
    done: dict[int, dict] = {}
    for k in range(num_scenes):
        summary = _existing(out / scene_file_name(k), seeds[k], params)
        if summary is not None:
            done[k] = summary
    manifest = {
        "format": DATASET_FORMAT,
        "format_version": DATASET_FORMAT_VERSION,
        "scene_format": SCENE_FORMAT,
        "scene_format_version": SCENE_FORMAT_VERSION,
        "seed": seed,
        "num_scenes": num_scenes,
        "params": params,
        "labeller": params["ground_truth"]["labeller"],
        "versions": versions(),
        "scenes": [],
        "complete": False,
    }

    def save(complete: bool) -> None:
        manifest["scenes"] = [done[k] for k in sorted(done)]
        manifest["complete"] = complete
        _write_manifest(out, manifest)

    save(len(done) == num_scenes)
    todo = [k for k in range(num_scenes) if k not in done]
    failures: dict[int, str] = {}
    if todo:
        own = executor is None
        pool = default_executor(min(len(todo), os.cpu_count() or 1)) if own else executor
        bar = tqdm(
            total=num_scenes,
            initial=len(done),
            disable=not progress,
            unit="scene",
            desc="simulating",
        )
        try:
            futures = {pool.submit(_generate_one, k, seeds[k], params): k for k in todo}
            for fut in concurrent.futures.as_completed(futures):
                k = futures[fut]
                try:
                    summary, data = fut.result()
                except PrsrError as exc:
                    failures[k] = str(exc)
                else:
                    write_bytes(out / scene_file_name(k), data)
                    done[k] = summary
                bar.update(1)
                if len(done) % 10 == 0:
                    save(False)
        finally:
            bar.close()
            save(len(done) == num_scenes)
            if own:
                pool.shutdown(wait=True, cancel_futures=True)
    if failures:
        listed = "; ".join(f"scene {k}: {msg}" for k, msg in sorted(failures.items())[:3])
        raise SimulationError(
            f"{len(failures)} of {num_scenes} scenes could not be made (the others are in "
            f"{out}): {listed}"
        )
    return load_dataset(out, accept_labeller=params["ground_truth"]["labeller"])
