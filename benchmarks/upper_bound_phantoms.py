"""Upper bound of the phantom route: the removal check with the true undetected boxes.

A diagnostic, not a policy: it cheats on purpose.  The maker with phantoms
(``recommended(phantoms=True)``) puts boxes estimated from the cloud into its removal
check's scene; here :func:`prsr.decision.recommended.phantom_boxes` is replaced by the
*true* undetected boxes of the loop's current state (``--boxes visible``: those with at
least ``MIN_POINTS`` cloud points within 1 cm of them, what the cloud could show;
``--boxes all``: every one, hidden ones included), each counting 1.  With the true
scene the check's counts are those of the ground truth's removal tests, so the damage
it leaves is what a perfect phantom estimator could at best reach with the maker's
candidates and score (``--options``: the maker's options on top of ``phantoms``).

Same containers, loop seeds and JSON lines as ``study_recommended.py run`` (read them
with its ``table``), under incomplete detection (rate 0.5).  Evaluation seeds are
refused.

Run: ``python benchmarks/upper_bound_phantoms.py --seed 7 --containers 6 --boxes visible
[--options '{"physics_candidates": 15}'] --out FILE``
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from _shared import parse_seeds
from study_recommended import _container

#: Cloud points within 1 cm of an undetected box for it to count as seen (``visible``).
MIN_POINTS = 15


def true_phantoms(step, which: str) -> list:
    """The true undetected boxes of the loop's ``step`` (``which``: visible or all)."""
    from prsr.scene.points import in_any_box

    detected = {int(i) for i in step.detected_index}
    out = []
    for k, box in enumerate(step.boxes):
        if k in detected:
            continue
        seen = np.count_nonzero(in_any_box(step.points, [box], 0.01))
        if which == "all" or seen >= MIN_POINTS:
            out.append(box)
    return out


def install(which: str) -> None:
    """Make every recommended maker of the loop use :func:`true_phantoms`, each one carton."""
    import prsr.decision.recommended as maker
    import prsr.experiments._loop_policies as loop

    current = {}
    choose = loop._RecommendedPolicy.choose

    def remembering(self, step):
        current["step"] = step
        return choose(self, step)

    loop._RecommendedPolicy.choose = remembering
    maker.phantom_boxes = lambda boxes, points, **_: true_phantoms(current["step"], which)
    maker.carton_counts = lambda ghosts, boxes: np.ones(len(ghosts))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--containers", type=int, required=True)
    parser.add_argument("--boxes", choices=("visible", "all"), default="visible")
    parser.add_argument("--options", default="{}", help="maker options (JSON) besides phantoms")
    parser.add_argument("--name", default=None, help="policy label in the records")
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    [(seed, count)] = parse_seeds(f"{args.seed}:{args.containers}")
    options = {"phantoms": True, **json.loads(args.options)}
    name = args.name or f"true_{args.boxes}"
    install(args.boxes)
    with open(args.out, "a") as fh:
        for c in range(count):
            task = (
                seed,
                c,
                [f"{name}={json.dumps(options)}"],
                {"incomplete (rate 0.5)": "incomplete"},
            )
            for row in _container(task):
                fh.write(json.dumps(row) + "\n")
                fh.flush()
                print(f"container {c}: damage {row['damage']}", file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
