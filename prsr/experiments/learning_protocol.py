"""The paper's evaluation protocol of the support classifier (Section V.A, Fig. 5a):
train on 70 % of the configurations, validate on the other 30 %, and its figures."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import check_random_state
from ..exceptions import InvalidInputError
from ..learning.calibration import PAPER_FIG5A, fit_and_report
from ..learning.features import check_feature_params
from ..learning.pair_sampling import subsample_not_supp
from ..learning.pairs import pair_dataset, split_by_configuration, training_pairs
from ..plotting import plot_confusion_matrix
from ..scene.incomplete import draw_incomplete_sets
from ..scene.local_sets import local_incomplete_sets


def evaluate_protocol(
    scenes: Sequence,
    classifiers: dict,
    *,
    test_fraction: float = 0.3,
    set_size: int = 5,
    num_sets: int = 1,
    train_pairs: str = "sets",
    train_num_sets: int | None = None,
    random_state=0,
    draw_sets=None,
    protocol: str = "random",
    not_supp_per_supp: float | None = None,
    progress=None,
    **feature_params,
) -> dict:
    """The paper's Fig. 5a protocol: split by configuration, train, validate on unseen scenes.

    Parameters
    ----------
    scenes : sequence of scenes
    classifiers : dict of name -> unfitted binary classifier
        All are fitted on the same training pairs and scored on the same test pairs.
    test_fraction : float, default 0.3
        Share of the configurations held out (the paper's 30 %).
    set_size, num_sets : int
        ISets of ``set_size`` detected boxes, ``num_sets`` per test scene.
    train_pairs : {"sets", "all"}
        Training pairs from ISets (``train_num_sets`` per scene, default
        ``num_sets``) or every detected pair of the training scenes.
    random_state : int or Generator
        Seeds the split, the ISets and the subsampling (classifiers carry their own
        seeds).
    protocol : {"random", "local"}, default "random"
        ISets of random detected boxes (the paper) or local ones, a detected box and
        its nearest detected neighbours
        (:func:`prsr.scene.local_sets.local_incomplete_sets`).  Ignored when
        ``draw_sets`` is given.
    not_supp_per_supp : float, optional
        Keep every SUPP pair and this many not-SUPP pairs per SUPP pair, drawn at
        random, in the training and the test pairs alike
        (:func:`prsr.learning.pair_sampling.subsample_not_supp`; the paper's mix is 2).

    Returns
    -------
    dict
        ``split`` (scene indices), ``counts``, ``results`` (name ->
        :func:`fit_and_report` dict), ``paper`` (:data:`PAPER_FIG5A`).

    References
    ----------
    .. [1] Mojtahedzadeh et al., ICRA 2014, Section V.A and Fig. 5a.
    """
    if protocol not in ("random", "local"):
        raise InvalidInputError(f"protocol must be 'random' or 'local'; got {protocol!r}.")
    if draw_sets is None and protocol == "local":
        draw_sets = local_incomplete_sets
    rng = check_random_state(random_state)
    scenes = list(scenes)
    train_idx, test_idx = split_by_configuration(len(scenes), test_fraction, rng)
    train_scenes = [scenes[k] for k in train_idx]
    test_scenes = [scenes[k] for k in test_idx]
    test_sets = draw_incomplete_sets(
        test_scenes, set_size=set_size, num_sets=num_sets, random_state=rng, draw_sets=draw_sets
    )
    test = pair_dataset(test_scenes, test_sets, progress=progress, **feature_params)
    train = training_pairs(
        train_scenes,
        pairs=train_pairs,
        set_size=set_size,
        num_sets=num_sets if train_num_sets is None else train_num_sets,
        random_state=rng,
        draw_sets=draw_sets,
        progress=progress,
        **feature_params,
    )
    if not_supp_per_supp is not None:
        test = subsample_not_supp(test, not_supp_per_supp, rng)
        train = subsample_not_supp(train, not_supp_per_supp, rng)
    results = {name: fit_and_report(clf, train, test) for name, clf in classifiers.items()}
    return {
        "split": {"train": train_idx.tolist(), "test": test_idx.tolist()},
        "counts": {
            "train_pairs": len(train),
            "train_supp": int(train.y.sum()),
            "test_pairs": len(test),
            "test_supp": int(test.y.sum()),
            "test_sets": sum(len(s) for s in test_sets),
        },
        "settings": {
            "test_fraction": test_fraction,
            "set_size": set_size,
            "num_sets": num_sets,
            "train_pairs": train_pairs,
            "protocol": protocol,
            "not_supp_per_supp": not_supp_per_supp,
            "train_num_sets": num_sets if train_num_sets is None else train_num_sets,
            "features": check_feature_params(**feature_params),
        },
        "results": results,
        "paper": dict(PAPER_FIG5A),
    }


def plot_confusion(report: dict, path, title: str = "") -> None:
    """Save the confusion matrix of a report in the layout of the paper's Fig. 5a."""
    import matplotlib.pyplot as plt

    (tn, fp), (fn, tp) = report["confusion"]
    ax = plot_confusion_matrix([[tp, fn], [fp, tn]], title=title or None)
    ax.figure.savefig(path, dpi=120)
    plt.close(ax.figure)


def plot_reliability(reports: dict, path) -> None:
    """Reliability diagram: observed SUPP frequency against mean predicted probability."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.2, 4.0))
    ax.plot([0, 1], [0, 1], color="grey", lw=1, ls="--", label="perfectly calibrated")
    for name, report in reports.items():
        curve = report["reliability"]
        count = np.asarray(curve["count"])
        keep = count > 0
        ax.plot(
            np.asarray(curve["mean_predicted"])[keep],
            np.asarray(curve["frequency"])[keep],
            marker="o",
            label=f"{name} (ECE {report['ece']:.3f})",
        )
    ax.set_xlabel("mean predicted P(SUPP)")
    ax.set_ylabel("observed SUPP frequency")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_roc(reports: dict, path) -> None:
    """ROC curves of the reports, with the paper's Fig. 5a operating point."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.2, 4.0))
    for name, report in reports.items():
        curve = report["roc"]
        ax.plot(
            1.0 - np.asarray(curve["fpr"]),
            curve["tpr"],
            label=f"{name} (AUC {report['roc_auc']:.3f})",
        )
    ax.plot(
        [PAPER_FIG5A["not_supp_success"]],
        [PAPER_FIG5A["supp_success"]],
        "k*",
        markersize=10,
        label="paper, Fig. 5a",
    )
    ax.set_xlabel("not-SUPP success rate (specificity)")
    ax.set_ylabel("SUPP success rate (sensitivity)")
    ax.set_xlim(0.5, 1.0)
    ax.set_ylim(0.5, 1.0)
    ax.legend(fontsize=8, loc="lower left")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
