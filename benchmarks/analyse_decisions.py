"""Failure analysis of the unloading policies: why a step moved boxes the oracle would not have.

Run: ``python benchmarks/analyse_decisions.py [--containers 3] [--seed 7] [--out FILE.md]``

Containers ``derive_seed(seed, c, 0)`` of :func:`prsr.unload.container_scenes`
(the development seeds, never the evaluation seed) are unloaded by every policy
of ``--policy`` under perfect and incomplete (rate 0.5) detection with
``record_frames``.  At every step where the policy's removal moved boxes, the
greedy oracle (removal tests of the detected boxes on the true state, as in
:mod:`prsr.unload`) is asked what its choice would have moved; when that is
fewer, the step is a *failure* and each moved box gets one cause:

- **undetected**: the moved box was not detected at that step: the policy could
  not see the load it was taking the support from;
- **label artefact**: the moved box was detected but the ground truth of the
  state (contact labels, :func:`prsr.sim.support_ground_truth`) says the chosen
  box does not support it: it moved without being supported (knocked over by a
  falling neighbour), which the support model was never trained to predict;
- **SUPP missed**: the ground truth says the chosen box directly supports the
  moved box, and the classifier's P[chosen, moved] < 0.5;
- **propagation**: the chosen box supports the moved box only through others
  (transitively) and the policy's estimate of that support was < 0.5: the world
  model did not carry the support through the chain (or the chain ran through
  undetected boxes);
- **supported, estimated**: the support was there and estimated >= 0.5, yet the
  box was chosen (every candidate looked costly);

and per step, **spurious SUPP**: the oracle's box had a classifier P >= 0.5 of
supporting a detected box it does not support (what made the policy avoid it).
The tables are printed and written, with the command, to ``--out``.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import platform
import sys
import time
import warnings

import numpy as np

CAUSES = ("undetected", "label artefact", "SUPP missed", "propagation", "supported, estimated")


def _oracle_cost(boxes, detected_index, sim_options):
    from prsr.sim import removal_test

    heights = np.array([boxes[int(i)].position[2] for i in detected_index])
    best_k, best = -1, math.inf
    for k in np.argsort(-heights, kind="stable"):
        cost = int(removal_test(boxes, remove=int(detected_index[k]), **sim_options).moved.sum())
        if cost < best:
            best_k, best = int(k), cost
        if cost == 0:
            break
    return best_k, best


def analyse_run(result, scene, classifier):
    """Failure steps of one unloading run (``record_frames=True``)."""
    from prsr.classifier import support_probabilities
    from prsr.sim import derive_seed, scan, support_ground_truth
    from prsr.unload import _SENSOR

    opts = scene.options
    sim_options = {
        "container": opts.container,
        "physics": opts.physics,
        "ground_truth": opts.ground_truth,
    }
    rows = []
    for rec, frame in zip(result.steps, result.frames, strict=False):
        if not rec.moved:
            continue
        ids = list(frame)
        boxes = [frame[i] for i in ids]
        pos = {b: k for k, b in enumerate(ids)}
        det_index = np.array([pos[i] for i in rec.detected])
        k_oracle, oracle_cost = _oracle_cost(boxes, det_index, sim_options)
        if oracle_cost >= len(rec.moved):
            continue
        points, _ = scan(
            boxes,
            random_state=derive_seed(result.seed, rec.step, _SENSOR),
            container=opts.container,
            sensor=opts.sensor,
        )
        detected = [boxes[int(i)] for i in det_index]
        P = support_probabilities(detected, points, classifier)
        chosen = pos[rec.chosen]
        c_det = int(np.flatnonzero(det_index == chosen)[0])
        need_truth = any(m in rec.detected for m in rec.moved)
        truth = support_ground_truth(boxes, **sim_options) if need_truth else None
        causes = collections.Counter()
        for m in rec.moved:
            if m not in rec.detected:
                causes["undetected"] += 1
                continue
            mi = pos[m]
            m_det = int(np.flatnonzero(det_index == mi)[0])
            if not truth.support[chosen, mi]:
                causes["label artefact"] += 1
            elif truth.direct is not None and truth.direct[chosen, mi]:
                causes["SUPP missed" if P[c_det, m_det] < 0.5 else "supported, estimated"] += 1
            else:
                causes["propagation" if P[c_det, m_det] < 0.5 else "supported, estimated"] += 1
        spurious = False
        if truth is None:
            truth = support_ground_truth(boxes, **sim_options)
        o = int(det_index[k_oracle])
        for y_det, y in enumerate(det_index):
            if y_det != k_oracle and P[k_oracle, y_det] >= 0.5 and not truth.support[o, int(y)]:
                spurious = True
        rows.append(
            {
                "step": rec.step,
                "moved": len(rec.moved),
                "oracle_moved": oracle_cost,
                "causes": dict(causes),
                "spurious": spurious,
            }
        )
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--containers", type=int, default=3)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--first", type=int, default=0, help="skip the containers before this")
    parser.add_argument("--policy", default="payoff,height,recommended")
    parser.add_argument("--out", default=None, help="write the markdown report here")
    parser.add_argument("--json", default=None, help="write the per-step rows here")
    args = parser.parse_args(argv)
    if args.seed == 1616:
        sys.exit("seed 1616 is the frozen evaluation seed: analyse on development seeds only")

    from prsr.classifier import load_default_classifier
    from prsr.sim import derive_seed
    from prsr.unload import DetectionModel, container_scenes, unload

    classifier = load_default_classifier()
    policies = [p.strip() for p in args.policy.split(",") if p.strip()]
    detections = {"perfect": DetectionModel(), "incomplete (rate 0.5)": DetectionModel(rate=0.5)}
    t0 = time.perf_counter()
    scenes = container_scenes(args.containers, seed=args.seed)
    table, per_step = {}, []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sampler convergence warnings: counted by unload
        for label, det in detections.items():
            for policy in policies:
                agg = collections.Counter()
                for c, scene in enumerate(scenes):
                    if c < args.first:
                        continue
                    loop_seed = derive_seed(args.seed, c, 1)  # as unload_containers
                    r = unload(scene, policy, det, seed=loop_seed, record_frames=True)
                    agg["damage"] += r.metrics()["damage"]
                    agg["move steps"] += sum(1 for s in r.steps if s.moved)
                    for row in analyse_run(r, scene, classifier):
                        agg["failure steps"] += 1
                        agg["boxes moved"] += row["moved"]
                        agg["oracle would move"] += row["oracle_moved"]
                        agg["spurious SUPP"] += int(row["spurious"])
                        for cause, count in row["causes"].items():
                            agg[cause] += count
                        per_step.append({"detection": label, "policy": policy, "container": c})
                        per_step[-1].update(row)
                table[(label, policy)] = agg
                print(label, policy, dict(agg), flush=True)
    seconds = time.perf_counter() - t0
    command = "python benchmarks/analyse_decisions.py " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    lines = [
        "| detection | policy | damage | steps that moved boxes | failure steps | boxes moved "
        "in them | oracle's choice would move | "
        + " | ".join(CAUSES)
        + " | steps with spurious SUPP on the oracle's box |",
        "|---|---|---|---|---|---|---|" + "---|" * len(CAUSES) + "---|",
    ]
    for (label, policy), agg in table.items():
        lines.append(
            f"| {label} | {policy} | {agg['damage']} | {agg['move steps']} | "
            f"{agg['failure steps']} | {agg['boxes moved']} | {agg['oracle would move']} | "
            + " | ".join(str(agg[c]) for c in CAUSES)
            + f" | {agg['spurious SUPP']} |"
        )
    report = "\n".join(lines)
    print(report)
    print(f"{seconds:.0f} s on {platform.node()} ({os.cpu_count()} cores)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(per_step, fh, indent=1)
    if args.out:
        _write(args.out, report, command, args, seconds)


def _write(path, table, command, args, seconds):
    text = open(path).read() if os.path.exists(path) else ""
    start, end = "<!-- analysis:start -->", "<!-- analysis:end -->"
    block = (
        f"{start}\n\nRegenerated by `{command.strip()}` ({seconds / 60:.0f} min; "
        f"containers {args.first} to {args.containers - 1} of seed {args.seed}, loop seeds as "
        "`prsr unload`).\n\n"
        f"{table}\n\n{end}"
    )
    if start in text and end in text:
        text = text[: text.index(start)] + block + text[text.index(end) + len(end) :]
    else:
        text = (text + "\n" if text else "") + block + "\n"
    with open(path, "w") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
