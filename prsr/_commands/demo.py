"""``prsr demo``: the whole pipeline on built-in defaults.

Simulate a container (pybullet), scan it from the door, take a random incomplete
set of the detectable boxes, estimate P with the shipped classifier, infer
(exact or sampler), decide, and compare with the simulator's ground truth.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from .._validation import check_random_state
from ..decision import AUTO_EXACT_MAX_N
from ..exceptions import InvalidInputError
from ..io import check_output_folder
from ._args import count, sampler_warnings


def register(sub):
    p = sub.add_parser(
        "demo",
        help="simulate a container, detect some boxes and decide which to unload first",
        description=__doc__,
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the scene, set and sampler")
    p.add_argument(
        "--set-size",
        default="5",
        help="number of detected boxes (the paper uses 5), or 'all' for every detectable box",
    )
    p.add_argument(
        "--boxes",
        type=count,
        default=None,
        help="number of boxes in the container (default: 30-40 at random, as in the paper)",
    )
    p.add_argument("--method", choices=["auto", "exact", "mcmc"], default="auto")
    p.add_argument(
        "--policy",
        choices=["recommended", "recommended-nophysics", "payoff"],
        default="recommended",
        help="decision maker: recommended (default; prsr.policies.recommended, with removal "
        "tests on the detected boxes), recommended-nophysics (without them) or the paper's "
        "payoff (Eq. 12-13)",
    )
    p.add_argument("--out", default="out/demo", help="folder for the figure (created)")
    p.add_argument("--no-figure", action="store_true", help="skip the figure")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=run)


def _parse_set_size(value: str) -> int | None:
    """--set-size as a number (None for 'all'), checked before anything is simulated."""
    if value == "all":
        return None
    try:
        size = int(value)
    except ValueError:
        size = 0
    if size < 1:
        raise InvalidInputError(
            f"--set-size must be a positive integer or 'all'; got {value!r}."
        ) from None
    return size


def _set_size(size: int | None, available: int) -> int:
    if size is None:
        return available
    if size > available:
        raise InvalidInputError(
            f"--set-size must be between 1 and the {available} detectable boxes of this scene; "
            f"got {size}. Use --set-size all for every detectable box."
        )
    return size


def run(args) -> int:
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr, flush=True))
    # Every option is checked before the simulation starts.
    if args.seed < 0:
        raise InvalidInputError(f"--seed must be a non-negative integer; got {args.seed}.")
    wanted = _parse_set_size(args.set_size)
    from ..inference.exact import MAX_EXACT_N
    from ..inference.mcmc import MAX_N

    limit = MAX_EXACT_N if args.method == "exact" else MAX_N
    if wanted is not None and wanted > limit:
        raise InvalidInputError(
            f"--set-size {wanted}: --method {args.method} takes at most {limit} boxes"
            + (" (use --method mcmc or auto)." if args.method == "exact" else ".")
        )
    options = {}
    if args.boxes is not None:
        if args.boxes < 2:
            raise InvalidInputError(f"--boxes must be an integer >= 2; got {args.boxes}.")
        options = {"min_boxes": args.boxes, "max_boxes": args.boxes}
    from ..scene.simulation_options import make_options

    try:
        layout = make_options(options).layout
    except InvalidInputError as exc:
        raise InvalidInputError(f"--boxes {args.boxes}: {exc}") from None
    if wanted is not None and wanted > layout.max_boxes:  # nor are all of them detectable
        holds = (
            f"{args.boxes} boxes (--boxes)"
            if args.boxes is not None
            else f"{layout.min_boxes} to {layout.max_boxes} boxes"
        )
        raise InvalidInputError(
            f"--set-size {wanted}: the container holds {holds}; use a smaller --set-size, "
            "or --set-size all for every detectable box."
        )
    if not args.no_figure:
        check_output_folder(args.out, "--out")

    from ..decision import decide
    from ..learning.model_file import load_default_classifier
    from ..learning.probabilities import support_probabilities
    from ..sim import generate_scene

    load_default_classifier()  # a broken installation fails now, not after the simulation
    times = {}
    t0 = time.perf_counter()
    say(f"simulating container (seed {args.seed}): settling, scanning, labelling support ...")
    scene = generate_scene(args.seed, **options)
    times["simulation"] = time.perf_counter() - t0
    size = _set_size(wanted, len(scene.detectable))
    rng = check_random_state(args.seed)
    subset = np.sort(rng.choice(scene.detectable, size=size, replace=False))
    boxes = [scene.boxes[i] for i in subset]

    t0 = time.perf_counter()
    say(f"features and support probabilities of {size} boxes from {len(scene.points)} points ...")
    P = support_probabilities(boxes, scene.points)
    times["features + classifier"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sampler = args.method == "mcmc" or (args.method == "auto" and size > AUTO_EXACT_MAX_N)
    if not sampler:
        say(f"exact inference over the consistent worlds of {size} boxes ...")
    extra = {"progress": not args.quiet} if sampler else {}
    hint = "prsr demo runs the default draws; prsr decide --samples N sets them."
    with sampler_warnings("demo", args.quiet, hint):
        if args.policy == "payoff":
            d = decide(P, method=args.method, random_state=args.seed, **extra)
        else:
            from ..decision.policies import recommended

            physics = args.policy == "recommended"
            container = scene.options.container if physics else None
            maker = recommended(physics=physics, container=container, method=args.method, **extra)
            d = maker.decide(
                P,
                boxes,
                points=scene.points,
                random_state=args.seed,
                bounds=scene.options.container.bounds,
            )
    times["inference"] = time.perf_counter() - t0

    truth = scene.support[np.ix_(subset, subset)]
    true_costs = truth.sum(axis=1)
    best = int(true_costs.min())
    print(
        f"\nContainer: {len(scene.boxes)} boxes, {len(scene.detectable)} detectable, "
        f"{len(scene.points)} points; detected set of {size}: boxes {subset.tolist()}"
    )
    print(f"{'box':>5} {'height [m]':>10} {'expected cost':>14} {'true cost':>10}")
    for k, i in enumerate(subset):
        marks = []
        if k == d.action:
            marks.append("<- chosen")
        if true_costs[k] == best:
            marks.append("(a best choice)")
        print(
            f"{int(i):>5} {scene.boxes[i].position[2]:>10.2f} {d.expected_costs[k]:>14.3f} "
            f"{int(true_costs[k]):>10d}  {' '.join(marks)}"
        )
    chosen_cost = int(true_costs[d.action])
    verdict = "optimal" if chosen_cost == best else f"{chosen_cost - best} more than the best"
    print(
        f"\nremove box {int(subset[d.action])}: true cost {chosen_cost} ({verdict}); "
        f"policy {args.policy}, method {d.method}"
    )
    if d.method == "mcmc":
        print(
            f"sampler: max R-hat {d.diagnostics['max_rhat']:.4f}, "
            f"min ESS {d.diagnostics['min_ess']:.0f}"
        )
    print("time: " + ", ".join(f"{k} {v:.2f} s" for k, v in times.items()))

    if not args.no_figure:
        path = _figure(scene, subset, boxes, P, d, truth, Path(args.out))
        print(f"figure: {path}")
    return 0


def _figure(scene, subset, boxes, P, d, truth, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plotting import plot_scene, plot_support_graph

    out.mkdir(parents=True, exist_ok=True)
    labels = [str(int(i)) for i in subset]
    fig = plt.figure(figsize=(15, 5.5))
    ax3d = fig.add_subplot(1, 3, 1, projection="3d")
    plot_scene(
        boxes,
        scene.points,
        scene.point_box,
        costs=d.expected_costs,
        chosen=d.action,
        labels=labels,
        ax=ax3d,
    )
    ax3d.set_title("detected boxes, coloured by expected cost")
    pos = {k: (b.position[0], b.position[2]) for k, b in enumerate(boxes)}
    ax = fig.add_subplot(1, 3, 2)
    plot_support_graph(d.posterior.marginals, labels=labels, pos=pos, ax=ax)
    ax.set_title("posterior support relations (front view)")
    ax = fig.add_subplot(1, 3, 3)
    plot_support_graph(truth.astype(float), labels=labels, pos=pos, ax=ax)
    ax.set_title(f"ground truth ({scene.labeller} labeller)")
    fig.tight_layout()
    path = out / "demo.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
