"""Speed of prsr.sim per 35-box scene, and the measured noise of its ground-truth labels.

    python benchmarks/bench_sim.py [--scenes 4] [--workers 2] [--label-study 0]

Part 1 (speed): for the same 35-box scenes, seconds per scene spent generating the
stack (layout and settling), sensing (ray casting, noise) and labelling (removal
tests), on one core; then the whole ``generate_scene`` on one core and through a
process pool, side by side, with the ratio.  Also the ground truth with and without
``early_stop`` (time and label agreement).

Part 2 (``--label-study N``): on N scenes, how the labels change with the removal-test
duration T, the thresholds and tiny perturbations of the settled poses, and the
fraction of non-transitive support chains in the ground truth.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import time

import numpy as np

from prsr._validation import check_random_state
from prsr.exceptions import SimulationError
from prsr.sim import generate_scene, nontransitive_fraction
from prsr.sim._options import make_options
from prsr.sim.dataset import default_executor
from prsr.sim.physics import _ground_truth, _removal, _settle
from prsr.sim.scene import derive_seed, draw_layout
from prsr.sim.sensor import _scan

BOXES = {"min_boxes": 35, "max_boxes": 35}


def _cpu() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return platform.processor() or "unknown"


def _machine() -> str:
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    return f"{_cpu()}, {os.cpu_count()} cores, load average {load}"


def _clock() -> np.ndarray:
    """(wall, CPU) seconds: CPU time of this process is what a shared machine cannot inflate."""
    return np.array([time.perf_counter(), time.process_time()])


def _phases(seed: int, opts) -> dict:
    """(wall, CPU) seconds of each phase of generate_scene; rejected draws count as generation."""
    generate = np.zeros(2)
    for attempt in range(opts.layout.max_attempts):
        t0 = _clock()
        rng = check_random_state(derive_seed(seed, attempt, 0))
        boxes = draw_layout(rng, opts.container, opts.layout)
        settled = _settle(boxes, opts)
        t1 = _clock()
        generate += t1 - t0
        if settled.outside.size:
            continue
        try:
            gt = _ground_truth(settled.boxes, opts)
        except SimulationError:
            generate += _clock() - t1
            continue
        t2 = _clock()
        _scan(settled.boxes, opts.container, opts.sensor, check_random_state(0))
        t3 = _clock()
        full = _ground_truth(settled.boxes, make_options({"early_stop": False, **BOXES}))
        t4 = _clock()
        return {
            "generate": generate,
            "sense": t3 - t2,
            "truth": t2 - t1,
            "truth_full": t4 - t3,
            "agree": float(np.mean(gt.support == full.support)),
            "attempts": attempt + 1,
        }
    raise SimulationError(f"seed {seed}: no valid scene")


def speed(num_scenes: int, workers: int) -> None:
    opts = make_options(BOXES)
    print(f"machine: {_machine()}")
    print(f"{num_scenes} scenes of 35 boxes, default options (sensor {opts.sensor.resolution})")
    rows = [_phases(s, opts) for s in range(num_scenes)]
    mean = {k: np.mean([r[k] for r in rows], axis=0) for k in rows[0]}
    print("\none core, seconds per scene        wall      CPU")
    labels = {
        "generate": "generate (layout+settle)",
        "sense": "sense (160x120 rays+noise)",
        "truth": "ground truth (early_stop)",
        "truth_full": "ground truth (full T)",
    }
    for key, label in labels.items():
        print(f"{label:>28} {mean[key][0]:8.3f} {mean[key][1]:8.3f}")
    print(
        f"{mean['attempts']:.2f} draws per scene (rejected draws counted in generate); early_stop"
        f" speed-up x{mean['truth_full'][1] / mean['truth'][1]:.2f} (CPU), labels agree on "
        f"{100 * mean['agree']:.2f}% of pairs"
    )

    seeds = list(range(100, 100 + 2 * num_scenes))
    t0 = _clock()
    for s in seeds:
        generate_scene(s, **BOXES)
    serial = (_clock() - t0) / len(seeds)
    with default_executor(workers) as pool:
        list(pool.map(_warm, range(workers)))  # start the workers before timing
        t0 = time.perf_counter()
        cpu = sum(pool.map(_scene, seeds))
        pooled = (time.perf_counter() - t0) / len(seeds)
    print(f"\nwhole generate_scene over {len(seeds)} scenes, seconds per scene")
    print(
        f"{'one core wall':>14} {'(CPU)':>8} {'pool of ' + str(workers) + ' wall':>16} "
        f"{'(CPU)':>8} {'speed-up (wall)':>16}"
    )
    print(
        f"{serial[0]:14.3f} {serial[1]:8.3f} {pooled:16.3f} {cpu / len(seeds):8.3f} "
        f"{serial[0] / pooled:16.2f}"
    )
    print(f"machine after: load average {', '.join(f'{v:.2f}' for v in os.getloadavg())}")


def _warm(_):
    return os.getpid()


def _scene(seed):
    start = time.process_time()
    generate_scene(seed, **BOXES)
    return time.process_time() - start


def label_study(num_scenes: int) -> None:
    """How stable the removal-test labels are (the label noise of the ground truth)."""
    print(f"\nlabel study over {num_scenes} scenes of 30-40 boxes (default options)", flush=True)
    # the reference passed its control test; variants skip theirs (a 2 s control sees creep)
    base = make_options({"early_stop": False})
    variants = {
        "T = 2 s": {"duration": 2.0},
        "T = 0.5 s": {"duration": 0.5},
        "thresholds 1 cm / 2.5 deg": {"position_threshold": 0.01, "rotation_threshold": 2.5},
        "thresholds 4 cm / 10 deg": {"position_threshold": 0.04, "rotation_threshold": 10.0},
        "early_stop (default)": {"early_stop": True},
        "poses jittered 1 mm": {},
    }
    diffs = {k: 0 for k in variants}
    positives, nontrans, pairs, creep = [], [], 0, []
    rejected, fell = [], 0
    for s in range(num_scenes):
        scene = generate_scene(1000 + s)
        rejected.extend(scene.diagnostics["rejected"])
        fell += scene.diagnostics["fell_out"]
        boxes = list(scene.boxes)
        ref = _ground_truth(boxes, base).support
        off = ~np.eye(len(boxes), dtype=bool)
        pairs += int(off.sum())
        positives.append(ref[off].mean())
        nontrans.append(nontransitive_fraction(ref))
        line = []
        for name, change in variants.items():
            opts = make_options({"early_stop": False, "control_test": False, **change})
            test_boxes = boxes
            if name.startswith("poses"):
                rng = check_random_state(s)
                test_boxes = [
                    b.moved(position=np.asarray(b.position) + np.r_[rng.normal(0, 1e-3, 2), 5e-4])
                    for b in boxes
                ]
            d = int((_ground_truth(test_boxes, opts).support != ref)[off].sum())
            diffs[name] += d
            line.append(d)
        two = _removal(
            boxes, (), make_options({"duration": 2.0}), until_settled=False, early_stop=False
        )
        creep.append((two.displacement.max(), two.rotation.max()))
        print(
            f"scene {s}: n={len(boxes)}, {int(ref[off].sum())} SUPP, changed {line}, "
            f"non-transitive {100 * nontrans[-1]:.1f}%",
            flush=True,
        )
    control = sum("control test failed" in r for r in rejected)
    print(
        f"draws rejected: {len(rejected)} ({control} by the control test, "
        f"{len(rejected) - control} by boxes outside); {fell} boxes fell out of the door"
    )
    print(
        f"{pairs} ordered pairs, {100 * np.mean(positives):.1f}% labelled SUPP "
        "(reference: T = 1 s, 2 cm / 5 deg, full duration)"
    )
    print(f"{'variant':>28} {'labels changed':>15}")
    for name, d in diffs.items():
        print(f"{name:>28} {d:8d} of {pairs} ({100 * d / pairs:.2f}%)")
    creep = np.array(creep)
    print(
        f"control test over 2 s (nothing removed): largest motion {100 * creep[:, 0].max():.2f} "
        f"cm, {creep[:, 1].max():.2f} deg (median over scenes {100 * np.median(creep[:, 0]):.2f}"
        f" cm, {np.median(creep[:, 1]):.2f} deg)"
    )
    print(
        f"non-transitive chains i->j->k without i->k: mean {100 * np.nanmean(nontrans):.1f}% "
        f"per scene (min {100 * np.nanmin(nontrans):.1f}%, max {100 * np.nanmax(nontrans):.1f}%)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=4, help="scenes timed per phase")
    parser.add_argument("--workers", type=int, default=2, help="processes in the pool")
    parser.add_argument(
        "--label-study",
        type=int,
        default=0,
        metavar="N",
        help="also measure label noise on N scenes",
    )
    parser.add_argument("--no-speed", action="store_true", help="skip the speed part")
    args = parser.parse_args()
    if not args.no_speed:
        speed(args.scenes, args.workers)
    if args.label_study:
        label_study(args.label_study)


if __name__ == "__main__":
    main()
