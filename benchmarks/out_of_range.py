"""Outside the training data, does a decision still take a box with nothing on top?

Issue 16's target: "with box sizes or tilts outside the training data it [the
recommended maker] still prefers boxes with nothing on top".  The shipped support
model (``prsr/data/support_svm.skops``) was trained on 200 simulated containers of 30-40
cartons of two sizes, 0.6 x 0.4 x 0.4 m and 0.4 x 0.3 x 0.3 m, yaw jitter 0.05 rad
(its metadata, ``data.params.layout``).  Two test sets, fixed before any result was seen:

1. **The rebuilt real pile** (:func:`prsr.experiments.paper.real_configuration`): the
   seven cartons of the paper's Fig. 6a rebuilt in the simulator (four sizes, two of
   them outside the model's training sizes; a carton standing on end leaning 44
   degrees, one lying tilted 18 degrees; a smaller mock-up container and another
   sensor pose), with its simulated cloud.  The pile "registered from a real scan by
   another group" that issue 16 names is not in the repository; this is the closest
   pile it holds.  Decisions: all 7 boxes detected, and every set of 3, 4 and 5 of them
   (the paper's incomplete sets, the whole cloud seen), once with the true poses and
   once with one registration draw of 2 cm / 5 degrees pose errors
   (:func:`prsr.experiments.paper.registration_errors`, seed 0).
2. **Simulated containers out of the training range** (:func:`prsr.sim.generate_scene`
   with changed layout options, :data:`CONDITIONS`), ``--scenes`` per condition (scene
   k of condition c: ``derive_seed(SEED, c, k)``), and a training-like reference
   condition.  Each scene is decided once per detection model: every visible box
   detected ("perfect"), or each with probability 0.5 (the detection draw seeded by
   ``derive_seed(SEED, c, k, 1)``).

For every decision the chosen box is judged on the TRUE scene (every box, detected or
not): **nothing on top** when the simulator's support labels say it supports no box
(``scene.support[chosen]`` empty), and **its removal moves nothing** when a removal
test of the true scene (:func:`prsr.sim.removal_test`) moves no box.  The makers: the
recommended maker as on main (``prsr.policies.recommended()``, with its physics check
on the detected boxes), without the check (``recommended(physics=False)``), the paper's
payoff and "highest first".  The makers that sample use the unloading loop's 500 kept
draws per chain; one P per detected set, shared by the makers that read it.

Run: ``python benchmarks/out_of_range.py --jobs 1 --json FILE --out docs/decisions.md``
(block ``out-of-range``).  ``--from-json FILE`` rewrites the block from saved records.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from _shared import EVALUATION_SEEDS, replace_block, run_note

#: The seed of the simulated test set, chosen before any result was seen (no other use in
#: the repository; not a development or evaluation seed of issue 16).
SEED = 2718
SMALL = (((0.28, 0.22, 0.18), 2.0), ((0.22, 0.2, 0.15), 1.5))
LARGE = (((0.8, 0.55, 0.5), 15.0), ((0.7, 0.5, 0.45), 12.0))
#: name -> (layout options of generate_scene, description).  Sizes: every extent of the
#: small cartons is below the training cartons' smallest extent (0.3 m), every extent of
#: the large ones above the training cartons' largest extent along that axis.
CONDITIONS = {
    "training-like": ({}, "the training layout (reference)"),
    "smaller": (
        {"box_types": SMALL, "min_boxes": 50, "max_boxes": 70},
        "0.28 x 0.22 x 0.18 and 0.22 x 0.2 x 0.15 m, 50-70 cartons",
    ),
    "larger": (
        {"box_types": LARGE, "min_boxes": 20, "max_boxes": 30},
        "0.8 x 0.55 x 0.5 and 0.7 x 0.5 x 0.45 m, 20-30 cartons",
    ),
    "mixed": ({"box_types": SMALL + LARGE}, "the small and the large cartons together"),
    "yaw": ({"yaw_jitter": 0.35}, "yaw jitter 0.35 rad (training: 0.05 rad)"),
}
DETECTIONS = {"perfect": {}, "incomplete (rate 0.5)": {"rate": 0.5}}
MAKERS = ("recommended", "recommended-nophysics", "payoff", "height")
SAMPLER = {"num_samples": 500}
PILE = "rebuilt real pile"


def _makers(container):
    from prsr.policies import HeightDecisionMaker, PayoffDecisionMaker, recommended

    return {
        "recommended": recommended(container=container, **SAMPLER),
        "recommended-nophysics": recommended(physics=False, **SAMPLER),
        "payoff": PayoffDecisionMaker(**SAMPLER),
        "height": HeightDecisionMaker(),
    }


def _decide(makers, detected, points, bounds, random_state) -> dict:
    """The chosen detected-set index of every maker; P computed once."""
    P = makers["payoff"].probabilities(detected, points)
    out = {}
    for name, maker in makers.items():
        if name == "height":
            out[name] = maker.choose(detected, points).index
        elif name == "payoff":
            out[name] = maker.choose_from_probabilities(P, random_state=random_state).index
        else:
            out[name] = maker.choose_from_probabilities(
                P, detected, points=points, random_state=random_state, bounds=bounds
            ).index
    return out


class _Judge:
    """Nothing on top (labels) and removal moves nothing (removal test), per true box."""

    def __init__(self, scene, removal_options):
        self.scene, self.options, self.moved = scene, removal_options, {}

    def __call__(self, true_index: int) -> dict:
        from prsr.sim import removal_test

        if true_index not in self.moved:
            r = removal_test(list(self.scene.boxes), remove=true_index, **self.options)
            self.moved[true_index] = int(r.moved.sum())
        return {
            "chosen": true_index,
            "free_top": bool(not self.scene.support[true_index].any()),
            "moves": self.moved[true_index],
        }


def _base_rate(scene, indices) -> dict:
    """Share of the detected boxes with nothing on top (what a uniform pick gets), and
    whether any has (what the best choice gets)."""
    free = [not scene.support[int(i)].any() for i in indices]
    return {"base_rate": float(np.mean(free)), "any_free": bool(any(free))}


def _tilts(scene) -> dict:
    """Settled tilt (degrees from level) and yaw offset from the nearest 90 degrees."""
    tilt, yaw = [], []
    for b in scene.boxes:
        R = np.asarray(b.rotation)
        up = int(np.argmax(np.abs(R[2])))
        tilt.append(float(np.degrees(np.arccos(min(1.0, abs(R[2, up]))))))
        other = R[:, (up + 1) % 3]  # a horizontal-ish axis of the box
        angle = np.degrees(np.arctan2(other[1], other[0])) % 90.0
        yaw.append(float(min(angle, 90.0 - angle)))
    return {"tilted_10": float(np.mean(np.array(tilt) > 10.0)), "yaw_offset": yaw}


def pile_records(log) -> list[dict]:
    from prsr.experiments.paper import (
        MOCKUP_OPTIONS,
        real_configuration_scene,
        registration_errors,
    )
    from prsr.sim import Container

    keys = ("width", "height", "length", "wall_thickness")
    box_options = {k: v for k, v in MOCKUP_OPTIONS.items() if k in keys}
    container = Container(**box_options)
    scene = real_configuration_scene(0)
    judge = _Judge(scene, box_options)
    makers = _makers(container)
    n = scene.n
    sets = [tuple(range(n))]
    for r in (3, 4, 5):
        sets.extend(itertools.combinations(range(n), r))
    seen = {
        "true poses": list(scene.boxes),
        "pose errors 2 cm / 5 deg": registration_errors(scene.boxes, 0.02, 5.0, random_state=0),
    }
    rows = []
    for label, boxes in seen.items():
        for k, idx in enumerate(sets):
            detected = [boxes[i] for i in idx]
            chosen = _decide(makers, detected, scene.points, container.bounds, k)
            for name, c in chosen.items():
                rows.append(
                    {
                        "condition": PILE,
                        "detection": label,
                        "scene": 0,
                        "set": list(idx),
                        "maker": name,
                        **_base_rate(scene, idx),
                        **judge(int(idx[c])),
                    }
                )
        log(f"{PILE}, {label}: {len(sets)} sets")
    return rows


def condition_records(names, scenes: int, log) -> tuple[list[dict], dict]:
    from prsr.exceptions import SimulationError
    from prsr.experiments.detection import DetectionModel
    from prsr.sim import Container, SensorOptions, derive_seed, generate_scene

    container = Container()
    makers = _makers(container)
    min_points = SensorOptions().min_points
    rows, described = [], {}
    for name in names:
        ci = list(CONDITIONS).index(name)
        options, _ = CONDITIONS[name]
        info = {"scenes": 0, "failed": [], "boxes": [], "tilted_10": [], "yaw_offset": []}
        for k in range(scenes):
            seed = derive_seed(SEED, ci, k)
            try:
                scene = generate_scene(seed, **options)
            except SimulationError as exc:  # recorded, never replaced by another seed
                info["failed"].append({"seed": int(seed), "error": str(exc)[:200]})
                continue
            info["scenes"] += 1
            info["boxes"].append(scene.n)
            t = _tilts(scene)
            info["tilted_10"].append(t["tilted_10"])
            info["yaw_offset"].extend(t["yaw_offset"])
            counts = np.bincount(scene.point_box[scene.point_box >= 0], minlength=scene.n)
            visible = np.flatnonzero(counts >= min_points)
            judge = _Judge(scene, {})
            for label, det in DETECTIONS.items():
                idx, detected = DetectionModel(**det).detect(
                    scene.boxes, visible, derive_seed(SEED, ci, k, 1)
                )
                chosen = _decide(makers, detected, scene.points, container.bounds, seed)
                for maker, c in chosen.items():
                    rows.append(
                        {
                            "condition": name,
                            "detection": label,
                            "scene": int(seed),
                            "detected": len(idx),
                            "maker": maker,
                            **_base_rate(scene, idx),
                            **judge(int(idx[c])),
                        }
                    )
        info["yaw_offset_median"] = float(np.median(info.pop("yaw_offset") or [np.nan]))
        described[name] = info
        log(f"{name}: {info['scenes']} scenes, {len(info['failed'])} failed")
    return rows, described


def _wilson(k: int, n: int) -> tuple[float, float]:
    from scipy import stats

    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return float(ci.low), float(ci.high)


def _rate_cell(flags) -> str:
    k, n = int(np.sum(flags)), len(flags)
    low, high = _wilson(k, n)
    return f"{k} / {n} = {100 * k / n:.0f} % [{100 * low:.0f}, {100 * high:.0f}]"


def _groups(rows):
    """(condition, detection) -> maker -> rows, in record order."""
    out: dict = {}
    for r in rows:
        out.setdefault((r["condition"], r["detection"]), {}).setdefault(r["maker"], []).append(r)
    return out


#: The two measures of a good choice: (table name, test of one record).
MEASURES = {
    "nothing on top": lambda r: r["free_top"],
    "removal moves nothing": lambda r: r["moves"] == 0,
}


def _paired_rows(label, detection, by_maker) -> list[str]:
    from prsr.experiments.paired_stats import paired_comparison

    ref = by_maker["recommended"]
    lines = []
    for (measure, good), other in itertools.product(MEASURES.items(), MAKERS[1:]):
        # losses (1 = a bad choice): lower is better
        a = [0.0 if good(r) else 1.0 for r in ref]
        b = [0.0 if good(r) else 1.0 for r in by_maker[other]]
        c = paired_comparison(a, b, random_state=0)
        # + 0.0: no "-0.0" in the table
        d, lo, hi = (0.0 - v for v in (c["mean_difference"], c["ci"][1], c["ci"][0]))
        d, lo, hi = d + 0.0, lo + 0.0, hi + 0.0
        lines.append(
            f"| {label} | {detection} | {measure} | recommended - {other} | {100 * d:+.1f} "
            f"[{100 * lo:+.1f}, {100 * hi:+.1f}] | {c['a_better']} / {c['ties']} / "
            f"{c['b_better']} | {c['sign_test_p']:.2g} |"
        )
    return lines


def report(rows: list[dict], described: dict, note: str) -> str:
    lines = [note, ""]
    if described:
        lines += [
            "| condition | cartons | scenes (failed) | boxes per scene | boxes tilted > 10 deg "
            "| median yaw offset (deg) |",
            "|---|---|---|---|---|---|",
        ]
        for name, info in described.items():
            lines.append(
                f"| {name} | {CONDITIONS[name][1]} | {info['scenes']} ({len(info['failed'])}) "
                f"| {np.mean(info['boxes']):.1f} | {100 * np.mean(info['tilted_10']):.0f} % "
                f"| {info['yaw_offset_median']:.1f} |"
            )
        lines.append("")
    lines += [
        "Chosen box with nothing on top (support labels of the true scene), count / "
        "decisions = rate [95 % Wilson interval]; the last column: a uniform pick among the "
        "detected boxes (mean share of free-topped boxes); best possible: decisions in which "
        "at least one detected box had nothing on top.",
        "",
        "| test set | detection | " + " | ".join(MAKERS) + " | uniform pick | best possible |",
        "|---|---|" + "---|" * (len(MAKERS) + 2),
    ]
    groups = _groups(rows)
    for (cond, det), by_maker in groups.items():
        cells = [_rate_cell([r["free_top"] for r in by_maker[m]]) for m in MAKERS]
        ref = by_maker["height"]
        base = 100 * np.mean([r["base_rate"] for r in ref])
        best = sum(r["any_free"] for r in ref)
        lines.append(
            f"| {cond} | {det} | " + " | ".join(cells) + f" | {base:.0f} % | {best} / {len(ref)} |"
        )
    lines += [
        "",
        "Chosen box whose removal from the true scene moves nothing (removal tests):",
        "",
        "| test set | detection | " + " | ".join(MAKERS) + " |",
        "|---|---|" + "---|" * len(MAKERS),
    ]
    for (cond, det), by_maker in groups.items():
        cells = [_rate_cell([r["moves"] == 0 for r in by_maker[m]]) for m in MAKERS]
        lines.append(f"| {cond} | {det} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Paired by decision (the same detected set): difference in the rate of good "
        "choices, percentage points [95 % bootstrap interval], decisions where the "
        "recommended maker's choice is good and the other's not / equal / the reverse, "
        "two-sided sign test. The out-of-range conditions pooled (every simulated condition "
        "but the training-like one), and each set of the rebuilt pile:",
        "",
        "| test set | detection | measure | comparison | difference "
        "| rec. better / equal / worse | sign test p |",
        "|---|---|---|---|---|---|---|",
    ]
    pooled: dict = {}
    for (cond, det), by_maker in groups.items():
        if cond in (PILE, "training-like"):
            continue
        for m, rs in by_maker.items():
            pooled.setdefault(det, {}).setdefault(m, []).extend(rs)
    for det, by_maker in pooled.items():
        lines += _paired_rows("out of range, pooled", det, by_maker)
    for (cond, det), by_maker in groups.items():
        if cond == PILE:
            lines += _paired_rows(cond, det, by_maker)
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenes", type=int, default=20, help="scenes per condition")
    parser.add_argument("--conditions", default=",".join(CONDITIONS))
    parser.add_argument("--no-pile", action="store_true", help="skip the rebuilt real pile")
    parser.add_argument("--jobs", type=int, default=1, help="must be 1 (runs in this process)")
    parser.add_argument("--json", help="write the per-decision records here")
    parser.add_argument("--from-json", help="rewrite the block from saved records")
    parser.add_argument("--out", action="append", default=[], help="docs page(s) to update")
    args = parser.parse_args(argv)
    names = [c.strip() for c in args.conditions.split(",") if c.strip()]
    unknown = [c for c in names if c not in CONDITIONS]
    assert SEED not in EVALUATION_SEEDS  # a constant of this script, not user input
    if unknown or args.jobs != 1 or args.scenes < 1:
        raise SystemExit(
            f"--conditions must name some of {list(CONDITIONS)} (got {unknown}), --jobs must be "
            f"1 (got {args.jobs}), --scenes >= 1 (got {args.scenes})."
        )
    if args.from_json:
        saved = json.loads(Path(args.from_json).read_text())
        rows, described, note = saved["records"], saved["conditions"], saved["note"]
    else:
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()

        def log(msg):
            print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", file=sys.stderr, flush=True)

        rows = [] if args.no_pile else pile_records(log)
        more, described = condition_records(names, args.scenes, log)
        rows += more
        where = f"the rebuilt real pile and {args.scenes} scenes per condition of seed {SEED}"
        note = run_note("out_of_range.py", sys.argv[1:], where, time.perf_counter() - t0, args.jobs)
        if args.json:
            saved = {"note": note, "conditions": described, "records": rows}
            Path(args.json).write_text(json.dumps(saved, separators=(",", ":")) + "\n")
    text = report(rows, described, note)
    print(text)
    for page in args.out:
        replace_block(page, "out-of-range", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
