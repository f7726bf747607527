"""Speed of the learning step: pair features, per-pair prediction, training.

Run:  PYTHONPATH=. python benchmarks/bench_learning.py [--data DIR] [--train]

Prints, side by side in one run:
- feature extraction for 35 boxes and 30 000 points: the vectorised DBAF against
  the direct evaluation (one exp per interest point and point, same chunking);
- per-pair prediction time of the default model (and per 5-box ISet);
- with ``--train``: the time to fit the default classifier on a data set
  (``--data``, a folder written by ``prsr simulate``), as ``prsr train`` does.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

import prsr.features as features
from prsr import Box
from prsr.classifier import load_default_classifier, support_probabilities
from prsr.features import ordered_pairs, pair_features


def _best(fn, repeat=7):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times))


def _scene(rng, n_boxes=35, n_points=30_000):
    boxes = [
        Box(
            size=(0.6, 0.4, 0.4) if k % 2 else (0.4, 0.3, 0.3),
            position=(rng.uniform(-1.0, 1.0), rng.uniform(3.0, 6.0), rng.uniform(0.2, 2.0)),
        )
        for k in range(n_boxes)
    ]
    points = rng.uniform([-1.17, 0.5, 0.0], [1.17, 6.0, 2.39], size=(n_points, 3))
    return boxes, points


def bench_features(rng):
    boxes, points = _scene(rng)
    centres = np.array([b.position for b in boxes])
    fast = _best(lambda: pair_features(boxes, points))
    direct = _best(lambda: features._dbaf_direct(centres, points, 1.0, 0.5))
    print("feature extraction, 35 boxes x 30 000 points (min / median of 7 runs)")
    print(
        f"  pair_features (separable DBAF + pairs): {1e3 * fast[0]:7.2f} / {1e3 * fast[1]:7.2f} ms"
    )
    print(
        f"  DBAF direct (6 exp per box-point)     : {1e3 * direct[0]:7.2f} / "
        f"{1e3 * direct[1]:7.2f} ms"
    )
    print(f"  speed-up of the separable form        : {direct[0] / fast[0]:7.1f} x")
    sep = features._dbaf_separable(centres - points.mean(0), points - points.mean(0), 1.0, 0.5)
    ref = features._dbaf_direct(centres - points.mean(0), points - points.mean(0), 1.0, 0.5)
    print(f"  max relative difference               : {np.max(np.abs(sep - ref) / ref):.1e}")
    return fast[0]


def bench_prediction(rng):
    clf = load_default_classifier()
    boxes, points = _scene(rng)
    F = pair_features(boxes, points)
    rows, cols = ordered_pairs(len(boxes))
    X = F[rows, cols]
    batch = _best(lambda: clf.predict_proba(X))
    iset = boxes[:5]
    whole = _best(lambda: support_probabilities(iset, points, clf))
    svc = clf.estimator_.calibrated_classifiers_[0].estimator.named_steps["svc"]
    n_sv = len(svc.support_vectors_)
    print(f"prediction, default model ({n_sv} support vectors)")
    print(f"  predict_proba, {len(X)} pairs at once  : {1e6 * batch[0] / len(X):7.1f} us per pair")
    print(f"  support_probabilities, 5-box ISet     : {1e3 * whole[0]:7.2f} ms (30 000 points)")


def bench_training(data_dir):
    from prsr._commands.train import make_classifier
    from prsr.sim import load_dataset
    from prsr.training import train_support_classifier

    t0 = time.perf_counter()
    scenes = list(load_dataset(data_dir))
    t_load = time.perf_counter() - t0
    t0 = time.perf_counter()
    clf = train_support_classifier(scenes, make_classifier(), num_sets=1, random_state=0)
    t_fit = time.perf_counter() - t0
    meta = clf.metadata_["training"]
    print(
        f"training as `prsr train` does: {len(scenes)} scenes, {meta['num_pairs']} pairs "
        f"({meta['num_supp']} SUPP)"
    )
    print(f"  load the data set                     : {t_load:7.1f} s")
    print(f"  features + grid search + calibration  : {t_fit:7.1f} s  (best {clf.best_params_})")
    X = np.random.default_rng(1).normal(size=(1000, 19)) * 0.5
    same = np.array_equal(clf.predict_proba(X), load_default_classifier().predict_proba(X))
    print(f"  same probabilities as the shipped model: {same}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="data set folder (prsr simulate) for --train")
    parser.add_argument("--train", action="store_true", help="also time training")
    args = parser.parse_args(argv)
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.processor()}")
    rng = np.random.default_rng(0)
    bench_features(rng)
    bench_prediction(rng)
    if args.train:
        bench_training(args.data)


if __name__ == "__main__":
    main()
