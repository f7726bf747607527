"""The recommended maker's sampler options: time and decision, side by side, per detected set.

Run: ``python benchmarks/bench_recommended_settle.py [--containers 4] [--seed 7] [--repeat 3]``

Issue 16 asks for one decision of the recommended maker in under 0.5 s on two cores; most
of it is the sampler (``benchmarks/bench_recommended.py``).  For each detected set with
more than 7 boxes (the sampler decides those) this script decides with the recommended
maker (physics check included, :func:`prsr.policies.recommended`) under each sampler
variant (``--variants``, JSON keyword sets of :func:`prsr.sample_posterior`; ``{}`` is
the sampler's defaults) for seeds 0..repeat-1, and prints the median decision time, the
sampler's rounds and seconds, and the chosen boxes, with how many decisions differ from
the defaults' decision on the same seed.

The sets: the first scan of ``generate_scene(0, min_boxes=35, max_boxes=35)`` with every
visible box detected (``bench_recommended.py``'s scene), then the first scan of the
development containers ``derive_seed(SEED, c, 0)``, c < ``--containers`` (as ``prsr
unload --seed SEED``), with every visible box detected and with half of them (rate 0.5,
``DetectionModel(rate=0.5).detect(..., random_state=derive_seed(SEED, c, 1))``).  The
support probabilities are computed once per set; the time is the decision's from them
(hard factors, sampler, unseen load, removal check).
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings

import numpy as np
from _shared import EVALUATION_SEEDS

DEFAULT_VARIANTS = ("{}", '{"settle": 5}')


def _sets(seed: int, containers: int):
    from prsr.experiments.detection import DetectionModel
    from prsr.sim import derive_seed, generate_scene

    scene = generate_scene(0, min_boxes=35, max_boxes=35)
    yield "bench scene, all visible", scene, [scene.boxes[i] for i in scene.detectable]
    for c in range(containers):
        scene = generate_scene(derive_seed(seed, c, 0))
        yield f"seed {seed} c{c}, all visible", scene, [scene.boxes[i] for i in scene.detectable]
        _, det = DetectionModel(rate=0.5).detect(
            scene.boxes, scene.detectable, random_state=derive_seed(seed, c, 1)
        )
        yield f"seed {seed} c{c}, rate 0.5", scene, det


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--containers", type=int, default=4)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--variants", nargs="+", default=list(DEFAULT_VARIANTS))
    args = parser.parse_args(argv)
    if args.seed in EVALUATION_SEEDS:
        raise SystemExit(f"--seed {args.seed} is an evaluation seed; use a development seed.")

    from prsr.exceptions import ConvergenceWarning
    from prsr.policies import recommended

    warnings.simplefilter("ignore", ConvergenceWarning)
    variants = [json.loads(v) for v in args.variants]
    makers = [recommended(**v) for v in variants]
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    totals = {k: [] for k in range(len(variants))}
    differ = {k: 0 for k in range(len(variants))}
    for label, _scene, boxes in _sets(args.seed, args.containers):
        if len(boxes) <= 7:
            continue
        points = _scene.points
        P = makers[0].probabilities(boxes, points)
        makers[0].decide(P, boxes, points=points, random_state=0)  # compile for this size
        base = None
        for k, (spec, maker) in enumerate(zip(args.variants, makers, strict=True)):
            times, actions, rounds, sampler = [], [], [], []
            for seed in range(args.repeat):
                t0 = time.perf_counter()
                d = maker.decide(P, boxes, points=points, random_state=seed)
                times.append(time.perf_counter() - t0)
                actions.append(int(d.action))
                rounds.append(int(d.posterior.diagnostics["rounds"]))
                sampler.append(float(d.posterior.diagnostics["seconds"]))
            totals[k] += times
            if base is None:
                base = actions
            changed = sum(a != b for a, b in zip(actions, base, strict=True))
            differ[k] += changed
            print(
                f"{label:>26} n = {len(boxes):2d} {spec:>28}: median {np.median(times):.3f} s "
                f"(sampler {np.median(sampler):.3f} s, rounds {rounds}), boxes {actions}, "
                f"{changed} differ from the defaults', load {os.getloadavg()[0]:.2f}",
                flush=True,
            )
    for k, spec in enumerate(args.variants):
        t = np.array(totals[k])
        print(
            f"{spec:>28}: {len(t)} decisions, median {np.median(t):.3f} s, sum {t.sum():.1f} s, "
            f"under 0.5 s in {int((t < 0.5).sum())}, boxes differing from the defaults' "
            f"{differ[k]}"
        )


if __name__ == "__main__":
    main()
