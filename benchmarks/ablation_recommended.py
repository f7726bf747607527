"""Ablation of the recommended decision maker: each ingredient switched off in turn.

Run: ``python benchmarks/ablation_recommended.py [--containers 6] [--seed 7] [--jobs 2]``

The containers of ``prsr unload --seed SEED`` (development seeds only: the evaluation
seed 1616 is refused) are unloaded by the recommended maker with all its
ingredients and with each one switched off, and by "highest first", under
perfect and incomplete (rate 0.5) detection, with common random numbers.  Prints,
per detection model, every variant's mean damage and its paired difference from
the full maker (mean, 95 % Student-t interval, containers fewer / equal / more).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np

VARIANTS = {
    "recommended": {},
    "no hard factors": {"rule_out_above": False},
    "no unseen load": {"use_unseen_load": False},
    "no height ties": {"tie_tolerance": 0.0},
}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--containers", type=int, default=6)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--detection", default="perfect,incomplete")
    args = parser.parse_args(argv)
    if args.seed == 1616:
        sys.exit("seed 1616 is the frozen evaluation seed: ablate on development seeds")

    from prsr.unload import container_scenes, mean_ci, unload_containers

    warnings.simplefilter("ignore")
    t0 = time.perf_counter()
    detections = [d.strip() for d in args.detection.split(",") if d.strip()]
    damage = {}
    with ProcessPoolExecutor(args.jobs) as ex:
        scenes = container_scenes(args.containers, seed=args.seed, executor=ex)
        for name, options in VARIANTS.items():
            st = unload_containers(
                scenes, ["recommended"], detections, seed=args.seed, executor=ex, **options
            )
            for r in st.results:
                damage.setdefault((r.detection["name"], name), {})[r.scene_seed] = r.metrics()[
                    "damage"
                ]
        st = unload_containers(scenes, ["height"], detections, seed=args.seed, executor=ex)
        for r in st.results:
            damage.setdefault((r.detection["name"], "height"), {})[r.scene_seed] = r.metrics()[
                "damage"
            ]
    print(
        f"{args.containers} containers of seed {args.seed}, {time.perf_counter() - t0:.0f} s on "
        f"{platform.node()} ({os.cpu_count()} cores, shared)\n"
    )
    print(
        "| detection | variant | damage | variant - recommended [95 % CI] | fewer / equal / more |"
    )
    print("|---|---|---|---|---|")
    for det in detections:
        full = damage[(det, "recommended")]
        for name in [*VARIANTS, "height"]:
            d = damage[(det, name)]
            keys = sorted(full)
            diff = np.array([d[k] - full[k] for k in keys], dtype=float)
            mean = np.mean([d[k] for k in keys])
            if name == "recommended":
                print(f"| {det} | {name} | {mean:.2f} | | |")
                continue
            m, lo, hi = mean_ci(diff)
            counts = f"{(diff < 0).sum()} / {(diff == 0).sum()} / {(diff > 0).sum()}"
            print(f"| {det} | {name} | {mean:.2f} | {m:+.2f} [{lo:+.2f}, {hi:+.2f}] | {counts} |")


if __name__ == "__main__":
    main()
