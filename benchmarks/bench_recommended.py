"""Speed of the recommended decision maker: a whole container on one core, one decision.

Run: ``python benchmarks/bench_recommended.py [--boxes 35] [--seed 0] [--repeat 5]
[--options JSON]`` (``--options '{"phantoms": true}'``: options of the recommended maker,
for its rows only).

1. **One decision, two cores** (no pinning): the first scan of a ``--boxes``-box
   container (:func:`prsr.sim.generate_scene`), every visible box detected (the
   largest sets the maker meets in the loop), decided ``--repeat`` times from the
   boxes and the cloud (features, classifier, hard factors, sampler, unseen load),
   beside the same maker with its check called after the sampler as a plain callable
   (the control run not begun ahead; the paired ratio is printed), the maker without
   the physics check (``recommended(physics=False)``) and the paper's payoff maker on
   the same input, the makers in turns; the removal check's own time (from
   the candidates' arrival after the sampler to its answer: the wait for its control
   run, begun in a worker before the sampler, and the removal runs) is reported
   separately.  The check runs on ``default_workers()`` processes, as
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

    class TimedCheck:
        """The shipped check, timed from the candidates' arrival to its answer; started
        as the maker starts it (its control run in a worker during the sampler), or,
        ``ahead=False``, called after the sampler as a plain callable (no ``start``)."""

        def __init__(self, check, ahead=True):
            self.check, self.times = check, []
            if ahead:
                self.start = self._start

        def __call__(self, boxes, candidates, *, random_state=None, **phantoms):
            t0 = time.perf_counter()
            out = self.check(boxes, candidates, random_state=random_state, **phantoms)
            self.times.append(time.perf_counter() - t0)
            return out

        def _start(self, boxes, **phantoms):
            started = self.check.start(boxes, **phantoms)

            def timed(candidates, random_state=None):
                t0 = time.perf_counter()
                out = started(candidates, random_state=random_state)
                self.times.append(time.perf_counter() - t0)
                return out

            return timed

    # the shipped maker's check: its removal runs on default_workers() processes (2 here)
    shipped = DetectedRemovalCheck(
        scene.options.container, scene.options.physics, workers=default_workers()
    )
    # the sampler's own defaults, as prsr decide
    makers = {
        "recommended": recommended(removal_check=TimedCheck(shipped), **options),
        "recommended, check after the sampler": recommended(
            removal_check=TimedCheck(shipped, ahead=False), **options
        ),
        "recommended-nophysics": recommended(physics=False),
        "payoff": PayoffDecisionMaker(),
    }
    makers["recommended"].choose(boxes, scene.points, random_state=0)  # compile for this size
    times = {name: [] for name in makers}
    actions = {name: [] for name in makers}
    for k in range(args.repeat):  # the makers in turns, so that they share the load
        for name, maker in makers.items():
            t0 = time.perf_counter()
            actions[name].append(maker.choose(boxes, scene.points, random_state=k).index)
            times[name].append(time.perf_counter() - t0)
    for name, maker in makers.items():
        check = getattr(maker, "removal_check", None)
        share = ""
        if check is not None:
            share = f", of which the removal check median {np.median(check.times):.3f} s"
        print(
            f"one decision, {len(boxes)} detected boxes, {len(scene.points)} points, {name}: "
            f"median {np.median(times[name]):.3f} s, max {max(times[name]):.3f} s over "
            f"{args.repeat}" + share
            + (" (target < 0.5 s: " + ("met)" if np.median(times[name]) < 0.5 else "missed)"))
            * (name == "recommended")
        )  # fmt: skip
    ratio = np.array(times["recommended"]) / np.array(times["recommended, check after the sampler"])
    same = actions["recommended"] == actions["recommended, check after the sampler"]
    print(
        f"control run begun before the sampler / after it, paired by seed: median ratio "
        f"{np.median(ratio):.2f} (range {ratio.min():.2f}-{ratio.max():.2f}), faster in "
        f"{int((ratio < 1).sum())} of {args.repeat}; the same boxes: {same}"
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
