"""Speed of closed-loop unloading: seconds per step by stage, and a whole container.

Run: ``python benchmarks/bench_unload.py [--boxes 35] [--seed 0] [--oracle-steps K]``.

Pinned to one core (``os.sched_setaffinity``, numba and torch one thread each).
A 4-box container is unloaded first by every policy so that numba's compilation
and the imports are excluded; their cost is printed separately.  Then one
container of ``--boxes`` boxes is unloaded end to end, from the same state, by
each policy under perfect detection (the oracle for ``--oracle-steps`` steps
only, if given: it runs removal tests at every step).  Last, the
payoff policy's sampler decisions are re-run with the sampler's default number
of draws to measure how often the loop's cheaper setting picks the same box.
Targets (issue 8): a 35-box container unloaded end to end in under 2 minutes
on one core.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

import numpy as np


def _pin_one_core() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    import numba
    import torch

    numba.set_num_threads(1)
    torch.set_num_threads(1)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--boxes", type=int, default=35)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--oracle-steps", type=int, default=None)
    args = parser.parse_args(argv)
    _pin_one_core()

    from prsr.classifier import load_default_classifier, support_probabilities
    from prsr.decision import decide
    from prsr.exceptions import ConvergenceWarning
    from prsr.sim import derive_seed, generate_scene, scan
    from prsr.unload import POLICIES, SAMPLER_OPTIONS, STAGES, unload

    print(f"python {platform.python_version()}, one core; load average {os.getloadavg()}")
    t0 = time.perf_counter()
    warm = generate_scene(1, min_boxes=4, max_boxes=4)
    load_default_classifier()
    for policy in POLICIES:
        unload(warm, policy)
    # the sampler's kernels compile on their first large set
    decide(np.full((9, 9), 0.2), method="mcmc", random_state=0, **SAMPLER_OPTIONS)
    print(
        f"warm-up (imports, numba compilation, classifier load): {time.perf_counter() - t0:.1f} s"
    )

    t0 = time.perf_counter()
    scene = generate_scene(args.seed, min_boxes=args.boxes, max_boxes=args.boxes)
    print(
        f"container: seed {args.seed}, {scene.n} boxes, {len(scene.detectable)} visible at the "
        f"start; generated (with its ground truth) in {time.perf_counter() - t0:.1f} s"
    )
    header = f"{'policy':>12} {'steps':>5} {'total [s]':>9} " + " ".join(f"{s:>9}" for s in STAGES)
    print("\nSeconds per step by stage (perfect detection):")
    print(header)
    runs = {}
    for policy in POLICIES:
        limit = args.oracle_steps if policy == "oracle" else None
        t0 = time.perf_counter()
        r = unload(
            scene, policy, random_state=args.seed, max_steps=limit, record_frames=policy == "payoff"
        )
        total = time.perf_counter() - t0
        runs[policy] = r
        per = r.stage_seconds()
        print(
            f"{policy:>12} {len(r.steps):>5} {total:>9.1f} "
            + " ".join(f"{per[s]:>9.3f}" for s in STAGES)
            + ("" if limit is None else f"   (first {limit} steps)")
        )
    r = runs["payoff"]
    total = sum(sum(s.times.values()) for s in r.steps)
    n_det = [len(s.detected) for s in r.steps]
    sampled = [s for s in r.steps if s.info.get("method") == "mcmc"]
    print(
        f"\npayoff, end to end: {total:.1f} s for {len(r.steps)} steps (target < 120 s on one "
        f"core): {'met' if total < 120 else f'missed by {total - 120:.1f} s'}; detected boxes "
        f"per step {min(n_det)}-{max(n_det)}; {len(sampled)} sampler decisions "
        f"({sum(not s.info['converged'] for s in sampled)} not converged), "
        f"mean {np.mean([s.times['inference'] for s in sampled]):.2f} s each; damage "
        f"{r.metrics()['damage']} boxes"
    )
    for p in ("independent", "height", "random", "oracle"):
        print(f"{p:>12}: damage {runs[p].metrics()['damage']} boxes in {len(runs[p].steps)} steps")

    # The loop's sampler setting against the sampler's defaults, on the same P.
    agree, cheap_t, full_t, gaps = 0, [], [], []
    for s, frame in zip(r.steps, r.frames, strict=False):
        if s.info.get("method") != "mcmc":
            continue
        ids = list(frame)
        boxes = list(frame.values())
        points, _ = scan(boxes, random_state=derive_seed(args.seed, s.step, 0), **_scan_opts(scene))
        det = [boxes[ids.index(i)] for i in s.detected]
        P = support_probabilities(det, points)
        rs = derive_seed(args.seed, s.step, 2)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            t0 = time.perf_counter()
            cheap = decide(P, method="mcmc", random_state=rs, **SAMPLER_OPTIONS)
            cheap_t.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            full = decide(P, method="mcmc", random_state=rs)
            full_t.append(time.perf_counter() - t0)
        if s.detected[cheap.action] != s.chosen:
            raise RuntimeError(f"step {s.step}: the replayed decision differs from the loop's")
        agree += cheap.action == full.action
        # how much worse, under the better estimate, the cheap choice is
        gaps.append(full.expected_costs[cheap.action] - full.expected_costs[full.action])
    if cheap_t:
        print(
            f"\nsampler {SAMPLER_OPTIONS} vs its defaults on the {len(cheap_t)} sampled steps "
            f"(n = {min(len(s.detected) for s in sampled)}..{max(n_det)}): "
            f"same box {agree}/{len(cheap_t)}; "
            f"largest expected-cost gap {max(gaps):.4f}; mean time {np.mean(cheap_t):.2f} s vs "
            f"{np.mean(full_t):.2f} s ({np.mean(full_t) / np.mean(cheap_t):.1f}x)"
        )


def _scan_opts(scene) -> dict:
    opts = scene.options
    return {"container": opts.container, "sensor": opts.sensor}


if __name__ == "__main__":
    main()
