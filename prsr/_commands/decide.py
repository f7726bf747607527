"""``prsr decide``: which box of the user's own scene to unload first.

Reads a ``prsr.scene/1`` file and, optionally, a point cloud, checks both for the
marks of a wrong frame or unit and for overlapping boxes (``prsr._scene_checks``),
estimates the support probabilities P with the default classifier (or reads P from
``--probabilities``), infers the posterior over consistent worlds and writes a
``prsr.decision/1`` report (``docs/schema.md``) to stdout or, atomically, to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings

from ..exceptions import InvalidInputError, PrsrError, SceneWarning
from ._args import check_samples_fit, count, sampler_warnings
from ._decide_views import check_views, write_views

HELP = "decide which box of your own scene (JSON + point cloud) to unload first"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "decide",
        help=HELP,
        description=(
            "Decide which box to unload first from a scene file (prsr.scene/1) and, optionally, "
            "the scene's point cloud. Prints a prsr.decision/1 JSON report (see docs/schema.md). "
            "Exit status: 0 ok, 2 bad input, 1 failure."
        ),
    )
    p.add_argument("scene", metavar="SCENE.json", help="boxes: id, size, position, orientation")
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--points",
        metavar="CLOUD",
        help="point cloud (.npy, .npz, .ply, .pcd, .xyz, .csv or .txt; N x 3 or H x W x 3, "
        "metres, the scene's frame; NaN rows dropped). Without it (and without "
        "--probabilities) the default classifier sees no points",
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
    p.add_argument(
        "--policy",
        choices=("recommended", "recommended-nophysics", "payoff"),
        default="recommended",
        help="recommended (default): the payoff over consistent worlds with support from above "
        "ruled out, the undetected boxes the cloud shows on each box counted, removal tests on "
        "the detected boxes among the best candidates, ties to the highest box "
        "(prsr.policies.recommended); recommended-nophysics: the same without the removal "
        "tests; payoff: the paper's Eq. 12-13 unchanged",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed of the sampler (default 0)")
    p.add_argument(
        "--samples", type=count, default=None, metavar="N", help="sampler draws per chain"
    )
    p.add_argument(
        "--allow-outside",
        action="store_true",
        help="decide even if a box lies below the floor, in front of the door or outside the "
        "scene's frame, or is longer than any container (a warning instead of an error)",
    )
    p.add_argument(
        "--allow-overlap",
        action="store_true",
        help="decide even if two boxes interpenetrate by more than 2 cm (a warning instead)",
    )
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


def _check_size(n: int, method: str) -> None:
    """Refuse a scene too large for the chosen inference, before any features are computed."""
    from ..decision import AUTO_EXACT_MAX_N
    from ..inference.exact import MAX_EXACT_N
    from ..inference.mcmc import MAX_N

    if method == "exact" and n > MAX_EXACT_N:
        raise InvalidInputError(
            f"--method exact enumerates every world and takes at most {MAX_EXACT_N} boxes; the "
            f"scene has {n}. Use --method mcmc (or auto) for up to {MAX_N} boxes."
        )
    if n > MAX_N:
        raise InvalidInputError(
            f"the scene has {n} boxes; inference takes at most {MAX_N} (exact up to "
            f"{MAX_EXACT_N}, auto samples beyond {AUTO_EXACT_MAX_N}). Split the scene into "
            f"groups of at most {MAX_N} boxes that cannot support each other."
        )


def _probabilities_from_points(boxes, points, say):
    """P from the default classifier on ``points`` (possibly empty)."""
    say(
        f"prsr decide: features and support probabilities of {len(boxes)} boxes from "
        f"{len(points)} points ..."
    )
    try:
        from ..learning.probabilities import support_probabilities
    except ImportError as exc:
        raise PrsrError(
            f"the default support classifier is not available in this installation ({exc}); "
            "pass your own matrix with --probabilities P.npy instead."
        ) from None
    return support_probabilities(list(boxes), points)


def _diagonal_warning(diagonal, ids, source) -> list:
    """A warning when the user's P has a nonzero diagonal (ignored: is it shifted?)."""
    odd = [k for k, v in enumerate(diagonal) if not v == 0]  # NaN too
    if not odd:
        return []
    shown = ", ".join(f"{ids[k]!r}: {diagonal[k]:.3g}" for k in odd[:5])
    more = f" and {len(odd) - 5} more" if len(odd) > 5 else ""
    return [
        f"{source}: the diagonal is ignored (a box does not support itself), but {len(odd)} of "
        f"its {len(ids)} entries are not 0 ({shown}{more}): are the rows or columns shifted, "
        "or in another order than the scene's boxes?"
    ]


