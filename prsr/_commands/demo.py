"""``prsr demo``: the main job on built-in defaults."""

from __future__ import annotations

import numpy as np

from ..decision import decide

# Four boxes after the paper's Fig. 2b: A carries B, B carries D, D carries C.
_EXAMPLE_LABELS = ["A", "B", "C", "D"]
_EXAMPLE_P = np.array(
    [
        [0.0, 0.85, 0.40, 0.55],
        [0.10, 0.0, 0.45, 0.80],
        [0.05, 0.10, 0.0, 0.15],
        [0.05, 0.20, 0.75, 0.0],
    ]
)


def register(sub):
    p = sub.add_parser("demo", help="run the pipeline on built-in defaults")
    p.set_defaults(func=run)


def run(args) -> int:
    d = decide(_EXAMPLE_P)
    print("Support probabilities P[i, j] = P(i supports j) of a built-in 4-box example")
    print(f"{'box':>4} {'expected cost':>14}")
    for k, label in enumerate(_EXAMPLE_LABELS):
        mark = "  <- remove first" if k == d.action else ""
        print(f"{label:>4} {d.expected_costs[k]:>14.3f}{mark}")
    print(f"method: {d.method}, {d.posterior.num_worlds} consistent worlds")
    return 0
