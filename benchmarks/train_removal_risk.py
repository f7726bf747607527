"""Training data and the fit of the learned removal risk (:mod:`prsr.learning.removal_risk`).

Run: ``python benchmarks/train_removal_risk.py collect --seed 8128 --containers 30 --jobs 2
--out FILE`` then ``python benchmarks/train_removal_risk.py fit --data FILE --out MODEL``.

``collect`` unloads the containers of ``prsr unload --seed SEED`` (container c:
``derive_seed(seed, c, 0)``, loop seed ``derive_seed(seed, c, 1)``) with the height policy
(``--driver``: another policy of ``prsr unload``, or ``recommended={"risk": true}`` for a
variant of the recommended maker) under perfect and incomplete (rate 0.5) detection,
keeping the true state before every step.  At each step it redoes the loop's scan and
detection (:func:`prsr.experiments.unload.observe`, the same seeds), lets the
recommended maker without physics compute its expected costs C and unseen load u, takes
the candidates the recommended maker would test
(:func:`prsr.decision.recommended.removal_candidates`: the 5 of lowest C, ties to the
highest, and the 5 highest), runs the physics check on the detected boxes for them,
and labels each candidate with the removal test on the *true*
state (boxes of the whole container that move).  One JSON line per candidate, written per
container as it finishes.  ``fit`` trains the Poisson gradient boosting on every row,
prints a container-grouped 5-fold cross-validation (how often the candidate of least
predicted risk moves nothing, against the lowest C plus movers and the highest), and
writes the model file.
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np
from _shared import finished_containers

CANDIDATES = 5  # the physics_candidates of lowest C
HIGHEST = 5  # and the highest detected boxes


def _container(task):
    from prsr.decision.recommended import removal_candidates
    from prsr.experiments.detection import detection_model
    from prsr.experiments.unload import _POLICY, observe
    from prsr.learning.removal_risk import removal_features
    from prsr.policies import recommended
    from prsr.sim import derive_seed, generate_scene, removal_test
    from prsr.sim.detected import DetectedRemovalCheck
    from prsr.unload import unload

    seed, c, detections, driver = task
    policy, _, options = driver.partition("=")
    options = json.loads(options) if options else {}
    warnings.simplefilter("ignore")
    scene = generate_scene(derive_seed(seed, c, 0))
    opts = scene.options
    sim = {"container": opts.container, "physics": opts.physics, "ground_truth": opts.ground_truth}
    maker = recommended(physics=False)
    check = DetectedRemovalCheck(**sim)
    rows = []
    for det in detections:
        model = detection_model(det)
        loop_seed = derive_seed(seed, c, 1)
        r = unload(scene, policy, model, seed=loop_seed, record_frames=True, **options)
        for k in range(len(r.steps)):
            boxes = list(r.frames[k].values())
            points, _, det_index, detected = observe(boxes, opts, model, loop_seed, k)
            P = maker.probabilities(detected, points)
            d = maker.decide(
                P,
                detected,
                points=points,
                random_state=derive_seed(loop_seed, k, _POLICY),
                bounds=opts.container.bounds,
            )
            heights = np.array([b.position[2] for b in detected])
            cand = removal_candidates(np.asarray(d.expected_costs), detected, CANDIDATES, HIGHEST)
            movers = np.full(len(detected), np.nan)
            movers[cand] = check(detected, cand, random_state=derive_seed(loop_seed, k, 7))
            X = removal_features(
                detected,
                points,
                bounds=opts.container.bounds,
                expected_costs=d.expected_costs,
                unseen=d.unseen_load,
                movers=movers,
            )
            for j in cand:
                moved = removal_test(boxes, remove=int(det_index[j]), **sim).moved
                rows.append(
                    {
                        "seed": seed,
                        "container": c,
                        "driver": driver,
                        "detection": det,
                        "step": k,
                        "box": int(j),
                        "height": float(heights[j]),
                        "highest": bool(heights[j] >= heights.max()),
                        "x": [float(v) for v in X[j]],
                        "moved": int(moved.sum()),
                    }
                )
    return rows


def collect(args) -> None:
    done = finished_containers(args.out)
    tasks = [
        (args.seed, c, args.detections.split(","), args.driver)
        for c in range(args.containers)
        if c not in done
    ]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) as ex, open(args.out, "a") as fh:
        for fut in as_completed([ex.submit(_container, t) for t in tasks]):
            rows = fut.result()
            for row in rows:
                fh.write(json.dumps(row) + "\n")
            fh.flush()
            print(
                f"container {rows[0]['container']} done: {len(rows)} rows, "
                f"{time.perf_counter() - t0:.0f} s",
                flush=True,
            )


def _load(paths):
    rows = []
    for path in paths.split(","):
        with gzip.open(path, "rt") if path.endswith(".gz") else open(path) as fh:
            rows += [json.loads(line) for line in fh if line.strip()]
    X = np.array([r["x"] for r in rows])
    y = np.array([r["moved"] for r in rows], dtype=float)
    return rows, X, y


def _step_choices(rows, score):
    """Per step: the moved count of the candidate of least score (ties: the highest)."""
    steps: dict = {}
    for r, s in zip(rows, score, strict=True):
        key = (r["seed"], r["container"], r.get("driver"), r["detection"], r["step"])
        steps.setdefault(key, []).append((s, -r["height"], r["moved"]))
    return {key: min(v)[2] for key, v in steps.items()}


def fit(args) -> None:
    from sklearn.model_selection import GroupKFold

    from prsr.learning.removal_risk import RISK_FEATURES, fit_removal_risk

    rows, X, y = _load(args.data)
    groups = np.array([f"{r['seed']}:{r['container']}" for r in rows])
    print(f"{len(rows)} candidates, {len(set(groups))} containers, mean moved {y.mean():.3f}")
    pred = np.zeros(len(y))
    for train, test in GroupKFold(5).split(X, y, groups):
        pred[test] = fit_removal_risk(X[train], y[train], random_state=0).predict(X[test])
    C = X[:, RISK_FEATURES.index("expected_cost")]
    m = np.nan_to_num(X[:, RISK_FEATURES.index("check_movers")], nan=np.inf)
    rules = {
        "learned risk (held-out folds)": pred,
        "C + movers (the shipped score)": np.where(np.isfinite(m), C + m, np.inf),
        "highest": -np.array([r["height"] for r in rows]),
        "oracle (true moved)": y,
    }
    for det in sorted({r["detection"] for r in rows}):
        keep = np.array([r["detection"] == det for r in rows])
        sub = [r for r, k in zip(rows, keep, strict=True) if k]
        print(f"{det}: {len(_step_choices(sub, y[keep]))} steps")
        for label, score in rules.items():
            moved = np.array(list(_step_choices(sub, score[keep]).values()))
            print(
                f"  {label:>50}: moved per step {moved.mean():.3f}, "
                f"steps moving nothing {np.mean(moved == 0):.3f}"
            )
    if args.out:
        from prsr.learning.removal_risk import save_removal_risk

        model = fit_removal_risk(X, y, random_state=0)
        save_removal_risk(model, args.out, metadata={"data": args.data, "rows": len(rows)})
        print(f"wrote {args.out}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    c = sub.add_parser("collect")
    c.add_argument("--seed", type=int, required=True)
    c.add_argument("--containers", type=int, default=30)
    c.add_argument("--jobs", type=int, default=1)
    c.add_argument("--detections", default="perfect,incomplete")
    c.add_argument("--driver", default="height", help="the policy whose steps are labelled")
    c.add_argument("--out", required=True)
    f = sub.add_parser("fit")
    f.add_argument(
        "--data", required=True, help="JSON lines of collect (.gz read as gzip), comma-separated"
    )
    f.add_argument("--out", help="write the model file here")
    args = ap.parse_args(argv)
    {"collect": collect, "fit": fit}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
