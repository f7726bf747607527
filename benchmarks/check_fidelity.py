"""Fidelity of the removal check on the true scene against the ground truth's removal test.

A diagnostic (issue 16): does :class:`prsr.sim.detected.DetectedRemovalCheck`, handed the
whole true state (the detected boxes and every true undetected box, as
``upper_bound_phantoms.py --boxes all`` does), count the movers that
``prsr.sim.removal_test(step.boxes, remove=i, **step.sim_options)`` counts, the test
the greedy oracle decides by?  And how many boxes does the loop's own removal
(``remove_box``, run until the rest settles) move, the damage that is scored?

The states are those of the loop with the shipped recommended maker under incomplete
detection (rate 0.5): the first ``--steps`` steps of each container.  For every
detected box of every state it writes one JSON line with the ground truth's count,
the loop's removal count and the check's count under each variant:

- ``shipped``: the check as shipped (0.5 s with early stop, control run first, what
  moves in it held static, removal runs started from the control run's end poses);
- ``dur1``: the same, 1.0 s (the ground truth's duration);
- ``nohold``: nothing held (movers of the control run counted too);
- ``fromstart``: removal runs started from the given poses, not the control run's ends;
- ``gtlike``: 1.0 s, nothing held, from the given poses (the ground truth's test, in
  the check's scene order).

Evaluation seeds are refused.  Run:
``python benchmarks/check_fidelity.py --seed 7 --containers 0,1,2 --steps 4 --out FILE``
then ``python benchmarks/check_fidelity.py --table --out FILE``.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from dataclasses import dataclass

import numpy as np
from _shared import EVALUATION_SEEDS

VARIANTS = ("shipped", "dur1", "nohold", "fromstart", "gtlike")


def _variant_check(sim_options: dict, name: str):
    """The check of variant ``name`` in the loop's container, physics and thresholds."""
    from prsr.sim.detected import DetectedRemovalCheck

    @dataclass(frozen=True)
    class VariantCheck(DetectedRemovalCheck):
        hold: bool = True
        from_control: bool = True

        def _movers(self, boxes, candidates, counts, n_detected):
            ends, held = self._control(boxes, n_detected)
            if not self.hold:
                held[:] = False
            start = boxes
            if self.from_control:
                start = [b if h else e for b, e, h in zip(boxes, ends, held, strict=True)]
            return self._counted(start, candidates, counts, held), int(held.sum())

        def __call__(self, boxes, candidates, *, phantoms=()):
            scene = list(boxes) + list(phantoms)
            counts = np.ones(len(scene))
            return self._movers(scene, np.asarray(candidates), counts, len(boxes))

    settings = {k: sim_options[k] for k in ("container", "physics", "ground_truth")}
    if name == "shipped":
        return DetectedRemovalCheck(**settings)  # the real thing, for the first column
    duration = 1.0 if name in ("dur1", "gtlike") else None
    extra = {} if duration is None else {"duration": duration}
    return VariantCheck(
        **settings,
        **extra,
        hold=name not in ("nohold", "gtlike"),
        from_control=name not in ("fromstart", "gtlike"),
    )


def states(seed: int, container: int, steps: int, options: dict, true_phantoms: str):
    """The loop's steps (true boxes, detected indices, options) and the maker's choices,
    under the recommended maker with ``options`` (the shipped one: none), its check
    handed the true undetected boxes (``true_phantoms`` "visible" or "all", as
    ``upper_bound_phantoms.py``) or not ("none")."""
    from study_recommended import _check_fields

    import prsr.experiments._loop_policies as loop
    from prsr.experiments.detection import detection_model
    from prsr.sim import derive_seed, generate_scene
    from prsr.unload import unload

    seen = []
    original = choose = loop._RecommendedPolicy.choose

    def remembering(self, step):
        k = choose(self, step)
        seen.append((step, int(step.detected_index[k])))
        return k

    if true_phantoms != "none":
        from upper_bound_phantoms import install

        install(true_phantoms)  # wraps the policy's choose to know the current state
        options = {"phantoms": True, **options}
        choose = loop._RecommendedPolicy.choose
    loop._RecommendedPolicy.choose = remembering
    fields = options.pop("check", {})  # the maker's check fields, as study_recommended.py
    try:
        scene = generate_scene(derive_seed(seed, container, 0))
        with _check_fields(fields):
            unload(
                scene,
                "recommended",
                detection_model("incomplete"),
                seed=derive_seed(seed, container, 1),
                max_steps=steps,
                **options,
            )
    finally:
        loop._RecommendedPolicy.choose = original
    return seen


