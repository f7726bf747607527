"""``prsr simulate``: generate a data set of simulated container scenes."""

from __future__ import annotations

import argparse

from ..exceptions import InvalidInputError
from . import _cluster, _user_scene
from ._args import count, processes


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
        "gravity, scanned from the door by a Kinect-like sensor and labelled with support "
        "relations (--labeller) "
        "(Mojtahedzadeh et al., ICRA 2014, Section V). One .npz file per scene and a "
        "manifest.json go to --out; rerunning with the same arguments resumes. With --scene, "
        "your own scene file (prsr.scene/1) is settled, scanned and labelled instead.",
    )
    p.add_argument("--scenes", type=count, help="number of scenes (paper: 200)")
    p.add_argument(
        "--scene",
        metavar="FILE",
        help="simulate your own scene file (prsr.scene/1) instead of random containers: "
        "writes OUT/settled.json, OUT/cloud.ply, OUT/simulation.json (support, settling), "
        "OUT/scene.npz",
    )
    p.add_argument("--seed", type=int, default=0, help="data set seed (default 0)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--min-boxes", type=count, help="fewest boxes per scene (30)")
    p.add_argument("--max-boxes", type=count, help="most boxes per scene (40)")
    p.add_argument("--length", type=float, help="container depth L in m (4.0)")
    p.add_argument("--width", type=float, help="container width W in m (2.35)")
    p.add_argument("--height", type=float, help="container height H in m (2.39)")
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
        "--workers", type=processes, default=None, help="worker processes (default: all cores)"
    )
    _user_scene.add_options(p)
    _cluster.add_option(p, "scenes")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..scene.simulation_options import make_options
    from ..sim import generate_dataset
    from ..sim.dataset import default_executor

    if args.scene is not None:
        return run_scene(args)
    if args.separate:
        raise InvalidInputError("--separate applies to --scene FILE; drop it or give --scene.")
    if args.scenes is None:
        raise InvalidInputError(
            "give --scenes N (random containers) or --scene FILE (your own scene)."
        )
    if args.workers is not None and args.workers < 1:
        raise InvalidInputError(f"--workers must be at least 1; got {args.workers}.")
    _cluster.check_options(args, "--workers")
    names = ("min_boxes", "max_boxes", "length", "width", "height")
    options = {k: getattr(args, k) for k in names if getattr(args, k) is not None}
    options.update(
        {
            "resolution": args.resolution,
            "noise": not args.no_noise,
            "duration": args.duration,
            "position_threshold": args.position_threshold,
            "rotation_threshold": args.rotation_threshold,
        }
    )
    if args.labeller is not None:
        options["labeller"] = args.labeller
    # Checked before any scene is simulated (and before worker processes start).
    if args.scenes < 1:
        raise InvalidInputError(f"--scenes must be at least 1; got {args.scenes}.")
    if args.seed < 0:
        raise InvalidInputError(f"--seed must be a non-negative integer; got {args.seed}.")
    from ..io import check_output_folder

    make_options(options, where="prsr simulate")  # bad options fail before connecting
    client = _cluster.connect(args.scheduler) if args.scheduler else None
    check_output_folder(args.out, "--out")  # after the scheduler answered: nothing made in vain
    executor = default_executor(args.workers) if args.workers else None
    try:
        with _cluster.executor(client) as cluster:
            ds = generate_dataset(
                args.out,
                args.scenes,
                args.seed,
                executor=cluster or executor,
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


# --------------------------------------------------------------------------- --scene

#: Format of ``simulation.json``, the report of ``prsr simulate --scene``.
SIMULATION_FORMAT = "prsr.simulation/1"
SCENE_OUTPUTS = ("settled.json", "cloud.ply", "simulation.json", "scene.npz")


def _save_cloud(path, points, point_box) -> None:
    """The cloud as binary PLY: vertex x, y, z (m) and ``box``, the index (in the scene
    file's order) of the box each point lies on, -1 for the container."""
    import numpy as np
    from plyfile import PlyData, PlyElement

    from .._files import atomic_target as _atomic_target

    vertex = np.empty(len(points), dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("box", "i4")])
    vertex["x"], vertex["y"], vertex["z"] = np.asarray(points, dtype=np.float64).reshape(-1, 3).T
    vertex["box"] = point_box
    with _atomic_target(path, suffix=".ply") as tmp:
        PlyData([PlyElement.describe(vertex, "vertex")]).write(tmp)


