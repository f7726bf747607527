"""Data sets of simulated scenes: generation (parallel, resumable), loading, incomplete sets.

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
import itertools
import json
import math
import multiprocessing
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from .._validation import check_positive_int, check_random_state
from ..exceptions import InvalidInputError, PrsrError, SimulationError
from ._options import GroundTruthOptions, make_options, with_labeller
from .scene import (
    SCENE_FORMAT,
    SCENE_FORMAT_VERSION,
    SimulatedScene,
    _write_bytes,
    derive_seed,
    generate_scene,
    versions,
)

DATASET_FORMAT = "prsr.sim.dataset"
DATASET_FORMAT_VERSION = 1
MANIFEST_NAME = "manifest.json"


def scene_file_name(index: int) -> str:
    """File name of scene ``index`` in a data set directory.

    >>> scene_file_name(7)
    'scene_00007.npz'
    """
    return f"scene_{index:05d}.npz"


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
    scene = generate_scene(seed, **params)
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


def generate_dataset(
    out_dir,
    num_scenes: int,
    seed: int,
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
    seed : int
        Seed of the data set; scene k has seed ``derive_seed(seed, k)``.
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
    seed = check_positive_int(seed, "seed", minimum=0)
    if not isinstance(progress, bool):
        raise InvalidInputError(f"progress must be True or False; got {progress!r}.")
    if executor is not None and not isinstance(executor, concurrent.futures.Executor):
        raise InvalidInputError(
            f"executor must be a concurrent.futures.Executor (or None for a process pool); "
            f"got {type(executor).__name__}."
        )
    params = make_options(options, where="generate_dataset").to_dict()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    manifest_path = out / MANIFEST_NAME
    if manifest_path.exists():
        old = _read_manifest(out)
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
                    _write_bytes(out / scene_file_name(k), data)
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


def _read_manifest(directory: Path) -> dict:
    path = directory / MANIFEST_NAME
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise InvalidInputError(
            f"{directory} is not a prsr data set: no {MANIFEST_NAME} (make one with "
            "prsr.sim.generate_dataset or `prsr simulate`)."
        ) from None
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(manifest, dict) or manifest.get("format") != DATASET_FORMAT:
        raise InvalidInputError(f"{path} is not a prsr data set manifest.")
    if manifest.get("format_version", 0) > DATASET_FORMAT_VERSION:
        raise InvalidInputError(
            f"{path} has data set format version {manifest['format_version']}; this prsr "
            f"reads up to {DATASET_FORMAT_VERSION}. Upgrade prsr."
        )
    manifest["params"] = with_labeller(manifest.get("params", {}))
    manifest["labeller"] = manifest["params"]["ground_truth"]["labeller"]
    return manifest


class SimulatedDataset(Sequence):
    """The scenes of a data set directory, loaded on access.

    Attributes
    ----------
    directory : Path
    manifest : dict
        The parsed ``manifest.json``.
    """

    def __init__(self, directory, manifest: dict):
        self.directory = Path(directory)
        self.manifest = manifest
        self._entries = list(manifest["scenes"])

    @property
    def seed(self) -> int:
        return int(self.manifest["seed"])

    @property
    def params(self) -> dict:
        return self.manifest["params"]

    @property
    def labeller(self) -> str:
        """The rule that labelled the scenes' support relations."""
        return str(self.manifest["labeller"])

    @property
    def complete(self) -> bool:
        return bool(self.manifest["complete"])

    def __len__(self) -> int:
        return len(self._entries)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        entry = self._entries[k]
        return SimulatedScene.from_npz(self.directory / entry["file"])

    def __repr__(self) -> str:
        return (
            f"SimulatedDataset({str(self.directory)!r}, {len(self)} of "
            f"{self.manifest['num_scenes']} scenes, seed={self.seed})"
        )


def load_dataset(directory, *, accept_labeller: str | None = None) -> SimulatedDataset:
    """Open a data set written by :func:`generate_dataset`.

    Parameters
    ----------
    directory : path
    accept_labeller : str, optional
        Labels made by another rule than the default ``labeller`` of
        :class:`GroundTruthOptions` are refused unless this names that rule: mixing
        rules is an explicit choice.

    Returns
    -------
    SimulatedDataset

    Raises
    ------
    InvalidInputError
        The directory has no valid manifest, or its labels were made by another rule
        than the default and ``accept_labeller``.
    """
    directory = Path(directory)
    manifest = _read_manifest(directory)
    default = GroundTruthOptions().labeller
    if accept_labeller is not None:
        GroundTruthOptions(labeller=accept_labeller)  # an unknown name is refused
    if manifest["labeller"] not in (default, accept_labeller):
        raise InvalidInputError(
            f"{directory} was labelled with labeller={manifest['labeller']!r}, but this prsr "
            f"labels with labeller={default!r}; pass accept_labeller="
            f"{manifest['labeller']!r} (command line: --accept-labeller "
            f"{manifest['labeller']}) to use it, or simulate it again."
        )
    return SimulatedDataset(directory, manifest)


