"""How good a support classifier is: its confusion, calibration (reliability curve,
expected calibration error, Brier score, log loss) and ROC summary on labelled pairs."""

from __future__ import annotations

import inspect
import math
import time

import numpy as np
from sklearn.metrics import (
    brier_score_loss,
    confusion_matrix,
    log_loss,
    roc_auc_score,
    roc_curve,
)

from .pairs import PairDataset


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


def fit_and_report(classifier, train: PairDataset, test: PairDataset, *, groups=True) -> dict:
    """Fit on ``train`` (folds grouped by scene where supported), report on ``test``."""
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
    # For calibrated p, "p >= training SUPP rate" is the rule with the least balanced
    # error (the Bayes rule under equal priors); chosen from training data only.
    prior = float(train.y.mean())
    balanced = classification_report(test.y, p, threshold=prior)
    report["at_prior"] = {
        key: balanced[key]
        for key in ("confusion", "supp_success", "not_supp_success", "balanced_error_rate")
    }
    report["at_prior"]["threshold"] = prior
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