def _domain_warnings(boxes, points, ids) -> list:
    """Where the scene lies outside the default classifier's training data."""
    from ..learning._domain import domain_warnings, training_domain

    try:
        from ..learning.model_file import (
            load_default_classifier,  # the model support_probabilities used
        )
    except ImportError:
        domain = None  # nothing known about the model: domain_warnings says so
    else:
        domain = training_domain(getattr(load_default_classifier(), "metadata_", None))
    return domain_warnings(boxes, points, domain, ids)


def run(args: argparse.Namespace) -> int:
    with warnings.catch_warnings():
        # check_scene has refused, or under --allow-outside reported, every box too long
        # for metres: the library's SceneWarning would say it a second time
        warnings.simplefilter("ignore", SceneWarning)
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from .._files import check_distinct_outputs
    from ..decision import decide
    from ..io import (
        atomic_write_text,
        check_writable,
        decision_to_dict,
        load_points,
        load_probabilities,
        load_scene,
    )
    from ..scene._checks import InputCheck, check_cloud, check_scene

    # Check everything the user typed before any work, so bad input fails fast and
    # nothing is written.
    if args.seed < 0:
        raise InvalidInputError(f"--seed must be a non-negative integer; got {args.seed}.")
    if args.samples is not None and args.samples < 1:
        raise InvalidInputError(f"--samples must be a positive integer; got {args.samples}.")
    if args.out is not None:
        check_writable(args.out, "--out")
    check_views(args)
    check_distinct_outputs(
        {"--out": args.out, "--figure": args.figure, "--html": args.html},
        {"SCENE.json": args.scene, "--points": args.points, "--probabilities": args.probabilities},
    )

    scene = load_scene(args.scene)
    _check_size(len(scene), args.method)
    options = _sampler_options(args, len(scene))
    overlaps, notes = check_scene(
        scene,
        allow_outside=args.allow_outside,
        allow_overlap=args.allow_overlap,
        source=args.scene,
    )
    num_points, dropped, points, outside = None, 0, None, []
    say = (lambda _: None) if args.quiet else (lambda text: print(text, file=sys.stderr))
    if args.probabilities is not None:
        P, diagonal = load_probabilities(args.probabilities, n=len(scene), return_diagonal=True)
        source = str(args.probabilities)
        notes += _diagonal_warning(diagonal, scene.ids, source)
    else:
        if args.points is not None:
            points, dropped = load_points(args.points, return_dropped=True)
        notes += check_cloud(scene, points, dropped)
        outside = _domain_warnings(scene.boxes, points, scene.ids)
        if points is None:  # check_cloud has said that there is no cloud
            outside = [w for w in outside if w.kind != "cloud_empty"]
        points = np.zeros((0, 3)) if points is None else points
        num_points = len(points)
        P = _probabilities_from_points(scene.boxes, points, say)
        source = "classifier"
    checks = InputCheck(num_points, dropped, overlaps, tuple(notes))
    if not args.quiet:  # before inference, which may take a while
        for warning in checks.warnings:
            print(f"prsr decide: warning: {warning}", file=sys.stderr)
        for warning in outside:
            print(f"prsr decide: warning: {warning.message}", file=sys.stderr)

    if options is None:  # the sampler draws its own bar
        say(f"prsr decide: exact inference over the consistent worlds of {len(scene)} boxes ...")
    hint = "Here --samples N sets num_samples; the report's diagnostics hold max_rhat and min_ess."
    with sampler_warnings("decide", args.quiet, hint):
        if args.policy == "payoff":
            decision = decide(P, method=args.method, random_state=args.seed, sampler=options)
        else:
            decision = _recommended(args, scene, P, points, options)

    report = decision_to_dict(
        decision, scene.ids, P, probabilities_source=source, domain_warnings=outside
    )
    report["input"] = checks.to_dict()
    report["policy"] = args.policy
    if args.policy.startswith("recommended"):
        report["unseen_load"] = {
            i: float(u) for i, u in zip(scene.ids, decision.unseen_load, strict=True)
        }
    if getattr(decision, "physics_movers", None) is not None:
        report["physics_movers"] = {
            i: float(m)
            for i, m in zip(scene.ids, decision.physics_movers, strict=True)
            if m == m  # the tested candidates only (NaN: untested)
        }
    text = json.dumps(report, indent=2, allow_nan=False) + "\n"
    if args.out is None:
        sys.stdout.write(text)
    else:
        atomic_write_text(args.out, text)
    write_views(args, scene, points, decision)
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
    return 0


