"""``prsr decide``: which box of the user's own scene to unload first.

Reads a ``prsr.scene/1`` file and a point cloud, estimates the support
probabilities P with the default classifier (or reads P from ``--probabilities``),
infers the posterior over consistent worlds and writes a ``prsr.decision/1``
report (``docs/schema.md``) to stdout or, atomically, to ``--out``.
"""

from __future__ import annotations

import argparse
import inspect
import json
import sys
from pathlib import Path

from ..exceptions import InvalidInputError, PrsrError

HELP = "decide which box of your own scene (JSON + point cloud) to unload first"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "decide",
        help=HELP,
        description=(
            "Decide which box to unload first from a scene file (prsr.scene/1) and the scene's "
            "point cloud. Prints a prsr.decision/1 JSON report (see docs/schema.md). "
            "Exit status: 0 ok, 2 bad input, 1 failure."
        ),
    )
    p.add_argument("scene", metavar="SCENE.json", help="boxes: id, size, position, orientation")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--points",
        metavar="CLOUD",
        help="point cloud (.npy, .npz or .ply, N x 3, metres, world frame); P is then "
        "estimated by the default classifier",
    )
    src.add_argument(
        "--probabilities",
        metavar="P",
        help="your own support probabilities instead (.npy, .npz or .csv, n x n, rows and "
        "columns in the scene's box order, P[i, j] = P(i supports j))",
    )
    p.add_argument("--out", metavar="FILE", help="write the report here (default: stdout)")
    p.add_argument(
        "--method",
        choices=("auto", "exact", "mcmc"),
        default="auto",
        help="inference: exact enumeration, the sampler, or auto (exact for small sets)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed of the sampler (default 0)")
    p.add_argument("--samples", type=int, default=None, metavar="N", help="sampler draws per chain")
    p.add_argument(
        "--figure",
        metavar="FILE",
        help="also draw the scene in 3D coloured by expected cost and the support graph laid "
        "out by box position (.png, .pdf or .svg)",
    )
    p.add_argument(
        "--html",
        metavar="FILE",
        help="also write an interactive 3D view (.html, self-contained: plotly.js embedded)",
    )
    p.add_argument(
        "--edge-threshold",
        type=float,
        default=0.5,
        metavar="P",
        help="support relations with a posterior marginal of at least P are drawn solid in "
        "--figure and drawn at all in --html (default 0.5)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary on stderr")
    p.set_defaults(func=run)


def _probabilities_from_points(boxes, points_path: str, ids):
    """P from the default classifier, the cloud, and what lies outside its training data."""
    from .._domain import domain_warnings, training_domain
    from ..io import load_points

    points = load_points(points_path)
    try:
        from ..classifier import support_probabilities
    except ImportError as exc:
        raise PrsrError(
            f"the default support classifier is not available in this installation ({exc}); "
            "pass your own matrix with --probabilities P.npy instead."
        ) from None
    P = support_probabilities(list(boxes), points)
    try:
        from ..classifier import load_default_classifier  # the model support_probabilities used
    except ImportError:
        domain = None  # nothing known about the model: domain_warnings says so
    else:
        domain = training_domain(getattr(load_default_classifier(), "metadata_", None))
    return P, points, domain_warnings(boxes, points, domain, ids)


def run(args: argparse.Namespace) -> int:
    from ..decision import decide
    from ..io import atomic_write_text, decision_to_dict, load_probabilities, load_scene

    # Check everything the user typed before any work, so bad input fails fast and
    # nothing is written.
    if args.seed < 0:
        raise InvalidInputError(f"--seed must be a non-negative integer; got {args.seed}.")
    if args.samples is not None and args.samples < 1:
        raise InvalidInputError(f"--samples must be a positive integer; got {args.samples}.")
    if args.out is not None:
        out = Path(args.out)
        if out.is_dir():
            raise InvalidInputError(f"--out {out}: is a folder; give a file name.")
        if not (out.parent if str(out.parent) else Path(".")).is_dir():
            raise InvalidInputError(
                f"--out {out}: the folder {out.parent} does not exist; create it first."
            )

    _check_views(args)

    scene = load_scene(args.scene)
    options = _sampler_options(args, len(scene))
    points, outside = None, []
    if args.probabilities is not None:
        P = load_probabilities(args.probabilities, n=len(scene))
        source = str(args.probabilities)
    else:
        P, points, outside = _probabilities_from_points(scene.boxes, args.points, scene.ids)
        source = "classifier"

    decision = decide(P, method=args.method, random_state=args.seed, **options)

    report = decision_to_dict(
        decision, scene.ids, P, probabilities_source=source, domain_warnings=outside
    )
    text = json.dumps(report, indent=2, allow_nan=False) + "\n"
    if args.out is None:
        sys.stdout.write(text)
    else:
        atomic_write_text(args.out, text)
    _write_views(args, scene, points, decision)
    if not args.quiet:
        chosen = report["chosen"]
        print(
            f"prsr decide: remove {chosen!r} first (expected cost "
            f"{report['expected_costs'][chosen]:.3f}, method {report['method']})"
            + (f"; report written to {args.out}" if args.out else ""),
            file=sys.stderr,
        )
        for line in _choice_lines(report):
            print(f"prsr decide: {line}", file=sys.stderr)
        for warning in report["domain_warnings"]:
            print(f"prsr decide: warning: {warning['message']}", file=sys.stderr)
    return 0


