"""Cost of the decision quantities in the exact kernel: P(best) and P(cost 0).

Times ``prsr._exact_kernels.final_pass`` (marginals + P(best) + P(cost 0)) against the
kernel before they were added (marginals only; the previous revision of the file,
given as ``--old FILE``), alternating the two on the same partial worlds.  Best of
``--repeat`` runs; compilation excluded.

    git show 2d0021f:prsr/_exact_kernels.py > /tmp/old_exact_kernels.py
    .venv/bin/python benchmarks/bench_exact_costs.py --old /tmp/old_exact_kernels.py
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from pathlib import Path

import numpy as np

from prsr import _exact_kernels as K
from prsr.exact import _scaled_factors
from prsr.worlds import _LOWBIT, enumerate_states, factor_tables


def _load(path):
    # a real import (not a module built from a spec), so numba can cache its kernels
    path = Path(path).resolve()
    sys.path.insert(0, str(path.parent))
    return importlib.import_module(path.stem)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="the kernel file before the change")
    parser.add_argument("--sizes", default="6,7,8")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    old = _load(args.old)
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(f"{'n':>2} {'marginals only [s]':>19} {'with P(best), P(0) [s]':>23} {'ratio':>6}")
    rng = np.random.default_rng(0)
    for n in (int(v) for v in args.sizes.split(",")):
        P = rng.uniform(0.05, 0.95, (n, n))
        on, off, _ = _scaled_factors(P)
        tin, tout = factor_tables(on, off)
        states, weights = enumerate_states(n - 2, tin, tout)
        best = {"old": np.inf, "new": np.inf}
        for _ in range(args.repeat + 1):  # the first round compiles
            for name, kernel in (("old", old.final_pass), ("new", K.final_pass)):
                t = time.perf_counter()
                out = kernel(states, weights, n, tin, tout, _LOWBIT)
                best[name] = min(best[name], time.perf_counter() - t)
        assert len(out) == 4
        print(f"{n:>2} {best['old']:>19.4f} {best['new']:>23.4f} {best['new'] / best['old']:>6.2f}")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
