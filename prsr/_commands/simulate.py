"""``prsr simulate``: generate a data set of simulated container scenes."""

from __future__ import annotations

import argparse

from ..exceptions import InvalidInputError


def _pair(text: str, kind=float, sep="x") -> tuple:
    try:
        a, b = (kind(v) for v in text.lower().split(sep))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected two numbers separated by '{sep}' (e.g. 160{sep}120); got {text!r}"
        ) from None
    return (a, b)


def register(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="generate simulated container scenes with ground-truth support (pybullet)",
        description="Generate random stacks of carton boxes in a container, settled under "
        "gravity, scanned from the door by a Kinect-like sensor and labelled by removal tests "
        "(Mojtahedzadeh et al., ICRA 2014, Section V). One .npz file per scene and a "
        "manifest.json go to --out; rerunning with the same arguments resumes.",
    )
    p.add_argument("--scenes", type=int, required=True, help="number of scenes (paper: 200)")
    p.add_argument("--seed", type=int, default=0, help="data set seed (default 0)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--min-boxes", type=int, default=30, help="fewest boxes per scene (30)")
    p.add_argument("--max-boxes", type=int, default=40, help="most boxes per scene (40)")
    p.add_argument("--length", type=float, default=4.0, help="container depth L in m (4.0)")
    p.add_argument("--width", type=float, default=2.35, help="container width W in m (2.35)")
    p.add_argument("--height", type=float, default=2.39, help="container height H in m (2.39)")
    p.add_argument(
        "--resolution",
        type=lambda t: _pair(t, int),
        default=(160, 120),
        metavar="COLSxROWS",
        help="sensor resolution (160x120)",
    )
    p.add_argument("--no-noise", action="store_true", help="noiseless sensor")
    p.add_argument(
        "--duration", type=float, default=1.0, help="seconds T of each removal test (1.0)"
    )
    p.add_argument(
        "--position-threshold",
        type=float,
        default=0.02,
        help="displacement in m that counts as moved (0.02)",
    )
    p.add_argument(
        "--rotation-threshold",
        type=float,
        default=5.0,
        help="rotation in degrees that counts as moved (5)",
    )
    p.add_argument(
        "--labeller",
        default=None,
        metavar="NAME",
        help="labelling rule: removal or contact (docs/simulation.md; default: "
        "GroundTruthOptions' default)",
    )
    p.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: all cores)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..sim import generate_dataset
    from ..sim.dataset import default_executor

    if args.workers is not None and args.workers < 1:
        raise InvalidInputError(f"--workers must be at least 1; got {args.workers}.")
    options = {
        "min_boxes": args.min_boxes,
        "max_boxes": args.max_boxes,
        "length": args.length,
        "width": args.width,
        "height": args.height,
        "resolution": args.resolution,
        "noise": not args.no_noise,
        "duration": args.duration,
        "position_threshold": args.position_threshold,
        "rotation_threshold": args.rotation_threshold,
    }
    if args.labeller is not None:
        options["labeller"] = args.labeller
    executor = default_executor(args.workers) if args.workers else None
    try:
        ds = generate_dataset(
            args.out,
            args.scenes,
            args.seed,
            executor=executor,
            progress=not args.quiet,
            **options,
        )
    finally:
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)
    if not args.quiet:
        scenes = ds.manifest["scenes"]
        boxes = sum(s["num_boxes"] for s in scenes)
        supports = sum(s["num_supports"] for s in scenes)
        print(
            f"{len(ds)} scenes in {ds.directory}: {boxes} boxes, {supports} support relations, "
            f"{sum(s['num_detectable'] for s in scenes)} detectable boxes"
        )
    return 0
