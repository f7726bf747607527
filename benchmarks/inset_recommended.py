"""In-set evaluation of the recommended decision maker against the paper's payoff maker.

Run: ``python benchmarks/inset_recommended.py [--seed 0] [--processes 1] [--out FILE.md ...]``

The simulated evaluation of ``prsr evaluate --classifier default --seed SEED`` (the
same test containers, ``scene_seeds(SEED, "sim_test", 50)``, the same 493 random and
493 local 5-box sets, the shipped default model) with the recommended maker added
after the paper's makers (:func:`prsr.experiments.evaluation.recommended_makers`: as
it is, and without unseen load).  In a 5-box set every other box of the container
is undetected: the cloud sees it and the recommended maker charges its load to the
set box it rests on, while the in-set cost (the paper's, Eq. 14) counts only the
boxes of the set.  ``--ablation`` adds the maker with its hard factors or its
height ties switched off.  Prints per protocol every maker's MSE(cost) and correct
selections, and the paired comparisons (bootstrap CI of the difference in
MSE(cost), sets better / worse, sign test, Wilcoxon); ``--out`` writes them, with
the command and the run time, between the ``<!-- inset:start -->`` and
``<!-- inset:end -->`` markers of each page given.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

from _shared import replace_block


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="seed of prsr evaluate (0)")
    parser.add_argument("--scenes", type=int, default=50, help="test containers (50)")
    parser.add_argument("--sets", type=int, default=493, help="sets per protocol (493)")
    parser.add_argument("--processes", type=int, default=1)
    parser.add_argument("--cache", default=None, help="folder of cached scenes (reused)")
    parser.add_argument(
        "--ablation",
        action="store_true",
        help="also the recommended maker with one ingredient off (hard factors, height ties)",
    )
    parser.add_argument(
        "--out", action="append", default=[], help="docs page to write the tables into (repeat)"
    )
    args = parser.parse_args(argv)

    from prsr.decision.recommended import RecommendedDecisionMaker
    from prsr.experiments.evaluation import recommended_makers
    from prsr.experiments.paired_stats import (
        DEFAULT_COMPARISONS,
        compare_makers,
        comparison_table,
    )
    from prsr.experiments.paper import simulated_experiment
    from prsr.experiments.reproduction import scene_seeds
    from prsr.learning.model_file import load_default_classifier
    from prsr.scene.incomplete import PROTOCOLS
    from prsr.sim.batch import generate_scenes

    t0 = time.perf_counter()
    seeds = scene_seeds(args.seed, "sim_test", args.scenes)
    scenes = generate_scenes(seeds, {}, processes=args.processes, cache_dir=args.cache)
    t_scenes = time.perf_counter() - t0
    # the same containers as prsr evaluate --classifier default, which checks them
    # disjoint from the default model's training seeds
    clf = load_default_classifier()
    extra = recommended_makers(clf)
    comparisons = list(DEFAULT_COMPARISONS)
    if args.ablation:
        for name, options in (
            ("recommended, no hard factors", {"rule_out_above": False}),
            ("recommended, no height ties", {"tie_tolerance": 0.0}),
        ):
            extra[name] = RecommendedDecisionMaker(clf, **options)
            comparisons.append((name, "SVM+payoff"))
    blocks = []
    for protocol in PROTOCOLS:
        ev = simulated_experiment(
            scenes,
            clf,
            num_sets=args.sets,
            protocol=protocol,
            random_state=args.seed,
            extra_makers=extra,
        )
        s = ev.summary()
        lines = [
            f"**{protocol.capitalize()} sets** ({s['sets']} sets of 5 from {args.scenes} "
            "containers):",
            "",
            "| decision maker | MSE(cost) | correct selections | mean cost gap |",
            "|---|---|---|---|",
        ]
        for name, m in s["makers"].items():
            lines.append(
                f"| {name} | {m['mse']:.3f} | {100 * m['correct_rate']:.1f} % | "
                f"{m['mean_cost_gap']:.3f} |"
            )
        lines += ["", comparison_table(compare_makers(ev, comparisons, random_state=args.seed))]
        blocks.append("\n".join(lines))
        print(blocks[-1], "\n", flush=True)
    seconds = time.perf_counter() - t0
    load = os.getloadavg()
    command = "python benchmarks/inset_recommended.py " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    note = (
        f"`{command.strip()}`: {seconds / 60:.1f} min ({t_scenes:.0f} s of it simulating the "
        f"containers) with {args.processes} process(es) on {platform.node()} "
        f"({os.cpu_count()} cores, shared with other jobs; load average at the end "
        f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f})."
    )
    print(note)
    for page in args.out:
        replace_block(page, "inset", "\n\n".join([note, *blocks]))


if __name__ == "__main__":
    main()
