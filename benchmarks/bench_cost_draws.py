"""What the planner quantities cost the sampler: sampled_cost_summaries vs the whole run.

``prsr.sample_posterior`` now also computes P(best), P(cost 0) and the MCSE of the
expected costs and of the margin from its kept draws
(``prsr._cost_draws.sampled_cost_summaries``).  This times that step on the draws of
draws of a run's shape against the whole ``sample_posterior`` call (which includes
it), for whole-container sizes.

    .venv/bin/python benchmarks/bench_cost_draws.py
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from prsr import mcmc
from prsr._cost_draws import sampled_cost_summaries
from prsr._synthetic import stacked_scene_matrix


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10,20,40")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(f"{'n':>3} {'draws':>6} {'run [s]':>8} {'summaries [s]':>14} {'share':>6}")
    mcmc.sample_posterior(stacked_scene_matrix(5, 0)[0], random_state=0)  # compile
    for n in (int(v) for v in args.sizes.split(",")):
        P = stacked_scene_matrix(n, 0)[0]
        t = time.perf_counter()
        post = mcmc.sample_posterior(P, random_state=0)
        t_run = time.perf_counter() - t
        # draws of the same shape as the run's: its worlds, each edge coded as forced
        d = post.diagnostics
        worlds = mcmc.sample_worlds(P, num_samples=d["num_samples"], random_state=0)
        codes = (2 * worlds).astype(np.int8)
        succ = (worlds.astype(np.uint64) << np.arange(n, dtype=np.uint64)).sum(axis=3)
        t = time.perf_counter()
        sampled_cost_summaries(codes, succ.astype(np.uint64), np.full((n, n), 0.5))
        t_sum = time.perf_counter() - t
        draws = int(np.prod(codes.shape[:2]))
        print(f"{n:>3} {draws:>6} {t_run:>8.3f} {t_sum:>14.3f} {t_sum / t_run:>6.1%}")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
