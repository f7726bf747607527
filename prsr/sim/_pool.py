"""Worker processes for independent simulation runs (private).

pybullet holds the GIL while it steps, so runs that do not depend on each other
(the candidate removals of :class:`prsr.sim.detected.DetectedRemovalCheck`) go to
other processes to use more than one core (:func:`run_spread`), and a run whose result
is needed later can begin in a worker while this process works on (:class:`Ahead`: the
check's control run while the decision maker samples).  The pool is made on first use
and kept for the process's later calls (started by ``fork`` where there is one: a child
inherits the imported simulator and is ready in milliseconds).  Every run is
deterministic and builds its own empty world (:mod:`prsr.sim._world`), so where it
runs does not change its bits.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

_POOLS: dict = {}  # size -> executor of this process; a forked child forgets its parent's
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_POOLS.clear)


def usable_cores() -> int:
    """Cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)  # pragma: no cover - macOS, Windows


def _executor(size: int) -> ProcessPoolExecutor:
    if size not in _POOLS:
        methods = multiprocessing.get_all_start_methods()
        context = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
        _POOLS[size] = ProcessPoolExecutor(max_workers=size, mp_context=context)
    return _POOLS[size]


class Ahead:
    """``fn(item)`` begun in a worker process; :meth:`result` waits for it, or computes it
    here where no worker took it (no pool of that size, or a broken one)."""

    def __init__(self, fn, item, workers: int):
        self._fn, self._item, self._future, self._size = fn, item, None, workers - 1
        if workers > 1:
            try:
                self._future = _executor(self._size).submit(fn, item)
            except (BrokenProcessPool, RuntimeError):  # broken, or shut down at exit
                _POOLS.pop(self._size, None)

    def result(self):
        if self._future is not None:
            try:
                return self._future.result()
            except BrokenProcessPool:
                _POOLS.pop(self._size, None)
        return self._fn(self._item)


def run_spread(fn, items: list, workers: int) -> list:
    """``[fn(item) for item in items]``, with ``workers - 1`` worker processes beside
    this one: the workers take every item but each ``workers``-th (from the first),
    which runs here meanwhile.  ``fn`` must be a module-level function of picklable
    arguments.  A pool that broke (a worker killed) is dropped and its items run here.
    """
    if workers <= 1 or len(items) <= 1:
        return [fn(item) for item in items]
    pool = _executor(workers - 1)
    remote: dict[int, Future] = {}
    try:
        for k, item in enumerate(items):
            if k % workers:
                remote[k] = pool.submit(fn, item)
    except (BrokenProcessPool, RuntimeError):  # broken, or shut down at exit
        _POOLS.pop(workers - 1, None)
        remote = {}
    out = [fn(item) if k not in remote else None for k, item in enumerate(items)]
    for k, future in remote.items():
        try:
            out[k] = future.result()
        except BrokenProcessPool:
            _POOLS.pop(workers - 1, None)
            out[k] = fn(items[k])
    return out
