"""Convergence diagnostics for a whole-container decision: prsr's kernels against ArviZ.

A 40-box decision has 40 * 39 = 1560 edges; the sampler keeps 4 chains of 4000 draws
and needs split R-hat, bulk ESS and MCSE of every edge at the end of every adaptive
round.  This times, side by side in one run and on the same draws:

- ``prsr.inference.diagnostics.summarize_codes`` (what the sampler calls: the draws as
  int8 Rao-Blackwell codes, ranks from code counts),
- ``prsr.inference.diagnostics.summary`` (the same numbers from float draws),
- ArviZ's ``rhat(method="rank")``, ``ess(method="bulk")`` and ``mcse(method="mean")``
  on the float draws (the reference the tests compare with),

checks that the three agree, and prints the median of ``--repeats`` timings.

    .venv/bin/python benchmarks/bench_diagnostics.py [--edges 1560] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import time

import arviz as az
import numpy as np

from prsr.inference.diagnostics import summarize_codes, summary


def sticky_codes(rng, chains, draws, edges):
    """Codes 0/1/2 that change with a per-edge probability, like slowly and fast mixing edges."""
    codes = np.empty((chains, draws, edges), dtype=np.int8)
    codes[:, 0] = rng.integers(0, 3, size=(chains, edges))
    rate = np.linspace(0.01, 0.9, edges)
    for t in range(1, draws):
        move = rng.random((chains, edges)) < rate
        codes[:, t] = np.where(move, rng.integers(0, 3, size=(chains, edges)), codes[:, t - 1])
    return codes


def timed(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--chains", type=int, default=4)
    parser.add_argument("--draws", type=int, default=4000)
    parser.add_argument("--edges", type=int, default=1560)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    codes = sticky_codes(rng, args.chains, args.draws, args.edges)
    table = np.stack(
        [np.zeros(args.edges), rng.uniform(0.05, 0.95, args.edges), np.ones(args.edges)], axis=1
    )
    values = np.take_along_axis(
        np.broadcast_to(table, (*codes.shape, 3)), codes[..., None].astype(np.intp), -1
    )[..., 0]
    summarize_codes(codes[:, :8, :2], table[:2])  # compile outside the timings
    summary(values[:, :8, :2])
    print(f"load average {os.getloadavg()[0]:.2f}; {args.chains} chains x {args.draws} draws "
          f"x {args.edges} edges; median of {args.repeats}")  # fmt: skip
    t_codes, got = timed(lambda: summarize_codes(codes, table), args.repeats)
    t_float, flt = timed(lambda: summary(values), args.repeats)

    def arviz():
        ds = az.convert_to_dataset(values)
        return (
            az.rhat(ds, method="rank")["x"].values,
            az.ess(ds, method="bulk")["x"].values,
            az.mcse(ds, method="mean")["x"].values,
        )

    t_az, ref = timed(arviz, args.repeats)
    for k, name in enumerate(("rhat", "ess", "mcse")):
        dev = max(np.max(np.abs(got[:, k] / ref[k] - 1)), np.max(np.abs(flt[name] / ref[k] - 1)))
        print(f"  largest relative difference from ArviZ, {name}: {dev:.1e}")
    print(f"{'summarize_codes (sampler)':<28} {t_codes:8.3f} s")
    print(f"{'summary (float draws)':<28} {t_float:8.3f} s")
    print(f"{'ArviZ rhat + ess + mcse':<28} {t_az:8.3f} s   "
          f"{t_az / t_codes:.1f}x summarize_codes, {t_az / t_float:.1f}x summary")  # fmt: skip
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
