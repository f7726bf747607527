"""Exact inference: our insertion enumeration against the paper's filter and Pyro.

Prints, for n = 3..8, the number of consistent worlds, the time of
``prsr.exact_posterior``, of the paper-faithful filter over all 2^(n(n-1))
assignments (n <= 5) and of Pyro's exact enumeration (TraceEnum_ELBO, n <= 5),
with ratios measured side by side in this run.  JIT compilation is excluded
(each function is warmed up on a small problem first).

Run:  .venv/bin/python benchmarks/bench_exact.py
"""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from prsr import count_consistent_worlds, exact_posterior
from prsr.pyro_model import pyro_exact_marginals
from prsr.reference import filtered_posterior_marginals


def best_of(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main():
    rng = np.random.default_rng(0)
    # warm-up (numba compilation, Pyro imports)
    exact_posterior(rng.uniform(0.05, 0.95, (4, 4)))
    filtered_posterior_marginals(rng.uniform(0.05, 0.95, (3, 3)))
    pyro_exact_marginals(rng.uniform(0.05, 0.95, (3, 3)))

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load {os.getloadavg()[0]:.2f}"
    )
    header = (
        f"{'n':>2} {'worlds':>11} {'prsr [s]':>10} {'filter [s]':>11} {'pyro [s]':>10} "
        f"{'filter/prsr':>12} {'pyro/prsr':>10} {'max|diff|':>10}"
    )
    print(header)
    for n in range(3, 9):
        P = rng.uniform(0.05, 0.95, (n, n))
        repeats = 5 if n <= 6 else (3 if n == 7 else 1)
        t_ours, post = best_of(lambda P=P: exact_posterior(P), repeats)
        t_filter = t_pyro = float("nan")
        diff = 0.0
        if n <= 5:
            t_filter, (ref, _) = best_of(lambda P=P: filtered_posterior_marginals(P), 1)
            diff = max(diff, float(np.abs(ref - post.marginals).max()))
            t_pyro, pm = best_of(lambda P=P: pyro_exact_marginals(P), 1)
            diff = max(diff, float(np.abs(pm - post.marginals).max()))
        print(
            f"{n:>2} {count_consistent_worlds(n):>11,} {t_ours:>10.4f} {t_filter:>11.4f} "
            f"{t_pyro:>10.4f} {t_filter / t_ours:>12.1f} {t_pyro / t_ours:>10.1f} "
            f"{diff:>10.1e}"
        )


if __name__ == "__main__":
    main()
