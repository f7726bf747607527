"""Speed of prsr.sim per 35-box scene, and the measured noise of its ground-truth labels.

    python benchmarks/bench_sim.py [--scenes 4] [--workers 2] [--label-study 0] [--label-rules 0]

Part 1 (speed): for the same 35-box scenes, seconds per scene spent generating the
stack (layout and settling), sensing (ray casting, noise) and labelling (removal
tests), on one core; then the whole ``generate_scene`` on one core and through a
process pool, side by side, with the ratio.  Also the ground truth with and without
``early_stop`` (time and label agreement).

Part 2 (``--label-study N``): on N scenes, how the labels change with the removal-test
duration T, the thresholds and tiny perturbations of the settled poses, and the
fraction of non-transitive support chains in the ground truth.

Part 3 (``--label-rules N``): the labelling rules (``labeller="removal"`` and
``"contact"``) on the same N settled scenes (seeds 2000...): non-transitive chains,
mutual edges, edges whose supported box lies wholly below its supporter, the fewest
edges per box, CPU seconds; the causes of the removal rule's extra edges; and both
rules on the hand-built cases of ``prsr.sim._cases`` next to a person's labels.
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
from prsr.sim import GroundTruthOptions, generate_scene, nontransitive_fraction
from prsr.sim._options import make_options
from prsr.sim.dataset import default_executor
from prsr.sim.labels import label_boxes
from prsr.sim.physics import run_removal, settle_boxes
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
        settled = settle_boxes(boxes, opts)
        t1 = _clock()
        generate += t1 - t0
        if settled.outside.size:
            continue
        try:
            gt = label_boxes(settled.boxes, opts)
        except SimulationError:
            generate += _clock() - t1
            continue
        t2 = _clock()
        _scan(settled.boxes, opts.container, opts.sensor, check_random_state(0))
        t3 = _clock()
        full = label_boxes(
            settled.boxes,
            make_options({"early_stop": False, "labeller": opts.ground_truth.labeller, **BOXES}),
        )
        t4 = _clock()
        other = "contact" if opts.ground_truth.labeller == "removal" else "removal"
        label_boxes(settled.boxes, make_options({"labeller": other, **BOXES}))
        t5 = _clock()
        return {
            "generate": generate,
            "sense": t3 - t2,
            "truth": t2 - t1,
            "truth_full": t4 - t3,
            "truth_other": t5 - t4,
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
    print("\none core, seconds per scene                 wall      CPU")
    rule = opts.ground_truth.labeller
    other = "contact" if rule == "removal" else "removal"
    labels = {
        "generate": "generate (layout+settle)",
        "sense": "sense (160x120 rays+noise)",
        "truth": f"ground truth ({rule}, early_stop)",
        "truth_full": f"ground truth ({rule}, full T)",
        "truth_other": f"ground truth ({other})",
    }
    for key, label in labels.items():
        print(f"{label:>37} {mean[key][0]:8.3f} {mean[key][1]:8.3f}")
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
    # the removal rule's noise (the contact rule's is measured by label_rules)
    base = make_options({"early_stop": False, "labeller": "removal"})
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
        scene = generate_scene(1000 + s, labeller="removal")
        rejected.extend(scene.diagnostics["rejected"])
        fell += scene.diagnostics["fell_out"]
        boxes = list(scene.boxes)
        ref = label_boxes(boxes, base).support
        off = ~np.eye(len(boxes), dtype=bool)
        pairs += int(off.sum())
        positives.append(ref[off].mean())
        nontrans.append(nontransitive_fraction(ref))
        line = []
        for name, change in variants.items():
            opts = make_options(
                {"early_stop": False, "control_test": False, "labeller": "removal", **change}
            )
            test_boxes = boxes
            if name.startswith("poses"):
                rng = check_random_state(s)
                test_boxes = [
                    b.moved(position=np.asarray(b.position) + np.r_[rng.normal(0, 1e-3, 2), 5e-4])
                    for b in boxes
                ]
            d = int((label_boxes(test_boxes, opts).support != ref)[off].sum())
            diffs[name] += d
            line.append(d)
        two = run_removal(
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


def _label_properties(support: np.ndarray, boxes) -> dict:
    """Counts behind the label-study figures of one scene."""
    s = np.asarray(support, dtype=bool)
    chains = s.astype(np.int64) @ s.astype(np.int64)
    np.fill_diagonal(chains, 0)
    top = np.array([b.aabb[5] for b in boxes])
    bottom = np.array([b.aabb[2] for b in boxes])
    below = s & (top[None, :] < bottom[:, None] + 0.01)  # j's top under i's bottom + 1 cm
    return {
        "edges": int(s.sum()),
        "chains": int(chains.sum()),
        "open_chains": int(chains[~s].sum()),
        "mutual": int((s & s.T).sum()),
        "below": int(below.sum()),
        "below_matrix": below,
    }


def _removal_causes(old, new, props) -> dict:
    """Attribute each removal-test SUPP edge i -> j (``old``) that the contact rule lacks.

    ``new`` is the contact labeller's GroundTruth of the same settled boxes: where i
    and j touch at rest (a contact force), j moved because the contact went: a small
    motion (under twice the thresholds) is released contact (penetration, friction
    let go), a larger one a pinned box that really moves; where they do not touch,
    j was moved by others (impact cascade).
    """
    gt = GroundTruthOptions()
    s, d, r = old.support, old.displacement, old.rotation
    touch = (np.abs(new.load) > 1e-9) | (new.push > 1e-9)
    extra = s & ~new.support
    big = (d > 2 * gt.position_threshold) | (r > 2 * gt.rotation_threshold)
    causes = {
        "resting support (also a contact label)": int((s & new.support).sum()),
        "contact released, small motion": int((extra & touch & ~big).sum()),
        "pinned / held box really moves": int((extra & touch & big).sum()),
        "impact cascade (no contact with the removed box)": int((extra & ~touch).sum()),
    }
    # open chains i -> j -> k without i -> k
    n = len(s)
    rider = down = other = 0
    below = props["below_matrix"]
    for i in range(n):
        for j in np.flatnonzero(s[i]):
            for k in np.flatnonzero(s[j]):
                if k == i or s[i, k]:
                    continue
                near = (d[i, k] > gt.position_threshold / 4) or (
                    r[i, k] > gt.rotation_threshold / 4
                )
                if near:
                    rider += 1
                elif below[i, j] or below[j, k]:
                    down += 1
                else:
                    other += 1
    causes["open chain: sub-threshold rider (k moved > 1/4 of a threshold)"] = rider
    causes["open chain: a wholly-below edge in it"] = down
    causes["open chain: other"] = other
    return causes


def _pct(a: int, b: int) -> str:
    return f"{100 * a / b:.1f}%" if b else "n/a"


def label_rules(num_scenes: int) -> None:
    """The labelling rules side by side on the same settled scenes, and on hand-built cases."""
    from prsr.evaluation import MOCKUP_OPTIONS, real_configuration
    from prsr.sim import settle
    from prsr.sim._cases import hand_built_cases

    print(
        f"\nlabelling rules on {num_scenes} scenes of 30-40 boxes (default options, seeds "
        f"2000-{2000 + num_scenes - 1}); machine: {_machine()}",
        flush=True,
    )
    rules = ("removal", "contact")
    totals = {rule: {} for rule in rules}
    causes: dict[str, int] = {}
    seconds = {rule: [] for rule in rules}
    worst = {rule: 1.0 for rule in rules}
    agree = np.zeros(3, dtype=np.int64)
    noise: dict[str, int] = {}
    pairs = 0
    for s in range(num_scenes):
        scene = generate_scene(2000 + s, labeller="removal")
        boxes = list(scene.boxes)
        labels = {}
        for rule in rules:
            t0 = time.process_time()
            labels[rule] = label_boxes(boxes, make_options({"labeller": rule}))
            seconds[rule].append(time.process_time() - t0)
        line = [f"scene {s}: n={len(boxes)}"]
        for rule in rules:
            props = _label_properties(labels[rule].support, boxes)
            for k, v in props.items():
                if k != "below_matrix":
                    totals[rule][k] = totals[rule].get(k, 0) + v
            worst[rule] = min(worst[rule], props["edges"] / len(boxes))
            if rule == "removal":
                for k, v in _removal_causes(labels["removal"], labels["contact"], props).items():
                    causes[k] = causes.get(k, 0) + v
            line.append(
                f"{rule}: {props['edges']} SUPP, open chains {props['open_chains']}/"
                f"{props['chains']}, mutual {props['mutual']}, below {props['below']}"
            )
        old, new = labels["removal"].support, labels["contact"].support
        agree += [int((old & new).sum()), int(old.sum()), int(new.sum())]
        for name, (variant_boxes, change) in _contact_variants(boxes, s).items():
            got = label_boxes(variant_boxes, make_options({"labeller": "contact", **change}))
            noise[name] = noise.get(name, 0) + int((got.support != new).sum())
        pairs += len(boxes) * (len(boxes) - 1)
        print("; ".join(line), flush=True)
    print("\n| label property | removal (old) | contact (new) |")
    print("| --- | ---: | ---: |")
    rows = {
        "SUPP edges": lambda t: f"{t['edges']}",
        "chains i->j->k without i->k": lambda t: _pct(t["open_chains"], t["chains"]),
        "mutual SUPP edges": lambda t: _pct(t["mutual"], t["edges"]),
        "wholly-below SUPP edges": lambda t: _pct(t["below"], t["edges"]),
    }
    for name, fmt in rows.items():
        print(f"| {name} | {fmt(totals['removal'])} | {fmt(totals['contact'])} |")
    print(
        f"| fewest SUPP edges per box in a scene | {worst['removal']:.2f} | "
        f"{worst['contact']:.2f} |"
    )
    print(
        f"| CPU s per scene (mean, max) | {np.mean(seconds['removal']):.2f}, "
        f"{np.max(seconds['removal']):.2f} | {np.mean(seconds['contact']):.2f}, "
        f"{np.max(seconds['contact']):.2f} |"
    )
    print(
        f"\nboth rules: {agree[0]} edges; {_pct(agree[0], agree[2])} of the contact edges "
        f"are removal edges, {_pct(agree[0], agree[1])} of the removal edges contact edges"
    )
    print(f"\n| contact labels, variant | labels changed of {pairs} pairs |")
    print("| --- | ---: |")
    for name, d in noise.items():
        print(f"| {name} | {d} ({_pct(d, pairs)}) |")
    print("\n| removal-test edges and open chains, by cause | count |")
    print("| --- | ---: |")
    for k, v in causes.items():
        print(f"| {k} | {v} |")
    print("\n| hand-built case | a person | removal | contact |")
    print("| --- | --- | --- | --- |")
    cases = {name: (boxes, want, {}) for name, (boxes, want, _) in hand_built_cases().items()}
    # the rebuilt Fig. 6a pile of prsr.evaluation, with the relations it was built for
    # (tests/test_evaluation.py): boxes 1..7 there are 0..6 here
    pile = np.zeros((7, 7), dtype=bool)
    for i, j in ((1, 3), (1, 4), (1, 7), (2, 3), (2, 4), (2, 6), (3, 4), (5, 7)):
        pile[i - 1, j - 1] = True
    container = {k: v for k, v in MOCKUP_OPTIONS.items() if k in ("width", "height", "length")}
    cases["Fig. 6a pile"] = (real_configuration(), pile, container)
    for name, (boxes, want, extra) in cases.items():
        settled = settle(boxes, **extra).boxes
        cells = [name, _edges(want)]
        for rule in rules:
            got = label_boxes(settled, make_options({"labeller": rule, **extra})).support
            cells.append(_edges(got) + ("" if np.array_equal(got, want) else " (differs)"))
        print("| " + " | ".join(cells) + " |")


def _contact_variants(boxes, seed: int) -> dict:
    """The contact rule's label noise: other options, and poses jittered as in label_study."""
    rng = check_random_state(seed)
    jittered = [
        b.moved(position=np.asarray(b.position) + np.r_[rng.normal(0, 1e-3, 2), 5e-4])
        for b in boxes
    ]
    off = {"control_test": False}  # the variants relabel a state that passed its control
    return {
        "support_fraction 0.025": (boxes, {"support_fraction": 0.025, **off}),
        "support_fraction 0.1": (boxes, {"support_fraction": 0.1, **off}),
        "push_fraction 0.05": (boxes, {"push_fraction": 0.05, **off}),
        "T = 2 s": (boxes, {"duration": 2.0, **off}),
        "poses jittered 1 mm": (jittered, off),
    }


def _edges(support) -> str:
    pairs = [f"{i}->{j}" for i, j in np.argwhere(support)]
    return ", ".join(pairs) if pairs else "none"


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
    parser.add_argument(
        "--label-rules",
        type=int,
        default=0,
        metavar="N",
        help="compare the labelling rules on N scenes and the hand-built cases",
    )
    parser.add_argument("--no-speed", action="store_true", help="skip the speed part")
    args = parser.parse_args()
    if not args.no_speed:
        speed(args.scenes, args.workers)
    if args.label_study:
        label_study(args.label_study)
    if args.label_rules:
        label_rules(args.label_rules)


if __name__ == "__main__":
    main()