def _choice_lines(report: dict) -> list:
    """The close-call note for stderr (the report's ``choice`` says the same)."""
    choice = report["choice"]
    if not choice["close_call"]:
        return []
    chosen, other = report["chosen"], choice["runner_up"]
    mcse = choice["margin_mcse"]
    prob = choice["prob_chosen_best"]
    return [
        f"close call: {chosen!r} and {other!r} are nearly equal (expected costs differ by "
        f"{choice['margin']:.3f}"
        + (f", Monte Carlo error {mcse:.3f}" if mcse is not None else "")
        + ")"
        + (f"; P({chosen!r} is best) = {prob:.2f}" if prob is not None else "")
    ]


_FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
_HTML_SUFFIXES = (".html", ".htm")


def _check_views(args: argparse.Namespace) -> None:
    """--figure, --html and --edge-threshold, checked before any work."""
    import math

    t = args.edge_threshold
    if not (math.isfinite(t) and 0.0 <= t <= 1.0):
        raise InvalidInputError(f"--edge-threshold must be a probability in [0, 1]; got {t}.")
    for option, value, suffixes in (
        ("--figure", args.figure, _FIGURE_SUFFIXES),
        ("--html", args.html, _HTML_SUFFIXES),
    ):
        if value is None:
            continue
        path = Path(value)
        if path.is_dir():
            raise InvalidInputError(f"{option} {path}: is a folder; give a file name.")
        if path.suffix.lower() not in suffixes:
            got = repr(path.suffix) if path.suffix else "no extension"
            raise InvalidInputError(
                f"{option} {path}: the extension must be one of {', '.join(suffixes)} "
                f"(got {got}); e.g. {option} decision{suffixes[0]}."
            )
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.is_dir():
            raise InvalidInputError(
                f"{option} {path}: the folder {folder} does not exist; create it first."
            )


def _write_views(args: argparse.Namespace, scene, points, decision) -> None:
    from ..io import atomic_write_bytes, atomic_write_text

    if args.figure is not None:
        import io

        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ..plotting import plot_decision

        fig = plot_decision(
            scene.boxes, decision, points, labels=scene.ids, threshold=args.edge_threshold
        )
        buffer = io.BytesIO()
        fig.savefig(buffer, format=Path(args.figure).suffix.lower()[1:], dpi=110)
        plt.close(fig)
        atomic_write_bytes(args.figure, buffer.getvalue())
    if args.html is not None:
        from ..interactive import decision_html

        page = decision_html(
            scene.boxes, decision, labels=scene.ids, points=points, threshold=args.edge_threshold
        )
        atomic_write_text(args.html, page)


def _sampler_options(args: argparse.Namespace, n: int) -> dict:
    """Options for the sampler, or none when inference will be exact."""
    from ..decision import AUTO_EXACT_MAX_N

    if args.method == "exact" or (args.method == "auto" and n <= AUTO_EXACT_MAX_N):
        if args.samples is not None and args.method == "exact":
            raise InvalidInputError(
                "--samples sets the sampler's draws; --method exact enumerates every world "
                "and takes none. Drop --samples or use --method mcmc."
            )
        return {}
    options = {}
    if args.samples is not None:
        options["num_samples"] = args.samples
    try:
        from ..mcmc import sample_posterior
    except ImportError as exc:
        raise PrsrError(
            f"the sampler is not available in this installation ({exc}); "
            f"use --method exact (up to 8 boxes)."
        ) from None
    if "progress" in inspect.signature(sample_posterior).parameters:
        options["progress"] = not args.quiet
    return options