def _recommended(args, scene, P, points, options):
    """The recommended maker's decision; the container's interior from the scene's frame."""
    import numpy as np

    from ..decision.policies import recommended
    from ..scene.points import DEFAULT_BOUNDS
    from ..sim import Container

    frame = dict(scene.frame or {})
    width = frame.get("width", 2 * DEFAULT_BOUNDS[3])
    height = frame.get("height", DEFAULT_BOUNDS[5])
    # without a length the back wall lies at least behind the farthest box
    length = frame.get("length", max(float(b.aabb[4]) for b in scene.boxes))
    bounds = (-width / 2, 0.0, 0.0, width / 2, length, height)
    physics = args.policy == "recommended"
    maker = recommended(
        physics=physics,
        container=Container(width=width, height=height, length=length) if physics else None,
        method=args.method,
        **({} if options is None else options.keywords()),
    )
    return maker.decide(
        P,
        list(scene.boxes),
        points=None if points is None else np.asarray(points),
        random_state=args.seed,
        bounds=bounds,
    )


def _choice_lines(report: dict) -> list:
    """The close-call note for stderr (the report's ``choice`` says the same)."""
    from ..decision._candidates import TIE_TOLERANCE

    choice = report["choice"]
    if not choice["close_call"]:
        return []
    chosen, other, margin = report["chosen"], choice["runner_up"], choice["margin"]
    mcse = choice["margin_mcse"]
    prob = choice["prob_chosen_best"]
    what = "expected costs"
    if "physics_movers" in report:  # the recommended maker with its check
        what = "expected cost + removal-check movers"
    if margin < 0:  # the recommended maker: a tie sent to the higher box
        return [
            f"close call: {other!r} and {chosen!r} tie on {what} ({other!r} lower by "
            f"{-margin:.3f}, within {TIE_TOLERANCE:g}); {chosen!r} is taken as the higher box"
        ]
    return [
        f"close call: {chosen!r} and {other!r} are nearly equal ({what} differ by {margin:.3f}"
        + (f", Monte Carlo error {mcse:.3f}" if mcse is not None else "")
        + ")"
        + (f"; P({chosen!r} is best) = {prob:.2f}" if prob is not None else "")
    ]


def _sampler_options(args: argparse.Namespace, n: int):
    """Settings of the sampler, or None when inference will be exact."""
    from ..decision import SamplerOptions, choose_method

    if choose_method(n, args.method) != "mcmc":
        if args.samples is not None and args.method == "exact":
            raise InvalidInputError(
                "--samples sets the sampler's draws; --method exact enumerates every world "
                "and takes none. Drop --samples or use --method mcmc."
            )
        return None
    check_samples_fit(args.samples, n)
    return SamplerOptions(num_samples=args.samples, progress=not args.quiet)
