"""What ``prsr train`` prints and records (private): the summary of ``--evaluate`` (the
Fig. 5a protocol), the box types of a data set and the command line of a model."""

from __future__ import annotations

from pathlib import Path


def print_report(result: dict) -> None:
    """Print the split, the paper's Fig. 5a rates and each classifier's rates and calibration."""
    counts = result["counts"]
    print(
        f"split by configuration: {len(result['split']['train'])} training scenes "
        f"({counts['train_pairs']} pairs, {counts['train_supp']} SUPP), "
        f"{len(result['split']['test'])} test scenes ({counts['test_pairs']} pairs of "
        f"{counts['test_sets']} ISets, {counts['test_supp']} SUPP)"
    )
    paper = result["paper"]
    header = f"{'classifier':<30}{'SUPP':>8}{'not SUPP':>10}{'BER':>8}{'Brier':>8}{'ECE':>8}"
    print(header)
    print(
        f"{'paper, Fig. 5a':<30}{100 * paper['supp_success']:>7.1f}%"
        f"{100 * paper['not_supp_success']:>9.1f}%"
        f"{100 * (1 - (paper['supp_success'] + paper['not_supp_success']) / 2):>7.1f}%"
    )
    for name, r in result["results"].items():
        print(
            f"{name}: ROC AUC {r['roc_auc']:.4f}; SUPP success at the paper's not-SUPP rate "
            f"{100 * r['roc']['supp_success_at_paper_not_supp']:.1f}%"
        )
    for name, r in result["results"].items():
        for label, rates in ((f"{name} @0.5", r), (f"{name} @prior", r["at_prior"])):
            extra = f"{r['brier']:>8.4f}{r['ece']:>8.4f}" if rates is r else ""
            print(
                f"{label:<30}{100 * rates['supp_success']:>7.1f}%"
                f"{100 * rates['not_supp_success']:>9.1f}%"
                f"{100 * rates['balanced_error_rate']:>7.1f}%{extra}"
            )


def box_types(dataset) -> list:
    types = dataset.params.get("layout", {}).get("box_types", [])
    return [[*map(float, size), float(mass)] for size, mass in types]


def command_line(args) -> str:
    """The options that made the model, as a ``prsr train`` line (recorded in the file)."""
    parts = ["prsr train", f"--data {Path(args.data).name}"]
    for name in (
        "classifier",
        "pairs",
        "set_size",
        "num_sets",
        "pair_seed",
        "d",
        "sigma",
        "normaliser",
        "C",
        "gamma",
        "cv",
        "class_weight",
        "calibration",
        "scoring",
        "model_seed",
    ):
        value = getattr(args, name)
        if value is not None:
            parts.append(f"--{name.replace('_', '-')} {value}")
    return " ".join(parts)
