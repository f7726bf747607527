"""Where the seconds of one sampler run go: sweeps, diagnostics, cost draws, the rest.

Run: ``python benchmarks/profile_sampler.py [hard] [n64] [rec]``

Times, inside one warm process, the stages of :func:`prsr.sample_posterior` by wrapping
the functions :mod:`prsr.inference.mcmc` calls: the chains (``run_threads``: warm-up and
every round's sweeps, 4 chains on numba's threads), the R-hat-only and the full
diagnostics of the rounds (``_stats``), the settle test, the cost summaries, the
Rao-Blackwellised marginals, the mode check and the starts.  ``hard``: the hard 40-box
P of issue 14 (matrix 0, seeds 0 and 3); ``n64``: n = 64 at all-0.5; ``rec``: one
decision of the recommended maker (its defaults, physics check included) on the 26
detected boxes of ``benchmarks/bench_recommended.py``'s scene, the rest of the decision
(unseen load, removal check) as "other".  A profile, not a benchmark of record: the
speed of a change is measured side by side by ``bench_mcmc.py`` and ``bench_decision.py``.
"""

from __future__ import annotations

import collections
import os
import sys
import time
import warnings

import numpy as np

import prsr.inference.mcmc as M
from prsr._synthetic import hard_container_matrix, stacked_scene_matrix
from prsr.decision import decide
from prsr.exceptions import ConvergenceWarning

SPENT = collections.defaultdict(float)
CALLS = collections.Counter()
STAGES = ("run_threads", "is_settled", "_mode_check", "sampled_cost_summaries",
          "_rb_marginals", "initial_worlds")  # fmt: skip


def _wrap(name):
    inner = getattr(M, name)

    def timed(*args, **kwargs):
        label = name
        if name == "_stats":
            label = "_stats rhat-only" if kwargs.get("rhat_only") else "_stats full"
        t0 = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            SPENT[label] += time.perf_counter() - t0
            CALLS[label] += 1

    setattr(M, name, timed)


def _report(label, fn):
    SPENT.clear()
    CALLS.clear()
    t0 = time.perf_counter()
    out = fn()
    total = time.perf_counter() - t0
    print(f"{label}: {total:.3f} s, load {os.getloadavg()[0]:.2f}")
    for k, v in sorted(SPENT.items(), key=lambda kv: -kv[1]):
        print(f"  {k:>24} {v:7.3f} s  {100 * v / total:5.1f} %  ({CALLS[k]} calls)")
    print(f"  {'other':>24} {total - sum(SPENT.values()):7.3f} s")
    return out


def _run_line(g):
    return (f"  rounds {g['rounds']}, sweeps per chain {g['num_sweeps']}, thin {g['thin']}, "
            f"max R-hat {g['max_rhat']:.4f}, max MCSE {g['max_mcse']:.4f}")  # fmt: skip


def main(which) -> None:
    warnings.simplefilter("ignore", ConvergenceWarning)
    for name in (*STAGES, "_stats"):
        _wrap(name)
    decide(stacked_scene_matrix(40, 0)[0], method="mcmc", random_state=0)  # compile
    if "hard" in which:
        P = hard_container_matrix(40, 120, random_state=0)
        for seed in (0, 3):
            post = _report(
                f"hard 40-box P, matrix 0, seed {seed}",
                lambda: M.sample_posterior(P, random_state=seed),
            )
            print(_run_line(post.diagnostics))
    if "n64" in which:
        post = _report(
            "n = 64 at all-0.5", lambda: M.sample_posterior(np.full((64, 64), 0.5), random_state=0)
        )
        print(_run_line(post.diagnostics))
    if "rec" in which:
        from prsr.policies import recommended
        from prsr.sim import generate_scene

        scene = generate_scene(0, min_boxes=35, max_boxes=35)
        boxes = [scene.boxes[i] for i in scene.detectable]
        maker = recommended()
        P = maker.probabilities(boxes, scene.points)
        maker.decide(P, boxes, points=scene.points, random_state=0)  # this size compiled
        for seed in (0, 1):
            d = _report(
                f"recommended maker, {len(boxes)} boxes, seed {seed}",
                lambda: maker.decide(
                    P,
                    boxes,
                    points=scene.points,
                    random_state=seed,
                ),
            )
            print(_run_line(d.posterior.diagnostics) + f", box {d.action}")


if __name__ == "__main__":
    main(sys.argv[1:] or ["hard", "n64", "rec"])
