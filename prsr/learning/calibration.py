"""How good a support classifier is: its confusion, calibration (reliability curve,
expected calibration error, Brier score, log loss) and ROC summary on labelled pairs."""

from __future__ import annotations

import inspect
import math
import time

import numpy as np
from sklearn.calibration import calibration_curve
from sklearn.metrics import (
    brier_score_loss,
    confusion_matrix,
    log_loss,
    roc_auc_score,
    roc_curve,
)

from ..exceptions import InvalidInputError
from .pairs import PairDataset
from .probabilities import positive_column
from .thresholds import threshold_rule


def expected_calibration_error(y_true, p, n_bins: int = 10) -> float:
    """Expected calibration error over equal-width probability bins.

    :math:`\\sum_b (n_b / n) |\\bar y_b - \\bar p_b|`, the gap between the mean
    predicted probability and the observed frequency in each bin of
    :func:`reliability_curve`.

    >>> expected_calibration_error([0, 1, 1, 0], [0.0, 1.0, 1.0, 0.0])
    0.0
    >>> round(expected_calibration_error([0, 0], [0.3, 0.3]), 6)
    0.3
    """
    if len(y_true) == 0:
        return math.nan
    curve = reliability_curve(y_true, p, n_bins)
    seen = curve["count"] > 0
    weight = curve["count"][seen] / curve["count"].sum()
    gap = np.abs(curve["frequency"][seen] - curve["mean_predicted"][seen])
    return float(np.sum(weight * gap))


def reliability_curve(y_true, p, n_bins: int = 10) -> dict:
    """Per-bin mean predicted probability, observed frequency and count (equal-width bins).

    The means are :func:`sklearn.calibration.calibration_curve` (``strategy="uniform"``);
    empty bins get NaN.  A probability on an inner edge falls in the lower bin, as there.

    Examples
    --------
    >>> curve = reliability_curve([0, 1, 1], [0.15, 0.15, 0.95])
    >>> curve["count"].tolist()
    [0, 2, 0, 0, 0, 0, 0, 0, 0, 1]
    >>> [round(float(f), 2) for f in curve["frequency"] if f == f]  # the non-empty bins
    [0.5, 1.0]
    >>> [round(float(m), 2) for m in curve["mean_predicted"] if m == m]
    [0.15, 0.95]
    """
    y_true = np.asarray(y_true, dtype=float)
    p = np.asarray(p, dtype=float)
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    count = np.bincount(np.searchsorted(edges[1:-1], p), minlength=n_bins)
    mean_p = np.full(n_bins, np.nan)
    freq = np.full(n_bins, np.nan)
    if len(p):
        # calibration_curve returns the non-empty bins only, in order
        freq[count > 0], mean_p[count > 0] = calibration_curve(
            y_true, p, n_bins=n_bins, strategy="uniform"
        )
    return {"edges": edges, "mean_predicted": mean_p, "frequency": freq, "count": count}


def class_balanced_error(y_true, y_pred) -> float:
    """Mean over the classes present of the share of their pairs predicted wrong.

    The balanced error rate of Eq. 16 (:func:`prsr.experiments.metrics.balanced_error_rate`
    on a set's P, :func:`classification_report` on labelled pairs); with one class only,
    that class's error rate.  NaN without pairs.

    >>> class_balanced_error([True, True, False, False], [True, False, False, False])
    0.25
    """
    y_true = np.asarray(y_true, dtype=bool)
    y_pred = np.asarray(y_pred, dtype=bool)
    rates = [np.mean(y_pred[y_true == c] != c) for c in (True, False) if (y_true == c).any()]
    return float(np.mean(rates)) if rates else math.nan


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
        # NaN unless both classes are present (the rates of both are needed)
        "balanced_error_rate": class_balanced_error(y_true, pred) if both else math.nan,
        "accuracy": float((pred == y_true).mean()) if len(y_true) else math.nan,
        "brier": float(brier_score_loss(y_true, p)) if len(y_true) else math.nan,
        "ece": expected_calibration_error(y_true, p),
        "log_loss": float(log_loss(y_true, p, labels=[False, True])) if both else math.nan,
        "roc_auc": float(roc_auc_score(y_true, p)) if both else math.nan,
    }


def positive_probabilities(classifier, X) -> np.ndarray:
    """The column of ``predict_proba`` for class True (or 1), see :func:`positive_column`."""
    return classifier.predict_proba(X)[:, positive_column(classifier)]


def fit_and_report(
    classifier, train: PairDataset, test: PairDataset, *, groups=True, rules=("prior", "tuned")
) -> dict:
    """Fit on ``train`` (folds grouped by scene where supported), report on ``test``.

    The report is at ``P >= 0.5`` and, under ``at_<rule>``, at each rule of
    :func:`prsr.learning.thresholds.threshold_rule` (thresholds from ``train`` only).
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
    # Rules fixed from the training pairs only (prsr.learning.thresholds): "prior" (p >=
    # training SUPP rate, the Bayes rule for the balanced error under calibrated p) and
    # "tuned" (best balanced accuracy over folds of the training scenes); p is unchanged.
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


#: The paper's Fig. 5a: percentages of SUPP and not-SUPP validation pairs classified right.
PAPER_FIG5A = {"supp_success": 0.784, "not_supp_success": 0.875}