def incomplete_sets(
    scene: SimulatedScene, size: int = 5, num_sets: int = 1, random_state=None
) -> list[np.ndarray]:
    """Draw incomplete sets of detectable boxes (the paper's ISets D, strict subsets of C).

    Parameters
    ----------
    scene : SimulatedScene
    size : int, default 5
        Boxes per set; must be smaller than the number of detectable boxes.
    num_sets : int, default 1
        Number of distinct sets.
    random_state : int, numpy Generator or None

    Returns
    -------
    list of ndarray of int
        Sorted box indices (into ``scene.boxes``), distinct sets.

    References
    ----------
    Mojtahedzadeh et al., ICRA 2014, Section V: "5 carton boxes, which have been
    detected by the simulated 3D range sensor are selected at random to create ISets".
    """
    size = check_positive_int(size, "size", minimum=1)
    num_sets = check_positive_int(num_sets, "num_sets", minimum=1)
    rng = check_random_state(random_state)
    c = scene.detectable
    if size >= len(c):
        raise InvalidInputError(
            f"size must be smaller than the {len(c)} detectable boxes of the scene (an "
            f"incomplete set is a strict subset); got size={size}."
        )
    total = math.comb(len(c), size)
    if num_sets > total:
        raise InvalidInputError(
            f"num_sets={num_sets} exceeds the {total} distinct sets of {size} among "
            f"{len(c)} detectable boxes."
        )
    if total <= 100_000:
        combos = list(itertools.combinations(c.tolist(), size))
        picks = rng.choice(total, size=num_sets, replace=False)
        return [np.array(combos[int(p)], dtype=np.int64) for p in picks]
    seen: set[tuple] = set()
    out = []
    while len(out) < num_sets:
        s = tuple(sorted(rng.choice(c, size=size, replace=False).tolist()))
        if s not in seen:
            seen.add(s)
            out.append(np.array(s, dtype=np.int64))
    return out


def labelled_pairs(scene: SimulatedScene, subset) -> np.ndarray:
    """Ordered pairs (i, j, label) of a set of boxes, label = ``scene.support[i, j]``.

    Parameters
    ----------
    scene : SimulatedScene
    subset : sequence of int
        Distinct box indices (e.g. one of :func:`incomplete_sets`).

    Returns
    -------
    ndarray of int, shape (k (k - 1), 3)
        Rows (i, j, 1 if i supports j else 0) over ordered pairs i != j of ``subset``,
        in the order of ``subset``.
    """
    idx = np.asarray(subset)
    if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
        raise InvalidInputError(f"subset must be a 1-d sequence of box indices; got {subset!r}.")
    if len(np.unique(idx)) != len(idx):
        raise InvalidInputError(f"subset must hold distinct box indices; got {idx.tolist()}.")
    if len(idx) and (idx.min() < 0 or idx.max() >= scene.n):
        raise InvalidInputError(
            f"subset indices must be in [0, {scene.n - 1}] for a scene of {scene.n} boxes; "
            f"got {idx.tolist()}."
        )
    rows = [(i, j, int(scene.support[i, j])) for i in idx for j in idx if i != j]
    return np.array(rows, dtype=np.int64).reshape(-1, 3)


def dataset_pairs(
    dataset: Sequence[SimulatedScene], size: int = 5, sets_per_scene: int = 1, random_state=None
) -> np.ndarray:
    """Labelled ordered pairs of incomplete sets over a whole data set.

    Returns an int array of shape (m, 5): rows (scene, set, i, j, label), scenes in
    data set order, ``sets_per_scene`` sets of ``size`` detectable boxes per scene.
    Scenes with too few detectable boxes are skipped.

    References
    ----------
    Mojtahedzadeh et al., ICRA 2014, Section V-A (training data of the classifier).
    """
    rng = check_random_state(random_state)
    rows = []
    for s_idx, scene in enumerate(dataset):
        if len(scene.detectable) <= size:
            continue
        for k, d in enumerate(incomplete_sets(scene, size, sets_per_scene, rng)):
            pairs = labelled_pairs(scene, d)
            rows.append(
                np.column_stack([np.full(len(pairs), s_idx), np.full(len(pairs), k), pairs])
            )
    return np.concatenate(rows).astype(np.int64) if rows else np.zeros((0, 5), np.int64)


def nontransitive_fraction(support) -> float:
    """Fraction of support chains i -> j -> k whose shortcut i -> k is missing.

    Over ordered triples of distinct boxes with ``support[i, j]`` and
    ``support[j, k]``, the fraction where ``support[i, k]`` is False.  The paper's
    world model makes support transitive; removal-test ground truth need not be
    (removing i can let j settle a little without freeing k).  NaN without chains.

    >>> S = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 0]], dtype=bool)
    >>> nontransitive_fraction(S)
    1.0
    """
    s = np.asarray(support, dtype=bool).copy()
    if s.ndim != 2 or s.shape[0] != s.shape[1]:
        raise InvalidInputError(f"support must be a square (n, n) array; got shape {s.shape}.")
    np.fill_diagonal(s, False)
    chains = s.astype(np.int64) @ s.astype(np.int64)  # chains[i, k] = #j with i->j->k
    np.fill_diagonal(chains, 0)
    total = int(chains.sum())
    if total == 0:
        return float("nan")
    return float(chains[~s].sum()) / total
