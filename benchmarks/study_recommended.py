"""The recommended policy beside the old ones on whole containers, written as it goes.

Run: ``python benchmarks/study_recommended.py run --seed 1616 --containers 30 --jobs 2 --out FILE``
then ``python benchmarks/study_recommended.py table --out FILE``.

``run`` unloads the containers of ``prsr unload --seed SEED`` (container c:
``derive_seed(seed, c, 0)``, loop seed ``derive_seed(seed, c, 1)``, exactly as
:func:`prsr.unload.unload_containers`) with the recommended, height, payoff and
oracle policies under perfect and incomplete (rate 0.5) detection (``--detections``
names others: ``noisy``, ``incomplete+noisy``, with the defaults of
:func:`prsr.experiments.detection.detection_model`; the recommended policy's removal
check then draws poses under the same noise), one container
per task, and appends each container's runs to ``FILE`` (JSON lines) as soon as it
is done, so that a study cut short keeps its finished containers (in container
order they are the first ones: chosen before looking).  ``table`` prints the mean
damage per policy and the paired differences (mean, 95 % Student-t interval,
containers fewer / equal / more, two-sided sign test); several files, comma-separated, are
read as one (a policy ``recommended-5150``: the maker frozen before, its runs renamed),
containers told apart by their scene seed, so that the files of several study seeds pool;
``--alias OLD=NEW,...`` reads policy OLD as NEW (the same maker under two names).
A variant's JSON may hold ``"check": {...}``: fields of the removal check
(:class:`prsr.sim.detected.DetectedRemovalCheck`, e.g. ``{"duration": 1.0}``) for
that variant's runs, beside the loop's container, physics and thresholds, and
``"policy": NAME``: the loop's policy it varies (default "recommended"; e.g.
``{"policy": "payoff", "num_samples": 2000}``).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np
from _shared import finished_containers

POLICIES = ("recommended", "height", "payoff", "oracle")
#: Every policy ``--policies`` may name; ``NAME=JSON`` adds a variant of the recommended
#: maker with those options (``rec5={"physics_candidates": 5}``).
KNOWN = ("recommended", "recommended-nophysics", "height", "payoff", "oracle")
#: The detection models of ``--detections`` by default (``prsr unload --detection`` names).
DEFAULT_DETECTIONS = "perfect,incomplete"


def _detections(text: str) -> dict:
    """``"noisy,incomplete+noisy"`` -> {table label: detection model name}."""
    from prsr.experiments.detection import DETECTIONS as NAMES
    from prsr.experiments.detection import detection_model

    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in NAMES]
    if bad or not names:
        print(
            f"--detections must name some of {', '.join(NAMES)}, comma-separated; got {text!r}",
            file=sys.stderr,
        )
        sys.exit(2)
    return {detection_model(n).label: n for n in names}


#: A policy of a combined file: the recommended maker frozen before (its runs renamed).
PREVIOUS = "recommended-5150"


def _policy(spec: str):
    """(label, policy, options) of one ``--policies`` item."""
    label, _, options = spec.partition("=")
    if not options:
        return label, label, {}
    options = json.loads(options)
    return label, options.pop("policy", "recommended"), options


@contextlib.contextmanager
def _check_fields(fields: dict):
    """The loop's removal check built with ``fields`` too, while inside."""
    import prsr.experiments._loop_policies as loop

    shipped = loop.DetectedRemovalCheck
    if fields:
        loop.DetectedRemovalCheck = functools.partial(shipped, **fields)
    try:
        yield
    finally:
        loop.DetectedRemovalCheck = shipped


def _container(task):
    from prsr.experiments.detection import detection_model
    from prsr.sim import derive_seed, generate_scene
    from prsr.unload import unload

    seed, c, policies, detections = task
    warnings.simplefilter("ignore")
    scene = generate_scene(derive_seed(seed, c, 0))
    rows = []
    for label, det in detections.items():
        for spec in policies:
            name, policy, options = _policy(spec)
            check = options.pop("check", {})
            t0 = time.perf_counter()
            with _check_fields(check):
                r = unload(
                    scene, policy, detection_model(det), seed=derive_seed(seed, c, 1), **options
                )
            m = r.metrics()
            rows.append(
                {
                    "seed": seed,
                    "container": c,
                    "scene_seed": int(scene.seed),
                    "boxes": scene.n,
                    "detection": label,
                    "policy": name,
                    "damage": m["damage"],
                    "displacement_sum": m["displacement_sum"],
                    "steps": m["steps"],
                    "unreachable": m["unreachable"],
                    "seconds": time.perf_counter() - t0,
                }
            )
    return rows