def run_scene(args) -> int:
    """``prsr simulate --scene FILE --out DIR``: settle, scan and label the user's scene."""
    import json
    from pathlib import Path

    import numpy as np

    from ..io import Scene, atomic_write_text, save_scene

    for flag, value in (
        ("--scenes", args.scenes),
        ("--min-boxes", args.min_boxes),
        ("--max-boxes", args.max_boxes),
        ("--workers", args.workers),
        ("--scheduler", args.scheduler),
    ):
        if value is not None:
            raise InvalidInputError(
                f"{flag} applies to random containers; --scene simulates the one scene of "
                f"{args.scene} here. Drop {flag}."
            )
    if args.seed < 0:
        raise InvalidInputError(f"--seed must be a non-negative integer; got {args.seed}.")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InvalidInputError(
            f"--out {out} is a file; with --scene it names a folder for {', '.join(SCENE_OUTPUTS)}."
        )
    extra = {
        "resolution": args.resolution,
        "noise": not args.no_noise,
        "duration": args.duration,
        "position_threshold": args.position_threshold,
        "rotation_threshold": args.rotation_threshold,
        "separate": args.separate,
    }
    if args.labeller is not None:
        extra["labeller"] = args.labeller
    given = {"width": args.width, "length": args.length, "height": args.height}
    scene, options = _user_scene.load(args.scene, given, extra)
    out.mkdir(parents=True, exist_ok=True)

    sim = _user_scene.simulate(scene, args.scene, options, args.seed)
    moves = _user_scene.settling(scene, sim)
    warnings = _user_scene.scene_warnings(scene, sim, moves, "simulate")
    c = sim.options.container
    frame = {"width": c.width, "length": c.length, "height": c.height}
    ids = list(scene.ids)
    save_scene(
        out / "settled.json",
        Scene(ids=scene.ids, boxes=sim.boxes, frame=frame, metadata=scene.metadata),
    )
    _save_cloud(out / "cloud.ply", sim.points, sim.point_box)
    sim.to_npz(out / "scene.npz")
    counts = np.bincount(sim.point_box[sim.point_box >= 0], minlength=sim.n)
    report = {
        "format": SIMULATION_FORMAT,
        "scene": str(args.scene),
        "ids": ids,
        "seed": sim.seed,
        "support": _user_scene.support_lists(ids, sim.support),
        "support_matrix": sim.support.astype(int).tolist(),
        "removal": {
            "displacement": sim.displacement.tolist(),
            "rotation": sim.rotation.tolist(),
        },
        "settling": moves,
        "warnings": warnings,
        "points": {
            "file": "cloud.ply",
            "count": len(sim.points),
            "container": int((sim.point_box < 0).sum()),
            "per_box": dict(zip(ids, counts.tolist(), strict=True)),
        },
        "detectable": [ids[k] for k in sim.detectable],
        "files": {
            "settled_scene": "settled.json",
            "cloud": "cloud.ply",
            "simulated_scene": "scene.npz",
        },
        "options": sim.params,
        "diagnostics": sim.diagnostics,
    }
    atomic_write_text(out / "simulation.json", json.dumps(report, indent=1) + "\n")
    for warning in warnings:
        _user_scene.warn(warning)
    if not args.quiet:
        k = int(np.argmax([m["translation"] for m in moves.values()]))
        top = moves[ids[k]]
        relations = "; ".join(
            f"{i!r} supports {', '.join(repr(j) for j in js)}"
            for i, js in report["support"].items()
            if js
        )
        print(
            f"simulated {sim.n} boxes of {args.scene}: settled in "
            f"{sim.diagnostics['settle_time']:.2f} s (largest move {ids[k]!r}: "
            f"{100 * top['translation']:.1f} cm, {top['rotation']:.1f} deg)"
        )
        print(
            f"{int(sim.support.sum())} support relations ({sim.labeller} labeller)"
            + (f": {relations}" if relations else "")
        )
        print(
            f"{len(sim.points)} points, {len(sim.detectable)} of {sim.n} boxes detectable; "
            f"written to {out}/ ({', '.join(SCENE_OUTPUTS)})"
        )
    return 0
