"""Fit the removal-risk model of the recommended decision maker from removal tests.

Run: ``python benchmarks/fit_removal_risk.py [--seed 20] [--containers 12] [--jobs 2]``

Training data (never the evaluation seed 1616, nor the development seeds 7 and 8):
containers ``derive_seed(seed, c, 0)`` are unloaded by the recommended maker without
the risk model, under perfect and incomplete (rate 0.5) detection.  At every step
the ``--candidates`` detected boxes of lowest cost (ties: the highest) are removal-tested
on the true state (:func:`prsr.sim.removal_test`), and each gets the features
of :func:`prsr.recommended.removal_features` (detected boxes and cloud only) and the
label "its removal moved at least one box".  A logistic regression on standardised
features is fitted and written to ``prsr/data/removal_risk.json``, with its
cross-validated (by container) log-loss and how often, per step, the candidate it
ranks first moved nothing, beside the same for "lowest cost, then highest" and for
"highest first".
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "prsr" / "data" / "removal_risk.json"


def _container(task):
    from prsr.recommended import RecommendedDecisionMaker, removal_features
    from prsr.sim import derive_seed, generate_scene, removal_test, scan
    from prsr.unload import _SENSOR, DetectionModel, unload

    seed, c, rate, k_cand = task
    warnings.simplefilter("ignore")
    scene = generate_scene(derive_seed(seed, c, 0))
    opts = scene.options
    sim = {"container": opts.container, "physics": opts.physics, "ground_truth": opts.ground_truth}
    loop_seed = derive_seed(seed, c, 1)
    r = unload(scene, "recommended", DetectionModel(rate=rate), seed=loop_seed, record_frames=True)
    maker = RecommendedDecisionMaker(num_samples=500)
    rows = []
    for rec, frame in zip(r.steps, r.frames, strict=False):
        ids = list(frame)
        boxes = [frame[i] for i in ids]
        pos = {b: k for k, b in enumerate(ids)}
        det = [pos[i] for i in rec.detected]
        points, _ = scan(
            boxes,
            random_state=derive_seed(loop_seed, rec.step, _SENSOR),
            container=opts.container,
            sensor=opts.sensor,
        )
        detected = [boxes[i] for i in det]
        P = maker.probabilities(detected, points)
        d = maker.decide(P, detected, points=points, random_state=0, bounds=opts.container.bounds)
        X = removal_features(
            detected, points, d.P, d.expected_costs, d.unseen_load, bounds=opts.container.bounds
        )
        z = np.array([b.position[2] for b in detected])
        order = np.lexsort((-z, np.round(d.expected_costs, 2)))[:k_cand]
        highest = int(np.argmax(z))
        cand = list(order) + ([highest] if highest not in order else [])
        for k in cand:
            moved = int(removal_test(boxes, remove=det[k], **sim).moved.sum())
            rows.append(
                {
                    "container": c,
                    "rate": rate,
                    "step": rec.step,
                    "k": int(k),
                    "highest": bool(k == highest),
                    "first": bool(k == order[0]),
                    "x": X[k].tolist(),
                    "moved": moved,
                }
            )
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=20)
    parser.add_argument("--containers", type=int, default=12)
    parser.add_argument("--candidates", type=int, default=6)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--data", default=None, help="cache of the removal tests (json)")
    parser.add_argument("--out", default=str(OUT))
    args = parser.parse_args(argv)
    if args.seed in (1616, 7, 8):
        sys.exit("seeds 1616 (evaluation), 7 and 8 (development) are not for training")

    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import GroupKFold, cross_val_predict
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    from prsr.recommended import FEATURES

    t0 = time.perf_counter()
    if args.data and os.path.exists(args.data):
        rows = json.load(open(args.data))
    else:
        tasks = [
            (args.seed, c, rate, args.candidates)
            for c in range(args.containers)
            for rate in (1.0, 0.5)
        ]
        with ProcessPoolExecutor(args.jobs) as ex:
            rows = [row for part in ex.map(_container, tasks) for row in part]
        if args.data:
            json.dump(rows, open(args.data, "w"))
    seconds = time.perf_counter() - t0
    X = np.array([r["x"] for r in rows])
    y = np.array([r["moved"] > 0 for r in rows])
    groups = np.array([r["container"] for r in rows])
    model = make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=1000))
    cv = cross_val_predict(
        model, X, y, groups=groups, cv=GroupKFold(n_splits=4), method="predict_proba"
    )[:, 1]
    logloss = float(-np.mean(y * np.log(cv + 1e-12) + (~y) * np.log(1 - cv + 1e-12)))
    base = float(y.mean())
    base_loss = float(-(base * np.log(base) + (1 - base) * np.log(1 - base)))
    # per step: does the first-ranked candidate move nothing?
    steps = {}
    for r, p in zip(rows, cv, strict=True):
        steps.setdefault((r["container"], r["rate"], r["step"]), []).append((p, r))
    safe = {"risk model": 0, "lowest cost, then highest": 0, "highest": 0}
    for cands in steps.values():
        best = min(cands, key=lambda t: (round(t[0], 2), t[1]["x"][2]))  # ties: the highest
        safe["risk model"] += best[1]["moved"] == 0
        safe["lowest cost, then highest"] += next(r for _, r in cands if r["first"])["moved"] == 0
        safe["highest"] += next(r for _, r in cands if r["highest"])["moved"] == 0
    model.fit(X, y)
    scaler, logit = model[0], model[1]
    result = {
        "model": "logistic regression on standardised features: P(removal moves >= 1 box)",
        "features": list(FEATURES),
        "mean": scaler.mean_.tolist(),
        "scale": scaler.scale_.tolist(),
        "coef": logit.coef_[0].tolist(),
        "intercept": float(logit.intercept_[0]),
        "training": {
            "command": "python benchmarks/fit_removal_risk.py "
            + " ".join(argv if argv is not None else sys.argv[1:]),
            "seed": args.seed,
            "containers": args.containers,
            "candidates_per_step": args.candidates,
            "samples": len(rows),
            "positives": int(y.sum()),
            "steps": len(steps),
            "cv_log_loss": round(logloss, 4),
            "base_log_loss": round(base_loss, 4),
            "steps_first_choice_moved_nothing": {k: int(v) for k, v in safe.items()},
        },
    }
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result["training"], indent=1))
    for name, c in zip(FEATURES, result["coef"], strict=True):
        print(f"  {name:>16} {c:+.3f}")
    print(f"{seconds:.0f} s for the removal tests on {platform.node()} ({os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
