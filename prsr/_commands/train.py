"""``prsr train``: train the support classifier on simulated containers, or evaluate it.

Training data come from a data set folder written by ``prsr simulate`` (or made
here through the same ``prsr.sim.generate_dataset``, resumably).  ``--evaluate``
runs the paper's Fig. 5a protocol instead (70/30 split by configuration), for the
SVM and a gradient-boosting baseline, and writes a JSON report and figures.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from ..exceptions import InvalidInputError
from . import _cluster
from ._args import count, processes
from ._train_models import classifiers, make_classifier
from ._train_report import box_types, command_line

DEFAULT_OUT = "support_classifier.skops"


def _box_type(text: str):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4 or not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(
            f"a box type is SX,SY,SZ,MASS: three sizes in m and a mass in kg, all positive "
            f"(e.g. 0.6,0.4,0.4,10); got {text!r}"
        )
    return (tuple(values[:3]), values[3])


def register(sub) -> None:
    p = sub.add_parser(
        "train",
        help="train the support classifier on simulated containers (or --evaluate it)",
        description="Train P(SUPP(X, Y)) on the ordered pairs of incomplete sets of detected "
        "boxes in simulated containers (Mojtahedzadeh et al., ICRA 2014, Sections III.A and "
        "V.A) and save it as a model file for prsr.load_classifier. With --evaluate, run the "
        "paper's protocol (train on 70 % of the configurations, validate on the rest) for "
        "the SVM and a gradient-boosting baseline instead.",
    )
    data = p.add_argument_group("training data")
    data.add_argument(
        "--data",
        required=True,
        metavar="DIR",
        help="data set folder (prsr simulate). Made or completed there if it is missing "
        "or --scenes asks for it",
    )
    data.add_argument(
        "--accept-labeller",
        metavar="NAME",
        help="use a data set labelled by another rule than the default labeller",
    )
    data.add_argument("--scenes", type=count, help="number of scenes to simulate (default 200)")
    data.add_argument("--seed", type=int, help="data set seed when simulating (default 0)")
    data.add_argument(
        "--box-type",
        type=_box_type,
        action="append",
        metavar="SX,SY,SZ,MASS",
        help="a carton type to simulate, repeat for several (default: the simulator's two)",
    )
    data.add_argument("--min-boxes", type=count, help="fewest boxes per simulated scene")
    data.add_argument("--max-boxes", type=count, help="most boxes per simulated scene")
    data.add_argument("--workers", type=processes, help="simulation processes (default: all cores)")
    _cluster.add_option(data, "simulation of the data set")
    pairs = p.add_argument_group("pairs")
    pairs.add_argument(
        "--pairs",
        choices=["sets", "all"],
        default="sets",
        help="train on the pairs of incomplete sets (default) or on all detected pairs",
    )
    pairs.add_argument("--set-size", type=count, default=5, help="boxes per incomplete set (5)")
    pairs.add_argument(
        "--num-sets", type=count, default=5, help="incomplete sets per training scene (5)"
    )
    pairs.add_argument(
        "--test-sets", type=count, default=1, help="--evaluate: sets per test scene (1)"
    )
    pairs.add_argument("--pair-seed", type=int, default=0, help="seed of sets and split (0)")
    pairs.add_argument(
        "--protocol",
        choices=["random", "local", "both"],
        default="random",
        help="--evaluate: incomplete sets of random detected boxes (the paper's, default), "
        "local ones (a detected box and its nearest detected neighbours), or both side by "
        "side (written to REPORT/random and REPORT/local)",
    )
    pairs.add_argument(
        "--not-supp-ratio",
        type=float,
        metavar="R",
        help="--evaluate: keep every SUPP pair and R not-SUPP pairs per SUPP pair, drawn at "
        "random (the paper's Fig. 5a mix is 2), in training and test pairs alike",
    )
    feats = p.add_argument_group("features (Eq. 2-7)")
    feats.add_argument("--d", type=float, default=1.0, help="interest point offset in m (1.0)")
    feats.add_argument("--sigma", type=float, default=0.5, help="DBAF Gaussian width (0.5)")
    feats.add_argument("--normaliser", choices=["density", "paper"], default="density")
    model = p.add_argument_group("classifier")
    model.add_argument(
        "--classifier",
        choices=["svm", "hist-gradient-boosting"],
        default="svm",
        help="model to train: the paper's SVM (default) or scikit-learn's "
        "HistGradientBoostingClassifier (better with --pairs all, see docs/learning.md)",
    )
    model.add_argument("--C", type=float, help="fix the SVM's C (default: grid search)")
    model.add_argument("--gamma", type=float, help="fix the RBF gamma (default: grid search)")
    model.add_argument("--cv", type=count, default=10, help="cross-validation folds (10)")
    model.add_argument("--class-weight", choices=["none", "balanced"], default="none")
    model.add_argument(
        "--calibration", choices=["sigmoid", "isotonic", "libsvm"], default="sigmoid"
    )
    model.add_argument("--scoring", default="roc_auc", help="grid-search score (roc_auc)")
    model.add_argument("--model-seed", type=int, default=0, help="classifier seed (0)")
    out = p.add_argument_group("output")
    out.add_argument("--out", default=DEFAULT_OUT, help=f"model file ({DEFAULT_OUT})")
    out.add_argument("--evaluate", action="store_true", help="run the Fig. 5a protocol instead")
    out.add_argument("--report", metavar="DIR", help="--evaluate: folder for JSON and figures")
    out.add_argument(
        "--models",
        default="svm,hist-gradient-boosting",
        help="--evaluate: comma-separated classifiers to compare (svm, svm-libsvm, "
        "svm-balanced, hist-gradient-boosting)",
    )
    out.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=run)


def load_scenes(args, progress: bool, executor=None):
    """The data set of ``--data``, simulated first where asked or missing (through
    ``executor`` when given, e.g. a Dask cluster's)."""
    from ..sim import generate_dataset, load_dataset
    from ..sim.dataset import MANIFEST_NAME, default_executor

    directory = Path(args.data)
    wants_sim = any(
        v is not None
        for v in (args.scenes, args.seed, args.box_type, args.min_boxes, args.max_boxes)
    )
    if (directory / MANIFEST_NAME).exists() and not wants_sim:
        dataset = load_dataset(directory, accept_labeller=args.accept_labeller)
        if not dataset.complete:
            raise InvalidInputError(
                f"{directory} holds an incomplete data set ({len(dataset)} of "
                f"{dataset.manifest['num_scenes']} scenes); complete it with the same "
                "`prsr simulate` command, or pass --scenes/--seed to do it here."
            )
        return dataset
    if args.workers is not None and args.workers < 1:
        raise InvalidInputError(f"--workers must be at least 1; got {args.workers}.")
    options = _sim_options(args)
    own = default_executor(args.workers) if args.workers and executor is None else None
    try:
        return generate_dataset(
            directory,
            200 if args.scenes is None else args.scenes,
            0 if args.seed is None else args.seed,
            executor=executor or own,
            progress=progress,
            **options,
        )
    finally:
        if own is not None:
            own.shutdown(wait=True, cancel_futures=True)


def _sim_options(args) -> dict:
    options = {}
    if args.box_type:
        options["box_types"] = tuple(args.box_type)
    if args.min_boxes is not None:
        options["min_boxes"] = args.min_boxes
    if args.max_boxes is not None:
        options["max_boxes"] = args.max_boxes
    return options


def _check_before_work(args) -> bool:
    """Everything that can be checked before scenes are simulated or read.

    Returns whether the data set is to be simulated (its folder is made by the caller).
    """
    from ..io import check_output_folder, check_writable
    from ..scene.dataset import MANIFEST_NAME

    for name in ("C", "gamma"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InvalidInputError(
                f"--{name} must be a finite number > 0; got {value}. Leave it out to search it "
                "by cross-validation."
            )
    given = [f"--{k}" for k in ("C", "gamma") if getattr(args, k) is not None]
    if given and not args.evaluate and args.classifier != "svm":
        raise InvalidInputError(
            f"{' and '.join(given)} set the SVM; --classifier {args.classifier} has no such "
            "parameter. Drop them or use --classifier svm."
        )
    data = Path(args.data)
    if data.exists() and not data.is_dir():
        raise InvalidInputError(
            f"--data {data}: is a file; give the data set folder that `prsr simulate --out` "
            "wrote (or a new folder to simulate into)."
        )
    wants_sim = not (data / MANIFEST_NAME).exists() or any(
        v is not None
        for v in (args.scenes, args.seed, args.box_type, args.min_boxes, args.max_boxes)
    )
    if wants_sim:
        if args.scenes is not None and args.scenes < 1:
            raise InvalidInputError(f"--scenes must be at least 1; got {args.scenes}.")
        if args.seed is not None and args.seed < 0:
            raise InvalidInputError(f"--seed must be a non-negative integer; got {args.seed}.")
        if args.workers is not None and args.workers < 1:
            raise InvalidInputError(f"--workers must be at least 1; got {args.workers}.")
        from ..scene.simulation_options import make_options

        make_options(_sim_options(args))
    if args.not_supp_ratio is not None and not (
        math.isfinite(args.not_supp_ratio) and args.not_supp_ratio > 0
    ):
        raise InvalidInputError(
            f"--not-supp-ratio must be a finite number > 0; got {args.not_supp_ratio} (the "
            "paper's Fig. 5a mix is 2)."
        )
    for name in ("protocol", "not_supp_ratio"):
        if not args.evaluate and getattr(args, name) not in (None, "random"):
            raise InvalidInputError(
                f"--{name.replace('_', '-')} sets the --evaluate protocol; add --evaluate or "
                "drop it."
            )
    if args.evaluate:
        if args.report:
            check_output_folder(args.report, "--report")
    else:
        check_writable(args.out, "--out")
        out = Path(args.out)
        if out.resolve().parent == data.resolve() and (
            out.name == MANIFEST_NAME or out.suffix == ".npz"
        ):
            raise InvalidInputError(
                f"--out {out}: is a file of the data set --data {data}; writing the model "
                "there would replace it. Give --out another file name (e.g. model.skops)."
            )
    make_classifier(args)._validate_params()  # imports scikit-learn: after the cheap checks
    if args.evaluate:
        classifiers(args)
    return wants_sim


def run(args) -> int:
    from ..learning.features import check_feature_params

    params = check_feature_params(args.d, args.sigma, args.normaliser)
    for name in ("set_size", "num_sets", "test_sets", "cv"):
        if getattr(args, name) < (2 if name in ("set_size", "cv") else 1):
            raise InvalidInputError(
                f"--{name.replace('_', '-')} must be at least "
                f"{2 if name in ('set_size', 'cv') else 1}; got {getattr(args, name)}."
            )
    wants_sim = _check_before_work(args)
    _cluster.check_options(args, "--workers")

    from tqdm.auto import tqdm

    from ..io import check_output_folder
    from ..learning.model_file import save_classifier
    from ..learning.training import train_support_classifier

    client = _cluster.connect(args.scheduler) if args.scheduler else None
    if wants_sim:  # after the scheduler answered: nothing made in vain
        check_output_folder(Path(args.data), "--data")
    with _cluster.executor(client) as cluster:
        dataset = load_scenes(args, progress=not args.quiet, executor=cluster)

    def progress(it):
        return tqdm(it, desc="features", unit="scene", disable=args.quiet)

    if args.evaluate:
        from ._train_evaluate import evaluate  # loads the protocol's stack

        return evaluate(args, dataset, params, progress)
    if args.classifier == "svm":
        classifier = make_classifier(args)
    else:
        from sklearn.ensemble import HistGradientBoostingClassifier

        classifier = HistGradientBoostingClassifier(random_state=args.model_seed)
    clf = train_support_classifier(
        dataset,
        classifier,
        pairs=args.pairs,
        set_size=args.set_size,
        num_sets=args.num_sets,
        random_state=args.pair_seed,
        progress=progress,
        metadata={
            "box_types": box_types(dataset),
            "data": {"seed": dataset.seed, "num_scenes": len(dataset), "params": dataset.params},
        },
        **params,
    )
    clf.metadata_["training"].update(pair_seed=args.pair_seed, command=command_line(args))
    out = Path(args.out)
    save_classifier(clf, out)
    if not args.quiet:
        meta = clf.metadata_["training"]
        chosen = getattr(clf, "best_params_", None)
        print(
            f"trained {args.classifier} on {meta['num_pairs']} pairs ({meta['num_supp']} SUPP) "
            f"of {meta['num_scenes']} scenes"
            + (f"; {chosen}" if chosen else "")
            + f"; wrote {out} ({os.path.getsize(out)} bytes)"
        )
    return 0
