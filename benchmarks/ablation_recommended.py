"""Ablation of the recommended decision maker: each ingredient switched off in turn.

Run: ``python benchmarks/ablation_recommended.py [--seeds 7:6,8:8] [--jobs 1] [--out FILE.md]``

The containers of ``prsr unload --seed SEED --containers N`` for every ``SEED:N``
of ``--seeds`` (development seeds only: the evaluation seeds 1616 and 5150 are
refused) are unloaded by the recommended maker with all its ingredients and with
each one switched off, and by the reference policies (``--reference``: "highest
first" and the paper's payoff), under perfect and incomplete (rate 0.5)
detection.  Every run of a container uses the loop seed of ``prsr unload``
(common random numbers), so the differences are paired by container.  Prints,
per detection model, every variant's mean damage and its paired difference from
the full maker: mean, 95 % Student-t interval, and the containers in which the
variant knocked over fewer / as many / more boxes.  ``--out`` writes the table,
with the command and the run time, between the ``<!-- ablation:start -->`` and
``<!-- ablation:end -->`` markers of that page.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _shared import parse_seeds, replace_block, run_note

#: The maker's switches (:class:`prsr.decision.recommended.RecommendedDecisionMaker`).
VARIANTS = {
    "recommended": {},
    "no hard factors": {"rule_out_above": False},
    "no unseen load": {"use_unseen_load": False},
    "no height ties": {"tie_tolerance": 0.0},
}


def paired_rows(damage: dict, detections, variants) -> tuple[list[dict], dict]:
    """Each variant against the first of ``variants``, per detection, paired by container.

    ``damage[(detection, variant)]`` maps a container key to its damage.  Only the
    containers that every variant of a detection unloaded are compared; the
    others are returned per detection (runs that failed in the simulator).

    Returns
    -------
    rows : list of dict
        ``detection``, ``variant``, ``containers``, ``damage`` (mean), and for every
        variant but the first ``difference`` (mean, low, high) of variant - first
        and ``fewer``, ``equal``, ``more``: containers where the variant's damage is
        below, equal to, above the first's.
    dropped : dict
        detection -> sorted container keys left out.
    """
    from prsr.experiments.stats import mean_ci

    rows, dropped = [], {}
    for det in detections:
        keys = [set(damage.get((det, v), {})) for v in variants]
        common = sorted(set.intersection(*keys))
        dropped[det] = sorted(set.union(*keys) - set(common))
        if not common:
            continue
        base = np.array([damage[(det, variants[0])][k] for k in common], dtype=float)
        for v in variants:
            d = np.array([damage[(det, v)][k] for k in common], dtype=float)
            row = {"detection": det, "variant": v, "containers": len(common), "damage": d.mean()}
            if v != variants[0]:
                diff = d - base
                row["difference"] = mean_ci(diff)
                row.update(
                    fewer=int((diff < 0).sum()),
                    equal=int((diff == 0).sum()),
                    more=int((diff > 0).sum()),
                )
            rows.append(row)
    return rows, dropped


def format_rows(rows: list[dict]) -> str:
    lines = [
        "| detection | variant | containers | damage per container | variant - recommended "
        "[95 % CI] | fewer / equal / more |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "difference" in r:
            m, lo, hi = r["difference"]
            diff = f"{m:+.2f} [{lo:+.2f}, {hi:+.2f}]"
            counts = f"{r['fewer']} / {r['equal']} / {r['more']}"
        else:
            diff = counts = ""
        lines.append(
            f"| {r['detection']} | {r['variant']} | {r['containers']} | {r['damage']:.2f} | "
            f"{diff} | {counts} |"
        )
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="7:6,8:8", help="SEED:CONTAINERS,... (7:6,8:8)")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--detection", default="perfect,incomplete")
    parser.add_argument("--reference", default="height,payoff", help="other policies to run")
    parser.add_argument("--out", default=None, help="docs page to write the table into")
    args = parser.parse_args(argv)
    seeds = parse_seeds(args.seeds)

    from prsr.exceptions import ConvergenceWarning
    from prsr.experiments.detection import detection_model
    from prsr.experiments.study import container_scenes, unload_containers

    # the loop counts the sampler's convergence warnings per step itself
    warnings.simplefilter("ignore", ConvergenceWarning)
    detections = [d.strip() for d in args.detection.split(",") if d.strip()]
    labels = {d: detection_model(d).label for d in detections}
    references = [p.strip() for p in args.reference.split(",") if p.strip()]
    # the maker without the physics check (the one evaluated on seed 1616), whose switches
    # these are; the check's own contribution comes from study_recommended.py
    runs = [("recommended-nophysics", name, options) for name, options in VARIANTS.items()]
    runs += [(p, p, {}) for p in references]
    damage, failures = {}, []
    t0 = time.perf_counter()
    executor = ProcessPoolExecutor(args.jobs) if args.jobs > 1 else None
    try:
        for seed, count in seeds:
            scenes = container_scenes(count, random_state=seed, executor=executor)
            for policy, name, options in runs:
                st = unload_containers(
                    scenes, [policy], detections, random_state=seed, executor=executor, **options
                )
                failures.extend(st.failures)
                for r in st.results:
                    label = labels[r.detection["name"]]
                    damage.setdefault((label, name), {})[(seed, r.scene_seed)] = r.metrics()[
                        "damage"
                    ]
                print(f"seed {seed}: {name} done ({time.perf_counter() - t0:.0f} s)", flush=True)
    finally:
        if executor is not None:
            executor.shutdown()
    seconds = time.perf_counter() - t0
    rows, dropped = paired_rows(damage, list(labels.values()), [name for _, name, _ in runs])
    table = format_rows(rows)
    where = ", ".join(f"{n} containers of seed {s}" for s, n in seeds)
    note = run_note(
        "ablation_recommended.py", sys.argv[1:] if argv is None else argv, where, seconds, args.jobs
    )
    left_out = [f"{det}: {keys}" for det, keys in dropped.items() if keys]
    if left_out:
        note += " Left out (a run failed in the simulator): " + "; ".join(left_out) + "."
    print(table)
    print(note)
    for f in failures:
        print("failed:", f)
    if args.out:
        replace_block(args.out, "ablation", f"{note}\n\n{table}")


if __name__ == "__main__":
    main()
