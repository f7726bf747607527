"""Failure analysis of the unloading policies: why a step moved boxes the oracle would not have.

Run: ``python benchmarks/analyse_decisions.py [--seeds 7:6,8:8] [--json FILE] [--out FILE.md]``
or, to aggregate runs made separately: ``python benchmarks/analyse_decisions.py
--from-json A.json B.json --out FILE.md``.

The containers of ``prsr unload --seed SEED --containers N`` for every ``SEED:N`` of
``--seeds`` (development seeds only: the evaluation seeds 1616 and 5150 are refused)
are unloaded by every policy of ``--policy`` under perfect and incomplete (rate 0.5)
detection with ``record_frames``, each with the loop seed of ``prsr unload``.  At
every step where the policy's removal moved boxes, the greedy oracle (removal tests
of the detected boxes on the true state, as in :mod:`prsr.experiments.unload`) is
asked what its choice would have moved; when that is fewer, the step is a *failure*
and each moved box gets one cause:

- **undetected**: the moved box was not detected at that step: the policy could
  not see the load it was taking the support from;
- **label artefact**: the moved box was detected but the ground truth of the
  state (contact labels, :func:`prsr.sim.support_ground_truth`) says the chosen
  box does not support it: it moved without being supported (knocked over by a
  falling neighbour), which the support model was never trained to predict;
- **SUPP missed**: the ground truth says the chosen box directly supports the
  moved box, and the classifier's P[chosen, moved] < 0.5;
- **propagation**: the chosen box supports the moved box only through others
  (transitively) and the classifier's P[chosen, moved] < 0.5: the support runs
  along a chain, which the world model has to carry (or the chain ran through
  undetected boxes);
- **supported, estimated**: the support was there and estimated >= 0.5, yet the
  box was chosen (every candidate looked costly);
- **unlabelled**: the moved box was detected but the state has no ground truth (its
  control test moved: a box was still settling, so the contact labels refuse it);

and per step, **spurious SUPP**: the oracle's box had a classifier P >= 0.5 of
supporting a detected box it does not support (what made the policy avoid it).

The policies share states: every policy starts from the same container with the
same detections (common random numbers), and two policies that chose alike reach
the same state.  The oracle's answer, the ground truth and the classifier's P of a
state are computed once per state (:class:`StateCache`).  The tables, aggregated
per detection model over every container, are printed and written, with the
command, the run time and the load, between the ``<!-- analysis:start -->`` and
``<!-- analysis:end -->`` markers of ``--out``.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import sys
import time
import warnings

import numpy as np
from _shared import parse_seeds, publish, run_note

CAUSES = (
    "undetected",
    "label artefact",
    "SUPP missed",
    "propagation",
    "supported, estimated",
    "unlabelled",
)
DETECTIONS = {"perfect": {}, "incomplete (rate 0.5)": {"rate": 0.5}}


def state_key(boxes, detected_index=()) -> bytes:
    """The true state (every box's pose and size) and the detected set, as bytes."""
    data = [np.concatenate([b.position, b.orientation, b.size]) for b in boxes]
    rounded = np.round(np.asarray(data, dtype=np.float64), 9)
    return rounded.tobytes() + np.asarray(detected_index, dtype=np.int64).tobytes()


class StateCache:
    """Oracle answers, ground truths and classifier probabilities, one per state."""

    def __init__(self, sim_options, scan_options, classifier):
        self.sim_options, self.scan_options = sim_options, scan_options
        self.classifier = classifier
        self._oracle, self._truth, self._P = {}, {}, {}
        self.hits = collections.Counter()

    def oracle(self, boxes, detected_index):
        """(position in the detected set, boxes moved) of the oracle's choice."""
        from prsr.sim import removal_test

        key = state_key(boxes, detected_index)
        if key in self._oracle:
            self.hits["oracle"] += 1
            return self._oracle[key]
        heights = np.array([boxes[int(i)].position[2] for i in detected_index])
        best_k, best = -1, math.inf
        for k in np.argsort(-heights, kind="stable"):
            removal = removal_test(boxes, remove=int(detected_index[k]), **self.sim_options)
            cost = int(removal.moved.sum())
            if cost < best:
                best_k, best = int(k), cost
            if cost == 0:
                break
        self._oracle[key] = (best_k, best)
        return best_k, best

    def truth(self, boxes):
        """The state's ground truth, or None where it is not at rest (no labels)."""
        from prsr.exceptions import SimulationError
        from prsr.sim import support_ground_truth

        key = state_key(boxes)
        if key not in self._truth:
            try:
                self._truth[key] = support_ground_truth(boxes, **self.sim_options)
            except SimulationError:
                self._truth[key] = None
        else:
            self.hits["truth"] += 1
        return self._truth[key]

    def probabilities(self, boxes, detected_index, scan_seed):
        from prsr.learning.probabilities import support_probabilities
        from prsr.sim import scan

        key = state_key(boxes, detected_index) + int(scan_seed).to_bytes(8, "little")
        if key not in self._P:
            points, _ = scan(boxes, random_state=scan_seed, **self.scan_options)
            detected = [boxes[int(i)] for i in detected_index]
            self._P[key] = support_probabilities(detected, points, self.classifier)
        else:
            self.hits["P"] += 1
        return self._P[key]


def classify(moved, chosen, detected, truth, P, pos) -> collections.Counter:
    """The cause of every moved box of one failure step (ids as in :class:`StepRecord`).

    ``detected``: ids of the detected boxes, in the order of ``P``'s rows; ``pos``:
    id -> index in the state's boxes (the ground truth's order); ``truth`` None: the
    state has no labels.
    """
    causes = collections.Counter()
    d_of = {b: k for k, b in enumerate(detected)}
    for m in moved:
        if m not in d_of:
            causes["undetected"] += 1
        elif truth is None:
            causes["unlabelled"] += 1
        elif not truth.support[pos[chosen], pos[m]]:
            causes["label artefact"] += 1
        elif P[d_of[chosen], d_of[m]] >= 0.5:
            causes["supported, estimated"] += 1
        elif truth.direct is not None and truth.direct[pos[chosen], pos[m]]:
            causes["SUPP missed"] += 1
        else:
            causes["propagation"] += 1
    return causes


def failure_steps(result, cache, keep=lambda rec: bool(rec.moved)):
    """The failure steps of one unloading run (``record_frames=True``) among the steps
    ``keep`` selects: (step record, the state's boxes, id -> index in them, indices of
    the detected boxes, the oracle's choice among them, what it moves)."""
    for rec, frame in zip(result.steps, result.frames, strict=False):
        if not keep(rec):
            continue
        ids = list(frame)
        boxes = [frame[i] for i in ids]
        pos = {b: k for k, b in enumerate(ids)}
        det_index = np.array([pos[i] for i in rec.detected])
        k_oracle, oracle_cost = cache.oracle(boxes, det_index)
        if oracle_cost < len(rec.moved):
            yield rec, boxes, pos, det_index, k_oracle, oracle_cost


def analyse_run(result, cache) -> list[dict]:
    """Failure steps of one unloading run (``record_frames=True``)."""
    from prsr.experiments.unload import _SENSOR
    from prsr.sim import derive_seed

    rows = []
    for rec, boxes, pos, det_index, k_oracle, oracle_cost in failure_steps(result, cache):
        P = cache.probabilities(boxes, det_index, derive_seed(result.seed, rec.step, _SENSOR))
        truth = cache.truth(boxes)
        causes = classify(rec.moved, rec.chosen, rec.detected, truth, P, pos)
        o = int(det_index[k_oracle])
        spurious = truth is not None and any(
            y_det != k_oracle and P[k_oracle, y_det] >= 0.5 and not truth.support[o, int(y)]
            for y_det, y in enumerate(det_index)
        )
        rows.append(
            {
                "step": rec.step,
                "moved": len(rec.moved),
                "oracle_moved": oracle_cost,
                "causes": dict(causes),
                "spurious": bool(spurious),
                "labelled": truth is not None,
            }
        )
    return rows


def aggregate(records: list[dict]) -> dict:
    """Counts per (detection, policy) over the per-run records of :func:`run_all`."""
    table = {}
    for r in records:
        agg = table.setdefault((r["detection"], r["policy"]), collections.Counter())
        agg["containers"] += 1
        agg["damage"] += r["damage"]
        agg["move steps"] += r["move_steps"]
        for row in r["failures"]:
            agg["failure steps"] += 1
            agg["boxes moved"] += row["moved"]
            agg["oracle would move"] += row["oracle_moved"]
            agg["spurious SUPP"] += int(row["spurious"])
            for cause, count in row["causes"].items():
                agg[cause] += count
    return table


def format_table(table: dict) -> str:
    lines = [
        "| detection | policy | containers | damage | steps that moved boxes | failure steps | "
        "boxes moved in them | oracle's choice would move | "
        + " | ".join(CAUSES)
        + " | steps with spurious SUPP on the oracle's box |",
        "|---|---|---|---|---|---|---|---|" + "---|" * len(CAUSES) + "---|",
    ]
    for (label, policy), agg in table.items():
        lines.append(
            f"| {label} | {policy} | {agg['containers']} | {agg['damage']} | "
            f"{agg['move steps']} | {agg['failure steps']} | {agg['boxes moved']} | "
            f"{agg['oracle would move']} | "
            + " | ".join(str(agg[c]) for c in CAUSES)
            + f" | {agg['spurious SUPP']} |"
        )
    return "\n".join(lines)


def shares(table: dict) -> str:
    """One sentence per detection: the share of failure-step boxes of each cause."""
    out = []
    for det in dict.fromkeys(label for label, _ in table):
        parts = []
        for (label, policy), agg in table.items():
            if label != det:
                continue
            total = agg["boxes moved"]
            if total:
                counted = ", ".join(f"{agg[c]} {c}" for c in CAUSES if agg[c])
                parts.append(f"{policy} {total} ({counted})")
            else:
                parts.append(f"{policy} none")
        out.append(f"- {det}: boxes moved in failure steps: " + "; ".join(parts) + ".")
    return "\n".join(out)


def damage_per_container(records: list[dict]) -> str:
    rows = collections.defaultdict(list)
    for r in records:
        rows[(r["detection"], r["policy"])].append(r["damage"])
    return "\n".join(
        f"- {det}, {policy}: {', '.join(map(str, d))} (mean {np.mean(d):.2f})"
        for (det, policy), d in rows.items()
    )


def unloading_runs(seeds, policies, progress=print):
    """Every container of ``seeds`` unloaded by every policy under every detection model
    of :data:`DETECTIONS`, with the loop seed of ``prsr unload`` and ``record_frames``:
    yields (seed, container index, scene, its :class:`StateCache`, detection label,
    policy, result), then None after each container's runs (time and cache hits are
    reported through ``progress``)."""
    from prsr.exceptions import ConvergenceWarning, SimulationError
    from prsr.experiments.detection import DetectionModel
    from prsr.experiments.study import container_scenes
    from prsr.experiments.unload import unload
    from prsr.learning.model_file import load_default_classifier
    from prsr.sim import derive_seed

    classifier = load_default_classifier()
    for seed, count in seeds:
        scenes = container_scenes(count, random_state=seed)
        for c, scene in enumerate(scenes):
            t0 = time.perf_counter()
            opts = scene.options
            cache = StateCache(
                {
                    "container": opts.container,
                    "physics": opts.physics,
                    "ground_truth": opts.ground_truth,
                },
                {"container": opts.container, "sensor": opts.sensor},
                classifier,
            )
            loop_seed = derive_seed(seed, c, 1)  # as unload_containers
            for label, params in DETECTIONS.items():
                for policy in policies:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", ConvergenceWarning)  # counted by unload
                        try:
                            r = unload(
                                scene,
                                policy,
                                DetectionModel(**params),
                                random_state=loop_seed,
                                record_frames=True,
                            )
                        except SimulationError as exc:
                            progress(f"seed {seed} container {c} {label} {policy}: failed ({exc})")
                            continue
                    yield seed, c, scene, cache, label, policy, r
            progress(
                f"seed {seed} container {c} ({len(scene.boxes)} boxes): "
                f"{time.perf_counter() - t0:.0f} s, cache hits {dict(cache.hits)}"
            )
            yield None


def run_all(*, seeds, policies, progress=print, save=None) -> list[dict]:
    """Unload and analyse every container of ``seeds`` with every policy and detection.

    ``save``, when given, is called with the records after every container (so that
    a long run that stops keeps what it did)."""
    records = []
    for run in unloading_runs(seeds, policies, progress):
        if run is None:
            if save is not None:
                save(records)
            continue
        seed, c, scene, cache, label, policy, r = run
        records.append(
            {
                "seed": seed,
                "container": c,
                "boxes": len(scene.boxes),
                "detection": label,
                "policy": policy,
                "damage": r.metrics()["damage"],
                "move_steps": sum(1 for s in r.steps if s.moved),
                "failures": analyse_run(r, cache),
            }
        )
    return records


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="7:6,8:8", help="SEED:CONTAINERS,... (7:6,8:8)")
    parser.add_argument("--policy", default="payoff,height,recommended")
    parser.add_argument("--out", default=None, help="docs page to write the section into")
    parser.add_argument("--json", default=None, help="write the per-run records here")
    parser.add_argument(
        "--from-json", nargs="+", default=None, help="aggregate these records instead of running"
    )
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    if args.from_json:
        records, notes = [], []
        for path in args.from_json:
            with open(path) as fh:
                saved = json.load(fh)
            records += saved["records"]
            notes.append(saved["note"])
        note = "Runs: " + " ".join(notes)
    else:
        seeds = parse_seeds(args.seeds)
        policies = [p.strip() for p in args.policy.split(",") if p.strip()]

        def save(records):
            if args.json:
                with open(args.json, "w") as fh:
                    json.dump({"note": "(partial run)", "records": records}, fh, indent=1)

        records = run_all(
            seeds=seeds, policies=policies, progress=lambda s: print(s, flush=True), save=save
        )
        seconds = time.perf_counter() - t0
        where = ", ".join(f"containers 0 to {n - 1} of seed {s}" for s, n in seeds)
        note = run_note(
            "analyse_decisions.py", sys.argv[1:] if argv is None else argv, where, seconds, 1
        )
    table = aggregate(records)
    body = "\n\n".join(
        [
            note,
            format_table(table),
            shares(table),
            "Damage per container (boxes knocked over):\n\n" + damage_per_container(records),
        ]
    )
    publish(body, note, records, json_path=args.json, out=args.out, block="analysis")


if __name__ == "__main__":
    main()
