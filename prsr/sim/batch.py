"""Many random scenes, one per seed: in parallel (a process pool or any executor) and
cached on disk."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor

from ..exceptions import InvalidInputError


def _scene_job(job):
    seed, options = job
    from ..sim import generate_scene

    return generate_scene(seed, **options)


def generate_scenes(
    seeds: Sequence[int],
    options: Mapping | None = None,
    *,
    processes: int | None = None,
    cache_dir=None,
    progress=None,
    executor=None,
) -> list:
    """Random scenes of the simulator, one per seed, in parallel and cached on disk.

    Parameters
    ----------
    seeds : sequence of int
        Seeds of :func:`prsr.sim.generate_scene`.
    options : mapping, optional
        Simulator options (layout, container, sensor, ...).
    processes : int, optional
        Worker processes (default: the number of cores; 1 runs in this process).
    cache_dir : path, optional
        Scenes are read from / written to ``cache_dir/scene-<seed>.npz`` (a
        rerun, or a run after an interruption, simulates only what is missing).
        Change the directory when you change ``options``.  The files are read and
        written by this process, so that remote workers need no access to them.
    progress : callable, optional
        Wraps the iterator over finished scenes (e.g. ``functools.partial(tqdm,
        total=len(seeds))``).
    executor : concurrent.futures.Executor, optional
        Makes the scenes instead of a process pool (e.g. a Dask cluster's
        ``client.get_executor()``); ``processes`` must then be None.

    Returns
    -------
    list of prsr.sim.SimulatedScene, in the order of ``seeds``
    """
    from ..scene.simulation_options import make_options
    from ..sim import SimulatedScene

    if executor is not None and processes is not None:
        raise InvalidInputError(
            f"give processes or executor, not both; got processes={processes} and an executor."
        )
    options = dict(options or {})
    paths = [None] * len(seeds)
    if cache_dir is not None:
        os.makedirs(cache_dir, exist_ok=True)
        paths = [os.path.join(os.fspath(cache_dir), f"scene-{int(s)}.npz") for s in seeds]
    labeller = make_options(options).ground_truth.labeller
    cached = {}
    for k, path in enumerate(paths):
        if path is not None and os.path.exists(path):
            scene = SimulatedScene.from_npz(path)
            # a cache labelled by another rule is made again, never mixed in silently
            if scene.labeller == labeller:
                cached[k] = scene
    todo = [k for k in range(len(paths)) if k not in cached]
    jobs = [(int(seeds[k]), options) for k in todo]

    def in_order(fresh):
        fresh = iter(fresh)
        missing = set(todo)
        for k, path in enumerate(paths):
            if k in missing:
                scene = next(fresh)
                if path is not None:
                    scene.to_npz(path)
            else:
                scene = cached.pop(k)
            yield scene

    def collect(fresh):
        results = in_order(fresh)
        return list(results if progress is None else progress(results))

    if executor is not None:
        return collect(executor.map(_scene_job, jobs))
    processes = (os.cpu_count() or 1) if processes is None else int(processes)
    if processes <= 1 or len(jobs) <= 1:
        return collect(map(_scene_job, jobs))
    with ProcessPoolExecutor(max_workers=processes) as pool:
        return collect(pool.map(_scene_job, jobs))
