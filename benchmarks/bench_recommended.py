"""Speed of the recommended decision maker: a whole container on one core, one decision.

Run: ``python benchmarks/bench_recommended.py [--boxes 35] [--seed 0] [--repeat 5]
[--options JSON]`` (``--options '{"phantoms": true}'``: options of the recommended maker,
for its rows only).

1. **One decision, two cores** (no pinning): the first scan of a ``--boxes``-box
   container (:func:`prsr.sim.generate_scene`), every visible box detected (the
   largest sets the maker meets in the loop), decided ``--repeat`` times from the
   boxes and the cloud (features, classifier, hard factors, sampler, unseen load),
   beside the maker without the physics check (``recommended(physics=False)``) and
   the paper's payoff maker on the same input; the removal check's own time (its
   calls, timed inside the decision) is reported separately.  The check runs its
   candidates' removals on ``default_workers()`` processes, as
   ``prsr.policies.recommended()`` does.  Target (issue 16): < 0.5 s.
2. **A whole container, one core** (``os.sched_setaffinity``, numba and torch one
   thread): the same container unloaded end to end by ``prsr.unload.unload`` with
   the recommended policy (with the physics check, and ``recommended-nophysics``
   beside it) under perfect and incomplete (rate 0.5) detection; the check's share
   is its summed time over the steps.
   Target (issue 16): < 2 minutes.

Imports, numba compilation and the classifier's loading are done first (a 4-box
container) and timed separately.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings

import numpy as np


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--boxes", type=int, default=35)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--options", default="{}", help="JSON options of the recommended maker")
    args = parser.parse_args(argv)
    options = json.loads(args.options)

    from prsr.exceptions import ConvergenceWarning
    from prsr.policies import PayoffDecisionMaker, recommended
    from prsr.sim import generate_scene
    from prsr.sim.detected import DetectedRemovalCheck, default_workers
    from prsr.unload import unload

    warnings.simplefilter("ignore", ConvergenceWarning)
    print(
        f"python {platform.python_version()}, {os.cpu_count()} cores, load average "
        f"{tuple(round(x, 1) for x in os.getloadavg())}"
    )
    t0 = time.perf_counter()
    unload(generate_scene(1, min_boxes=4, max_boxes=4), "recommended")
    print(f"warm-up (imports, numba, classifier): {time.perf_counter() - t0:.1f} s")
    if options:
        print(f"recommended maker options: {json.dumps(options)}")
    scene = generate_scene(args.seed, min_boxes=args.boxes, max_boxes=args.boxes)
    boxes = [scene.boxes[i] for i in scene.detectable]
    check_times = []

    def timed_check(boxes, candidates, *, random_state=None, **phantoms):
        t0 = time.perf_counter()
        out = check(boxes, candidates, random_state=random_state, **phantoms)
        check_times.append(time.perf_counter() - t0)
        return out

    # the shipped maker's check: its removal runs on default_workers() processes (2 here)
    check = DetectedRemovalCheck(
        scene.options.container, scene.options.physics, workers=default_workers()
    )
    # the sampler's own defaults, as prsr decide
    rec = recommended(removal_check=timed_check, **options)
    plain = recommended(physics=False)
    pay = PayoffDecisionMaker()
    rec.choose(boxes, scene.points, random_state=0)  # compile for this size
    for name, maker in (("recommended", rec), ("recommended-nophysics", plain), ("payoff", pay)):
        times = []
        check_times.clear()
        for k in range(args.repeat):
            t0 = time.perf_counter()
            maker.choose(boxes, scene.points, random_state=k)
            times.append(time.perf_counter() - t0)
        share = ""
        if check_times:  # only the maker with the physics check calls it
            share = f", of which the removal check median {np.median(check_times):.3f} s"
        print(
            f"one decision, {len(boxes)} detected boxes, {len(scene.points)} points, {name}: "
            f"median {np.median(times):.3f} s, max {max(times):.3f} s over {args.repeat}"
            + share
            + (" (target < 0.5 s: " + ("met)" if np.median(times) < 0.5 else "missed)"))
            * (name == "recommended")
        )

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    import numba
    import torch

    numba.set_num_threads(1)
    torch.set_num_threads(1)
    for det in ("perfect", "incomplete"):
        for policy in ("recommended", "recommended-nophysics"):
            t0 = time.perf_counter()
            extra = options if policy == "recommended" else {}
            r = unload(scene, policy, det, random_state=args.seed, **extra)
            total = time.perf_counter() - t0
            per = r.stage_seconds()
            spent = sum(s.times.get("decision", 0.0) for s in r.steps)  # the removal check
            print(
                f"one core, {scene.n}-box container, {policy}, {det}: {total:.1f} s for "
                f"{len(r.steps)} steps (target < 120 s: {'met' if total < 120 else 'missed'}); "
                + ", ".join(f"{s} {v:.3f}" for s, v in per.items())
                + f" s per step; removal check {spent:.1f} s in all"
            )


if __name__ == "__main__":
    main()
