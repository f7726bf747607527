"""Training data and the paper's evaluation protocol for the support classifier.

The paper (Section V.A) simulates 200 containers of 30-40 cartons of two sizes,
draws incomplete sets (ISets) of 5 boxes seen by the sensor, labels every ordered
pair of an ISet by the removal test, trains on 70 % and validates on 30 %.  Here
the split is by configuration (no test scene is ever seen in training) and the
hyper-parameter folds are grouped by scene too.

A *scene* is anything with ``boxes`` (n prsr.Box), ``points`` (N, 3), ``support``
((n, n) bool, ``support[i, j]`` = i supports j) and ``detectable`` (indices), as
:class:`prsr.sim.SimulatedScene`.  Nothing here imports the simulator.
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from sklearn.metrics import (
    brier_score_loss,
    confusion_matrix,
    log_loss,
    roc_auc_score,
    roc_curve,
)

from ._validation import check_random_state
from .exceptions import InvalidInputError
from .features import NUM_FEATURES, check_feature_params, ordered_pairs, pair_features

#: The paper's Fig. 5a: percentages of SUPP and not-SUPP validation pairs classified right.
PAPER_FIG5A = {"supp_success": 0.784, "not_supp_success": 0.875}


@dataclass
class PairDataset:
    """Labelled ordered pairs of boxes.

    Attributes
    ----------
    X : ndarray of shape (m, 19)
        Pair features F[i, j] (:func:`prsr.features.pair_features`).
    y : ndarray of bool, shape (m,)
        True where box i supports box j.
    scene : ndarray of int, shape (m,)
        Index of the pair's scene in the list given to :func:`pair_dataset`.
    pairs : ndarray of int, shape (m, 2)
        (i, j) as indices into that scene's boxes.
    set_id : ndarray of int, shape (m,)
        Running number of the incomplete set the pair came from (-1: all pairs).
    """

    X: np.ndarray
    y: np.ndarray
    scene: np.ndarray
    pairs: np.ndarray
    set_id: np.ndarray
    feature_params: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.y)

    def subset(self, mask) -> PairDataset:
        """The pairs selected by a boolean mask or index array."""
        return PairDataset(
            self.X[mask],
            self.y[mask],
            self.scene[mask],
            self.pairs[mask],
            self.set_id[mask],
            dict(self.feature_params),
        )

    def unique(self) -> PairDataset:
        """Each (scene, i, j) once (ISets of one scene share pairs)."""
        keys = np.column_stack([self.scene, self.pairs])
        _, first = np.unique(keys, axis=0, return_index=True)
        return self.subset(np.sort(first))


def _check_scene(scene, k: int):
    for name in ("boxes", "points", "support", "detectable"):
        if not hasattr(scene, name):
            raise InvalidInputError(
                f"scenes[{k}] has no attribute {name!r}: a scene needs boxes, points, support "
                "and detectable (as prsr.sim.SimulatedScene)."
            )
    n = len(scene.boxes)
    support = np.asarray(scene.support)
    if support.shape != (n, n):
        raise InvalidInputError(
            f"scenes[{k}].support must have shape ({n}, {n}) for its {n} boxes; got "
            f"{support.shape}."
        )
    return support.astype(bool)


def pair_dataset(
    scenes: Sequence,
    sets: Sequence[Sequence[Sequence[int]]] | None = None,
    *,
    d: float = 1.0,
    sigma: float = 0.5,
    normaliser: str = "density",
    progress: Callable | None = None,
) -> PairDataset:
    """Features and labels of the ordered pairs of boxes in incomplete sets.

    Parameters
    ----------
    scenes : sequence of scenes
        Objects with ``boxes``, ``points``, ``support`` and ``detectable``.
    sets : sequence, optional
        ``sets[k]`` lists the incomplete sets of ``scenes[k]`` (each a sequence of
        box indices, e.g. from ``prsr.sim.incomplete_sets``).  None takes every
        ordered pair of the scene's detectable boxes as one set.
    d, sigma, normaliser
        Feature parameters (:func:`prsr.features.dbaf`).
    progress : callable, optional
        Wraps the scene iterator (e.g. ``tqdm``).

    Returns
    -------
    PairDataset

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from prsr import Box
    >>> tower = SimpleNamespace(
    ...     boxes=[Box((1, 1, 1), (0, 1, 0.5)), Box((1, 1, 1), (0, 1, 1.5))],
    ...     points=np.zeros((0, 3)), support=np.array([[False, True], [False, False]]),
    ...     detectable=np.array([0, 1]))
    >>> data = pair_dataset([tower])
    >>> data.pairs.tolist(), data.y.tolist()
    ([[0, 1], [1, 0]], [True, False])
    """
    params = check_feature_params(d, sigma, normaliser)
    scenes = list(scenes)
    if sets is not None and len(sets) != len(scenes):
        raise InvalidInputError(
            f"sets must list the incomplete sets of each of the {len(scenes)} scenes; got "
            f"{len(sets)} entries."
        )
    X, y, scene_ids, pairs, set_ids = [], [], [], [], []
    running = 0
    iterator = range(len(scenes)) if progress is None else progress(range(len(scenes)))
    for k in iterator:
        scene = scenes[k]
        support = _check_scene(scene, k)
        n = len(scene.boxes)
        if sets is None:
            scene_sets = [np.asarray(scene.detectable, dtype=np.int64)]
            numbered = False
        else:
            scene_sets = [np.asarray(s, dtype=np.int64) for s in sets[k]]
            numbered = True
        members = np.unique(np.concatenate(scene_sets)) if scene_sets else np.zeros(0, int)
        if len(members) and (members.min() < 0 or members.max() >= n):
            raise InvalidInputError(
                f"sets[{k}] names box indices outside 0..{n - 1}: {members.tolist()}."
            )
        # DBAF depends only on the box and the cloud: compute once per scene
        F = pair_features([scene.boxes[i] for i in members], scene.points, **params)
        where = {int(b): a for a, b in enumerate(members)}
        for s in scene_sets:
            if len(np.unique(s)) != len(s):
                raise InvalidInputError(f"sets[{k}] has a set with repeated boxes: {s.tolist()}.")
            rows, cols = ordered_pairs(len(s))
            local = np.array([where[int(b)] for b in s], dtype=np.int64)
            X.append(F[local[rows], local[cols]])
            y.append(support[s[rows], s[cols]])
            pairs.append(np.column_stack([s[rows], s[cols]]))
            scene_ids.append(np.full(len(rows), k))
            set_ids.append(np.full(len(rows), running if numbered else -1))
            running += 1
    if not X:
        return PairDataset(
            np.zeros((0, NUM_FEATURES)),
            np.zeros(0, bool),
            np.zeros(0, int),
            np.zeros((0, 2), int),
            np.zeros(0, int),
            params,
        )
    return PairDataset(
        np.concatenate(X),
        np.concatenate(y),
        np.concatenate(scene_ids),
        np.concatenate(pairs),
        np.concatenate(set_ids),
        params,
    )


def split_by_configuration(
    num_scenes: int, test_fraction: float = 0.3, random_state=None
) -> tuple[np.ndarray, np.ndarray]:
    """Random train / test split of scene indices (the paper's 70/30, by configuration).

    >>> train, test = split_by_configuration(10, 0.3, random_state=0)
    >>> len(train), len(test), sorted([*train, *test]) == list(range(10))
    (7, 3, True)
    """
    if not 0.0 < test_fraction < 1.0:
        raise InvalidInputError(f"test_fraction must be in (0, 1); got {test_fraction!r}.")
    if num_scenes < 2:
        raise InvalidInputError(f"a split needs at least 2 scenes; got {num_scenes}.")
    order = check_random_state(random_state).permutation(num_scenes)
    n_test = min(num_scenes - 1, max(1, round(test_fraction * num_scenes)))
    return np.sort(order[n_test:]), np.sort(order[:n_test])


# ------------------------------------------------------------------------- metrics


def expected_calibration_error(y_true, p, n_bins: int = 10) -> float:
    """Expected calibration error over equal-width probability bins.

    :math:`\\sum_b (n_b / n) |\\bar y_b - \\bar p_b|`, the gap between the mean
    predicted probability and the observed frequency in each bin.

    >>> expected_calibration_error([0, 1, 1, 0], [0.0, 1.0, 1.0, 0.0])
    0.0
    >>> round(expected_calibration_error([0, 0], [0.3, 0.3]), 6)
    0.3
    """
    y_true = np.asarray(y_true, dtype=float)
    p = np.asarray(p, dtype=float)
    if len(y_true) == 0:
        return math.nan
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    which = np.clip(np.digitize(p, edges[1:-1]), 0, n_bins - 1)
    total = 0.0
    for b in range(n_bins):
        mask = which == b
        if mask.any():
            total += mask.mean() * abs(y_true[mask].mean() - p[mask].mean())
    return float(total)


def reliability_curve(y_true, p, n_bins: int = 10) -> dict:
    """Per-bin mean predicted probability, observed frequency and count (equal-width bins)."""
    y_true = np.asarray(y_true, dtype=float)
    p = np.asarray(p, dtype=float)
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    which = np.clip(np.digitize(p, edges[1:-1]), 0, n_bins - 1)
    count = np.bincount(which, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_p = np.bincount(which, weights=p, minlength=n_bins) / count
        freq = np.bincount(which, weights=y_true, minlength=n_bins) / count
    return {"edges": edges, "mean_predicted": mean_p, "frequency": freq, "count": count}


def classification_report(y_true, p, threshold: float = 0.5) -> dict:
    """Confusion matrix, per-class success rates, balanced error rate and calibration.

    Parameters
    ----------
    y_true : array_like of bool, shape (m,)
        True = SUPP.
    p : array_like of shape (m,)
        Predicted P(SUPP).
    threshold : float, default 0.5
        Pairs with ``p >= threshold`` are classified SUPP.

    Returns
    -------
    dict
        ``confusion`` [[TN, FP], [FN, TP]] (rows: true not-SUPP, SUPP),
        ``supp_success`` (TPR), ``not_supp_success`` (TNR), ``balanced_error_rate``,
        ``accuracy``, ``brier``, ``ece``, ``log_loss``, ``roc_auc``, ``n``.

    Examples
    --------
    >>> r = classification_report([True, True, False, False], [0.9, 0.4, 0.2, 0.1])
    >>> r["confusion"], r["supp_success"], r["balanced_error_rate"]
    ([[2, 0], [1, 1]], 0.5, 0.25)
    """
    y_true = np.asarray(y_true, dtype=bool)
    p = np.asarray(p, dtype=float)
    pred = p >= threshold
    cm = confusion_matrix(y_true, pred, labels=[False, True])
    tn, fp, fn, tp = (int(v) for v in cm.ravel())
    tpr = tp / (tp + fn) if tp + fn else math.nan
    tnr = tn / (tn + fp) if tn + fp else math.nan
    both = y_true.any() and (~y_true).any()
    return {
        "n": len(y_true),
        "confusion": [[tn, fp], [fn, tp]],
        "supp_success": tpr,
        "not_supp_success": tnr,
        "balanced_error_rate": 1.0 - 0.5 * (tpr + tnr),
        "accuracy": float((pred == y_true).mean()) if len(y_true) else math.nan,
        "brier": float(brier_score_loss(y_true, p)) if len(y_true) else math.nan,
        "ece": expected_calibration_error(y_true, p),
        "log_loss": float(log_loss(y_true, p, labels=[False, True])) if both else math.nan,
        "roc_auc": float(roc_auc_score(y_true, p)) if both else math.nan,
    }


def positive_probabilities(classifier, X) -> np.ndarray:
    """The column of ``predict_proba`` for class True (or 1)."""
    classes = list(classifier.classes_)
    column = next(k for k, c in enumerate(classes) if c == 1)
    return classifier.predict_proba(X)[:, column]


def fit_and_report(
    classifier, train: PairDataset, test: PairDataset, *, groups=True, rules=("prior", "tuned")
) -> dict:
    """Fit on ``train`` (folds grouped by scene where supported), report on ``test``.

    The report is at ``P >= 0.5`` and, under ``at_<rule>``, at each rule of
    :func:`prsr.thresholds.threshold_rule` (thresholds from ``train`` only).
    """
    t0 = time.perf_counter()
    if groups and "groups" in inspect.signature(classifier.fit).parameters:
        classifier.fit(train.X, train.y, groups=train.scene)
    else:
        classifier.fit(train.X, train.y)
    fit_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    p = positive_probabilities(classifier, test.X)
    predict_s = time.perf_counter() - t0
    report = classification_report(test.y, p)
    # Rules fixed from the training pairs only (prsr.thresholds): "prior" (p >= training
    # SUPP rate, the Bayes rule for the balanced error under calibrated p) and "tuned"
    # (best balanced accuracy over folds of the training scenes); p itself is unchanged.
    from .thresholds import threshold_rule

    for rule in rules:
        note = ""
        try:
            fixed = threshold_rule(classifier, train.X, train.y, rule, groups=train.scene)
        except InvalidInputError as error:  # too little data to tune: the prior rule, said so
            fixed = threshold_rule(classifier, train.X, train.y, "prior")
            note = f"{error} The prior rule was used instead."
        at = classification_report(test.y, p, threshold=fixed.threshold)
        report[f"at_{rule}"] = {
            key: at[key]
            for key in ("confusion", "supp_success", "not_supp_success", "balanced_error_rate")
        }
        report[f"at_{rule}"]["threshold"] = float(fixed.threshold)
        if note:
            report[f"at_{rule}"]["note"] = note
    report.update(
        fit_seconds=fit_s,
        predict_seconds_per_pair=predict_s / max(1, len(test)),
        n_train=len(train),
        n_train_supp=int(train.y.sum()),
        n_test_supp=int(test.y.sum()),
    )
    if hasattr(classifier, "best_params_"):
        report["best_params"] = dict(classifier.best_params_)
    report["reliability"] = {k: v.tolist() for k, v in reliability_curve(test.y, p).items()}
    report["roc"] = roc_summary(test.y, p)
    return report


def roc_summary(y_true, p) -> dict:
    """ROC curve and the SUPP success rate at the paper's not-SUPP success rate.

    ``supp_success_at_paper_not_supp`` reads the curve at a not-SUPP rate of at least
    87.5 % (Fig. 5a): a comparison at a matched operating point, whose threshold is
    read off the test pairs themselves, so it describes the ranking, not a rule.
    """
    y_true = np.asarray(y_true, dtype=bool)
    if y_true.all() or not y_true.any():
        return {"fpr": [], "tpr": [], "supp_success_at_paper_not_supp": math.nan}
    fpr, tpr, _ = roc_curve(y_true, p)
    ok = 1.0 - fpr >= PAPER_FIG5A["not_supp_success"]
    return {
        "fpr": fpr.tolist(),
        "tpr": tpr.tolist(),
        "supp_success_at_paper_not_supp": float(tpr[ok].max()),
    }


# ------------------------------------------------------------------------ protocol


def _default_draw_sets():
    from .sim import incomplete_sets

    return incomplete_sets


def draw_incomplete_sets(scenes, *, set_size=5, num_sets=1, random_state=None, draw_sets=None):
    """Incomplete sets of detected boxes for every scene, from one seeded stream.

    ``draw_sets(scene, size=..., num_sets=..., random_state=...)`` defaults to
    ``prsr.sim.incomplete_sets`` (the simulator's definition of the paper's ISets).
    A scene with at most ``set_size`` detected boxes has no incomplete set of that
    size and gets none; one with fewer than ``num_sets`` distinct sets gets them all.
    """
    draw = _default_draw_sets() if draw_sets is None else draw_sets
    rng = check_random_state(random_state)
    out = []
    for scene in scenes:
        seen = len(scene.detectable)
        if seen <= set_size:  # no strict subset of this size: the scene gives no ISet
            out.append([])
            continue
        count = min(num_sets, math.comb(seen, set_size))
        out.append(
            [np.asarray(s) for s in draw(scene, size=set_size, num_sets=count, random_state=rng)]
        )
    return out


def training_pairs(
    scenes,
    *,
    pairs="sets",
    set_size=5,
    num_sets=1,
    random_state=None,
    draw_sets=None,
    progress=None,
    **feature_params,
) -> PairDataset:
    """The training pairs of some scenes: from incomplete sets (the paper) or all pairs.

    ``pairs="sets"`` takes the distinct ordered pairs of ``num_sets`` ISets of
    ``set_size`` detected boxes per scene; ``pairs="all"`` every ordered pair of
    detected boxes (the same distribution of pairs, more of them).
    """
    if pairs not in ("sets", "all"):
        raise InvalidInputError(f"pairs must be 'sets' or 'all'; got {pairs!r}.")
    sets = None
    if pairs == "sets":
        sets = draw_incomplete_sets(
            scenes,
            set_size=set_size,
            num_sets=num_sets,
            random_state=random_state,
            draw_sets=draw_sets,
        )
    return pair_dataset(scenes, sets, progress=progress, **feature_params).unique()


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
        its nearest detected neighbours (:func:`prsr.local_sets.local_incomplete_sets`).
        Ignored when ``draw_sets`` is given.
    not_supp_per_supp : float, optional
        Keep every SUPP pair and this many not-SUPP pairs per SUPP pair, drawn at
        random, in the training and the test pairs alike
        (:func:`prsr.pair_sampling.subsample_not_supp`; the paper's mix is 2).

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
        from .local_sets import local_incomplete_sets as draw_sets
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
        from .pair_sampling import subsample_not_supp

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


# ------------------------------------------------------------------------- figures


def plot_confusion(report: dict, path, title: str = "") -> None:
    """Save the confusion matrix of a report in the layout of the paper's Fig. 5a."""
    import matplotlib.pyplot as plt

    from .plotting import plot_confusion_matrix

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


def train_support_classifier(
    scenes: Sequence,
    classifier=None,
    *,
    pairs: str = "sets",
    set_size: int = 5,
    num_sets: int = 1,
    random_state=0,
    draw_sets=None,
    progress=None,
    metadata: dict | None = None,
    **feature_params,
):
    """Fit a support classifier on the pairs of some scenes and record how.

    Parameters
    ----------
    scenes : sequence of scenes
    classifier : unfitted classifier, optional
        Default: ``SupportClassifier(random_state=<derived from random_state>)``.
    pairs, set_size, num_sets
        Which pairs to train on (:func:`training_pairs`).
    random_state : int or Generator
        Seeds the incomplete sets (and the default classifier).
    metadata : dict, optional
        Extra entries for the model's ``metadata_`` (box types, data seeds, ...).

    Returns
    -------
    classifier
        Fitted, with ``metadata_`` holding the feature parameters, the pair
        settings, the counts and ``metadata``; :func:`prsr.classifier.save_classifier`
        writes it all.
    """
    from .classifier import SupportClassifier

    params = check_feature_params(**feature_params)
    rng = check_random_state(random_state)
    scenes = list(scenes)  # a data set on disk is read once
    if classifier is None:
        classifier = SupportClassifier(random_state=int(rng.integers(2**31 - 1)))
    data = training_pairs(
        scenes,
        pairs=pairs,
        set_size=set_size,
        num_sets=num_sets,
        random_state=rng,
        draw_sets=draw_sets,
        progress=progress,
        **params,
    )
    if "groups" in inspect.signature(classifier.fit).parameters:
        classifier.fit(data.X, data.y, groups=data.scene)
    else:
        classifier.fit(data.X, data.y)
    meta = dict(metadata or {})
    meta["features"] = params
    meta.setdefault("training", {}).update(
        pairs=pairs,
        set_size=set_size,
        num_sets=num_sets,
        num_scenes=len(scenes),
        num_pairs=len(data),
        num_supp=int(data.y.sum()),
    )
    classifier.metadata_ = meta
    return classifier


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
