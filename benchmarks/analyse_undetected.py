"""Where the undetected boxes a policy knocks over were: could the cloud have shown them?

Run: ``python benchmarks/analyse_undetected.py [--seeds 7:6,8:8] [--policy recommended]
[--json FILE] [--out FILE.md]``

The failure steps of :mod:`analyse_decisions` (a step whose removal moved more boxes
than the greedy oracle's choice would have), on the same containers, loop seeds and
detection models (development seeds only), for one policy.  Every box such a step moved
that was **not detected** at that step gets:

- **hidden** or **visible**: whether the sensor saw it at that step (at least the
  sensor's ``min_points`` points on it, the loop's own test of visibility);
- **on the chosen box**: whether the ground truth of the state (contact labels) says the
  chosen box supports it (directly or through others); else it was pushed or knocked
  over by a falling neighbour;
- **load seen**: whether the recommended maker's unseen load
  (:func:`prsr.decision.evidence.unseen_load`, its defaults) put at least one unseen box
  on the chosen box;
- **above**, **below**, **beside** or **apart**: where it lay against the chosen box
  (:func:`place`): its bottom at or above the chosen top; its top at or below the
  chosen bottom; overlapping it in height and touching it (within 1 cm); or
  overlapping in height, not touching;
- **phantom on it**: whether a phantom (:func:`prsr.scene.phantoms.phantom_boxes`, its
  defaults, from the step's detected boxes and cloud) overlaps the moved box's true
  axis-aligned box.

So the table says how much of the undetected damage the cloud could have shown (visible
and on the chosen box) and how much no cloud shows (hidden).  It is written between the
``<!-- undetected:start -->`` and ``<!-- undetected:end -->`` markers of ``--out``.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import time

import numpy as np
from _shared import parse_seeds, publish, replace_block, run_note
from analyse_decisions import failure_steps, unloading_runs


def _aabb(box) -> np.ndarray:
    return np.asarray(box.aabb, dtype=float).reshape(2, 3)


def _overlaps(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(a[0] < b[1]) and np.all(b[0] < a[1]))


def undetected_rows(result, cache) -> list[dict]:
    """One row per undetected box moved in a failure step of ``result`` (record_frames)."""
    from prsr.decision.evidence import unseen_load
    from prsr.experiments.unload import _SENSOR
    from prsr.scene.phantoms import phantom_boxes
    from prsr.sim import derive_seed, scan

    rows = []
    steps = failure_steps(result, cache, lambda rec: any(m not in rec.detected for m in rec.moved))
    for rec, boxes, pos, det_index, _, _ in steps:
        undetected = [m for m in rec.moved if m not in rec.detected]
        points, point_box = scan(
            boxes, random_state=derive_seed(result.seed, rec.step, _SENSOR), **cache.scan_options
        )
        detected = [boxes[int(i)] for i in det_index]
        load = unseen_load(detected, points)
        phantoms = [_aabb(p) for p in phantom_boxes(detected, points)]
        truth = cache.truth(boxes)
        c = list(rec.detected).index(rec.chosen)
        chosen = _aabb(boxes[pos[rec.chosen]])
        for m in undetected:
            on = None if truth is None else bool(truth.support[pos[rec.chosen], pos[m]])
            box = _aabb(boxes[pos[m]])
            gap = np.maximum(0.0, np.maximum(box[0] - chosen[1], chosen[0] - box[1]))
            rows.append(
                {
                    "gap": float(np.linalg.norm(gap)),  # m between the axis-aligned boxes
                    "dz": float(box[0, 2] - chosen[1, 2]),  # its bottom above the chosen top
                    "top": float(box[1, 2] - chosen[0, 2]),  # its top above the chosen bottom
                    "over": _overlaps(box[:, :2], chosen[:, :2]),  # their footprints overlap
                    "detected_moved": len(set(rec.moved) & set(rec.detected)),
                    "step": rec.step,
                    "visible": m in rec.visible,
                    "points": int(np.count_nonzero(point_box == pos[m])),
                    "on_chosen": on,
                    "load_seen": bool(load[c] > 0),
                    "phantom": any(_overlaps(box, p) for p in phantoms),
                }
            )
    return rows


#: Where a moved box lies against the chosen box (3 cm of tolerance; "beside" and "apart"
#: overlap it in height, "beside" touching it within 1 cm).
PLACES = ("above", "below", "beside", "apart")


def place(row) -> str:
    if row["dz"] >= -0.03:
        return "above"
    if row["top"] <= 0.03:
        return "below"
    return "beside" if row["gap"] < 0.01 else "apart"


def table(records: list[dict]) -> str:
    count = collections.defaultdict(collections.Counter)
    for r in records:
        for row in r["undetected"]:
            key = (r["detection"], r["policy"], "visible" if row["visible"] else "hidden")
            agg = count[key]
            agg["boxes"] += 1
            agg["on chosen"] += int(row["on_chosen"] is True)
            agg["not on chosen"] += int(row["on_chosen"] is False)
            agg["unlabelled"] += int(row["on_chosen"] is None)
            agg[place(row)] += 1
            agg["load seen"] += int(row["load_seen"])
            agg["phantom"] += int(row["phantom"])
    cols = ("boxes", "on chosen", "not on chosen", "unlabelled", *PLACES, "load seen", "phantom")
    lines = [
        "| detection | policy | seen by the sensor | " + " | ".join(cols) + " |",
        "|---|---|---|" + "---|" * len(cols),
    ]
    for (det, policy, seen), agg in sorted(count.items()):
        cells = " | ".join(str(agg[c]) for c in cols)
        lines.append(f"| {det} | {policy} | {seen} | {cells} |")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="7:6,8:8", help="SEED:CONTAINERS,... (7:6,8:8)")
    parser.add_argument("--policy", default="recommended")
    parser.add_argument("--out", default=None, help="docs page to write the section into")
    parser.add_argument("--json", default=None, help="write the per-run records here")
    parser.add_argument("--from-json", default=None, help="tabulate these records instead")
    args = parser.parse_args(argv)
    if args.from_json:
        with open(args.from_json) as fh:
            saved = json.load(fh)
        body = saved["note"] + "\n\n" + table(saved["records"])
        print(body)
        if args.out:
            replace_block(args.out, "undetected", body)
        return
    t0 = time.perf_counter()
    records = []
    for run in unloading_runs(
        parse_seeds(args.seeds), [args.policy], lambda s: print(s, flush=True)
    ):
        if run is None:
            if args.json:
                with open(args.json, "w") as fh:
                    json.dump({"note": "(partial run)", "records": records}, fh, indent=1)
            continue
        seed, c, _, cache, label, policy, r = run
        rows = undetected_rows(r, cache)
        records.append({"seed": seed, "container": c, "detection": label, "policy": policy,
                        "damage": r.metrics()["damage"], "undetected": rows})  # fmt: skip
        print(f"seed {seed} container {c} {label}: damage {records[-1]['damage']}, {len(rows)} "
              "undetected boxes moved in failure steps", flush=True)  # fmt: skip
    where = ", ".join(f"containers 0 to {k - 1} of seed {s}" for s, k in parse_seeds(args.seeds))
    note = run_note("analyse_undetected.py", sys.argv[1:] if argv is None else argv, where,
                    time.perf_counter() - t0, 1)  # fmt: skip
    body = note + "\n\n" + table(records)
    publish(body, note, records, json_path=args.json, out=args.out, block="undetected")


if __name__ == "__main__":
    main()