def measure(seed, container, steps, variants=VARIANTS, options=None, true_phantoms="none"):
    from prsr.sim import removal_test, remove_box

    path = states(seed, container, steps, dict(options or {}), true_phantoms)
    for k, (step, chosen) in enumerate(path):
        det = [int(i) for i in step.detected_index]
        # the check's scene as upper_bound_phantoms --boxes all builds it: the detected
        # boxes (as the detector reports them), then every true undetected box
        ghosts = [b for i, b in enumerate(step.boxes) if i not in set(det)]
        pose_error = max(
            float(np.max(np.abs(np.asarray(d.position) - np.asarray(step.boxes[i].position))))
            for d, i in zip(step.detected, det, strict=True)
        )
        checks = {}
        for name in variants:
            check = _variant_check(step.sim_options, name)
            out = check(step.detected, np.arange(len(det)), phantoms=ghosts)
            checks[name] = out if isinstance(out, tuple) else (out, None)
        for j, i in enumerate(det):
            truth = int(removal_test(step.boxes, remove=i, **step.sim_options).moved.sum())
            r = remove_box(step.boxes, i, require_settled=False, **step.sim_options)
            yield {
                "seed": seed,
                "container": container,
                "step": k,
                "box": i,
                "height": float(step.boxes[i].position[2]),
                "chosen": i == chosen,
                "boxes": len(step.boxes),
                "detected": len(det),
                "pose_error": pose_error,
                "truth": truth,
                "removal": int(r.moved.sum()),
                "maker_movers": step.info.get("physics_movers", {}).get(str(j)),
                **{n: float(checks[n][0][j]) for n in variants},
                **{f"held_{n}": checks[n][1] for n in variants if checks[n][1] is not None},
            }


def _oracle(group, key):
    """The oracle's rule on counts ``key``: the highest with 0, else the least (highest)."""
    order = sorted(group, key=lambda r: -r["height"])  # stable: the detector's order
    best = min(r[key] for r in order)
    return next(r["box"] for r in order if r[key] == best)


def table(path: str) -> None:
    with open(path) as fh:
        rows = [json.loads(line) for line in fh if line.strip()]
    variants = [v for v in VARIANTS if all(v in r for r in rows)]
    groups = {}
    for r in rows:
        groups.setdefault((r["seed"], r["container"], r["step"]), []).append(r)
    print(f"{len(rows)} detected boxes in {len(groups)} states\n")
    print(
        "| against | variant | exact | zero vs nonzero | check 0, truth > 0 | check > 0, truth 0 |"
    )
    print("|---|---|---|---|---|---|")
    for ref in ("truth", "removal"):
        for name in (*variants, *(("truth",) if ref == "removal" else ())):
            a = np.array([r[name] for r in rows])
            t = np.array([r[ref] for r in rows])
            exact = int(np.sum(np.isclose(a, t)))
            zero = int(np.sum((a == 0) == (t == 0)))
            miss = int(np.sum((a == 0) & (t > 0)))
            false = int(np.sum((a > 0) & (t == 0)))
            n = len(rows)
            print(f"| {ref} | {name} | {exact}/{n} | {zero}/{n} | {miss} | {false} |")
    print("\n| variant | states where the oracle's rule on these counts picks the oracle's box |")
    print("|---|---|")
    for name in variants:
        same = sum(_oracle(g, name) == _oracle(g, "truth") for g in groups.values())
        print(f"| {name} | {same}/{len(groups)} |")
    print(
        "\n| seed | container | step | detected | chosen (truth, removal) | oracle's (truth) "
        "| why |"
    )
    print("|---|---|---|---|---|---|---|")
    for key, g in sorted(groups.items()):
        chosen = next(r for r in g if r["chosen"])
        oracle = next(r for r in g if r["box"] == _oracle(g, "truth"))
        if chosen["box"] == oracle["box"]:
            continue
        if oracle["truth"] > 0:
            why = "no box moves nothing"
        elif chosen["truth"] == 0:
            why = "both move nothing, the oracle's box higher"
        elif chosen.get("shipped") == 0:
            why = "the true-scene check sees nothing move, the truth does"
        else:
            why = "the chosen box moves in the true-scene check too"
        print(
            f"| {key[0]} | {key[1]} | {key[2]} | {len(g)} | {chosen['box']} "
            f"({chosen['truth']}, {chosen['removal']}) | {oracle['box']} ({oracle['truth']}) "
            f"| {why} |"
        )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--containers", default="0,1,2", help="comma-separated containers")
    parser.add_argument("--steps", type=int, default=4, help="loop steps per container")
    parser.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated")
    parser.add_argument("--options", default="{}", help="the maker's options (JSON)")
    parser.add_argument("--true-phantoms", choices=("none", "visible", "all"), default="none")
    parser.add_argument("--table", action="store_true", help="print the table of FILE")
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    if args.table:
        table(args.out)
        return
    if args.seed in EVALUATION_SEEDS:
        sys.exit(f"seed {args.seed} is an evaluation seed (refused: {EVALUATION_SEEDS})")
    warnings.simplefilter("ignore")
    with open(args.out, "a") as fh:
        for c in (int(x) for x in args.containers.split(",")):
            rows = measure(
                args.seed,
                c,
                args.steps,
                tuple(args.variants.split(",")),
                json.loads(args.options),
                args.true_phantoms,
            )
            for row in rows:
                fh.write(json.dumps(row) + "\n")
                fh.flush()
            print(f"container {c} done", file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
