"""Half of the sampler's kernels compiled in a second process on a cold cache (private).

A fresh process whose numba cache is empty spends most of its first decision compiling
the sampler's kernels, one after the other (numba compiles in one thread; about 7 s of
CPU on the 2-core machine, docs/benchmarks.md, part 10).  Where numba may use a second
core, :func:`compile_ahead` starts one more Python process that compiles the kernels
the first run reaches last (:data:`AHEAD`), with the argument types of that run, into
numba's on-disk cache; the sampler's own process, compiling the others meanwhile, then
loads them from the cache, or compiles them itself if it gets there first (numba
writes its cache files whole, by renaming).  Either way the machine code is the same,
and nothing waits for the second process.

It runs once per process, only for the first sampler run, only where the cache holds no
compiled ``advance_chain`` yet, and not in the workers of a process pool (their siblings
use the other cores); ``PRSR_COMPILE_AHEAD=0`` in the environment turns it off.
"""

from __future__ import annotations

import multiprocessing
import os
import subprocess
import sys
import threading

import numba
import numpy as np

from . import _mcmc_kernels as K

#: The kernels compiled ahead: those that ``advance_chain`` links last, so that the two
#: processes rarely compile the same one (measured, docs/benchmarks.md, part 10).
AHEAD = ("reinsert", "split_merge", "record_codes")

#: Turns it off where set to "0".
ENV = "PRSR_COMPILE_AHEAD"

_looked = False  # whether this process has looked whether to start one (once per process)
_child = None  # the process started, if one was

# The second process compiles for the prsr of the first (the package's parent folder
# first on its path) and for nothing else: it stops if another prsr comes first.
_CHILD = (
    "import os, sys; sys.path.insert(0, sys.argv[1]); import prsr\n"
    "if os.path.dirname(os.path.dirname(os.path.abspath(prsr.__file__))) == sys.argv[1]:\n"
    "    from prsr.inference._compile_ahead import compile_kernels\n"
    "    compile_kernels(lookahead=sys.argv[2] == '1')"
)


def argument_types(name: str, lookahead: bool) -> tuple:
    """numba's types of the arguments ``advance_chain`` passes to kernel ``name``
    (the look-ahead's scratch an array, else None: two specialisations)."""
    n = 3
    masks, state = np.zeros(n, dtype=np.uint64), np.ones(4, dtype=np.uint64)
    P, ints = np.zeros((n, n)), np.zeros(n, dtype=np.int64)
    counts = np.zeros(K.NUM_COUNTERS, dtype=np.int64)
    fac = K.lookahead_scratch(K.MOVE_LOOKAHEAD if lookahead else 0, n)
    full, pick = np.uint64(0), np.ones(n)
    reinsert = (masks, masks, P, P, n, full, state, counts, ints, ints, K._CLASS, fac, pick)
    args = {
        "record_codes": (masks, masks, n, np.zeros((n, n), dtype=np.int8)),
        "reinsert": (*reinsert, masks, K._AMONG_ALL),  # near (a mask per object), local
        "split_merge": (masks, masks, P, n, full, state, counts),
    }[name]
    return tuple(numba.typeof(a) for a in args)


def compile_kernels(names=AHEAD, lookahead: bool = False) -> None:
    """Compile the kernels ``names`` for the sampler's argument types (into the cache)."""
    for name in names:
        getattr(K, name).compile(argument_types(name, lookahead))


def _cache_is_cold() -> bool:
    """Whether numba's on-disk cache holds no compiled ``advance_chain`` (False where
    the cache cannot be read: caching off, or numba's internals moved)."""
    try:
        index = K.advance_chain._cache._cache_file._index_path
    except AttributeError:
        return False
    return not os.path.exists(index)


def compile_ahead(move_set: int):
    """Start the second process for a sampler run with ``move_set``, if it helps here
    (see the module's docstring); returns it, or None where none was started."""
    global _looked, _child
    if _looked:  # every sampler run after the first: nothing more to look at
        return None
    # no interpreter to start: an embedded Python, or a frozen application (its
    # executable is the application itself)
    alone = not sys.executable or getattr(sys, "frozen", False)
    off = os.environ.get(ENV, "1") == "0" or alone
    # a worker of a process pool: its siblings already keep the other cores busy
    worker = multiprocessing.parent_process() is not None
    if off or worker or numba.get_num_threads() < 2:
        return None
    _looked = True
    if K.advance_chain.signatures or not _cache_is_cold():
        return None
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    lookahead = "1" if move_set & K.MOVE_LOOKAHEAD else "0"
    try:
        child = subprocess.Popen(
            [sys.executable, "-c", _CHILD, root, lookahead],
            env={**os.environ, ENV: "0"},
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    except OSError:  # no second process: the sampler compiles everything itself
        return None
    _child = child
    threading.Thread(target=child.wait, daemon=True).start()  # reaped when it ends
    return child


def wait() -> None:
    """Wait for this process's second process, if one was started (the warm-up at
    install does, so that the cache is whole when it returns)."""
    if _child is not None:
        _child.wait()
