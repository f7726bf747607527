"""``prsr train --evaluate`` (private): the paper's Fig. 5a protocol for each kind of
incomplete set, its printed summary, ``report.json`` and figures.  Imported by
:mod:`prsr._commands.train` only when ``--evaluate`` runs (the CLI starts light)."""

from __future__ import annotations

import json
from pathlib import Path

from ..experiments.learning_protocol import (
    evaluate_protocol,
    plot_confusion,
    plot_reliability,
    plot_roc,
)
from ._train_models import classifiers
from ._train_report import box_types, print_report


def evaluate(args, dataset, params, progress) -> int:
    protocols = ["random", "local"] if args.protocol == "both" else [args.protocol]
    for protocol in protocols:
        if len(protocols) > 1 and not args.quiet:
            print(f"\n== {protocol} incomplete sets ==")
        report = args.report
        if report and len(protocols) > 1:
            report = str(Path(report) / protocol)
        evaluate_one(args, dataset, params, progress, protocol, report)
    return 0


def evaluate_one(args, dataset, params, progress, protocol, report) -> None:
    result = evaluate_protocol(
        dataset,
        classifiers(args),
        set_size=args.set_size,
        num_sets=args.test_sets,
        train_pairs=args.pairs,
        train_num_sets=args.num_sets,
        random_state=args.pair_seed,
        protocol=protocol,
        not_supp_per_supp=args.not_supp_ratio,
        progress=progress,
        **params,
    )
    result["data"] = {
        "directory": str(dataset.directory),
        "seed": dataset.seed,
        "num_scenes": len(dataset),
        "box_types": box_types(dataset),
    }
    if not args.quiet:
        print_report(result)
    if report:
        folder = Path(report)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "report.json").write_text(json.dumps(result, indent=1, default=float))
        for name, r in result["results"].items():
            plot_confusion(
                r["at_prior"],
                folder / f"confusion_{name}_prior.png",
                title=f"{name}, P >= {r['at_prior']['threshold']:.3f} (training SUPP rate)",
            )
            plot_confusion(
                r,
                folder / f"confusion_{name}.png",
                title=f"{name}, P >= 0.5, {len(result['split']['test'])} test scenes",
            )
            plot_confusion(
                r["at_tuned"],
                folder / f"confusion_{name}_tuned.png",
                title=f"{name}, P >= {r['at_tuned']['threshold']:.3f} (tuned on training folds)",
            )
        plot_reliability(result["results"], folder / "reliability.png")
        plot_roc(result["results"], folder / "roc.png")
        if not args.quiet:
            print(f"report and figures in {folder}")
