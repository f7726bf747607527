"""Running GIL-free numba kernels on a few Python threads (private).

A numba ``prange`` compiles a parallel version of its loop (several seconds in
a fresh process); kernels compiled with ``nogil=True`` run on ordinary threads
instead.  The number of threads follows numba's setting
(:func:`numba.get_num_threads`), so ``numba.set_num_threads`` still applies.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numba


def run_threads(fn, items) -> None:
    """Call ``fn(item)`` for every item, on up to numba's thread count of threads."""
    items = list(items)
    workers = min(len(items), numba.get_num_threads())
    if workers <= 1:
        for item in items:
            fn(item)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for _ in pool.map(fn, items):  # re-raises the first exception
            pass