def run(args) -> None:
    done = finished_containers(args.out)
    first = args.first or 0
    policies = args.policies.split(";")
    detections = _detections(args.detections)
    tasks = [
        (args.seed, c, policies, detections) for c in range(first, args.containers) if c not in done
    ]
    with ProcessPoolExecutor(args.jobs) as ex, open(args.out, "a") as fh:
        for fut in as_completed([ex.submit(_container, t) for t in tasks]):
            for row in fut.result():
                fh.write(json.dumps(row) + "\n")
            fh.flush()
            print(f"container {row['container']} done", flush=True)


def table(args) -> None:
    from scipy.stats import binomtest

    from prsr.unload import mean_ci

    rows = []
    for path in args.out.split(","):
        with open(path) as fh:
            rows += [json.loads(line) for line in fh if line.strip()]
    alias = dict(a.split("=", 1) for a in args.alias.split(",")) if args.alias else {}
    dmg = {}
    for r in rows:  # a container is its scene seed: unique across study seeds
        policy = alias.get(r["policy"], r["policy"])
        dmg.setdefault((r["detection"], policy), {})[r["scene_seed"]] = r["damage"]
    DETECTIONS = _detections(args.detections)
    containers = sorted({r["scene_seed"] for r in rows})
    present = [_policy(p)[0] for p in args.policies.split(";")]
    containers = [
        c for c in containers if all(c in dmg.get((d, p), {}) for d in DETECTIONS for p in present)
    ]
    # the seeds from the records (older records do not carry one: then none is named)
    seeds = sorted({r["seed"] for r in rows}) if all("seed" in r for r in rows) else []
    named = f" of seed {', '.join(map(str, seeds))}" if seeds else ""
    print(f"{len(containers)} containers{named}\n")
    print("| detection | policy | damage (boxes moved) [95 % CI] |")
    print("|---|---|---|")
    for det in DETECTIONS:
        for p in present:
            v = [dmg[(det, p)][c] for c in containers]
            m, lo, hi = mean_ci(v)
            print(f"| {det} | {p} | {m:.2f} [{lo:.2f}, {hi:.2f}] |")
    print()
    print(
        "| detection | policy - baseline | difference [95 % CI] | fewer / equal / more | sign p |"
    )
    print("|---|---|---|---|---|")
    pairs = [("recommended", "height"), ("recommended", "payoff"), ("oracle", "recommended")]
    pairs += [("payoff", "height"), ("oracle", "payoff")]
    pairs += [("recommended", "recommended-nophysics"), ("recommended-nophysics", "height")]
    pairs += [("recommended", PREVIOUS), (PREVIOUS, "height")]
    bases = ("height", "recommended-nophysics", "payoff", PREVIOUS)
    new = [p for p in present if p not in (*KNOWN, PREVIOUS)]
    pairs += [(p, b) for p in new for b in bases] + [("oracle", p) for p in new]
    pairs = [(a, b) for a, b in pairs if a in present and b in present]
    for det in DETECTIONS:
        for a, b in pairs:
            d = np.array([dmg[(det, a)][c] - dmg[(det, b)][c] for c in containers], float)
            m, lo, hi = mean_ci(d)
            fewer, equal, more = int((d < 0).sum()), int((d == 0).sum()), int((d > 0).sum())
            p = binomtest(fewer, fewer + more).pvalue if fewer + more else 1.0
            print(
                f"| {det} | {a} - {b} | {m:+.2f} [{lo:+.2f}, {hi:+.2f}] | "
                f"{fewer} / {equal} / {more} | {p:.2g} |"
            )
        if not {"payoff", "oracle"} <= set(present):
            continue
        gap = np.mean([dmg[(det, "payoff")][c] - dmg[(det, "oracle")][c] for c in containers])
        for p in [q for q in ("recommended", PREVIOUS, *new) if q in present]:
            won = np.mean([dmg[(det, "payoff")][c] - dmg[(det, p)][c] for c in containers])
            label = "" if p == "recommended" else f" by {p}"
            print(
                f"| {det} | share of the payoff - oracle gap closed{label} | {won / gap:.2f} | | |"
            )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=("run", "table"))
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--containers", type=int, default=30)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", required=True, help="JSON lines; table: several, comma-separated")
    parser.add_argument("--first", type=int, default=0, help="run: start at this container")
    parser.add_argument("--alias", default="", help="table: OLD=NEW,... policy names read as")
    parser.add_argument(
        "--detections",
        default=DEFAULT_DETECTIONS,
        help="comma-separated detection models (perfect, incomplete, noisy, incomplete+noisy; "
        "the defaults of prsr.experiments.detection.detection_model)",
    )
    parser.add_argument(
        "--policies",
        default=";".join(POLICIES),
        help="';'-separated policies (of KNOWN, or NAME=JSON options of the recommended maker)",
    )
    args = parser.parse_args(argv)
    if args.containers < 1 or args.jobs < 1:
        sys.exit("--containers and --jobs must be >= 1")
    (run if args.mode == "run" else table)(args)


if __name__ == "__main__":
    main()
