"""Decision rules on top of a calibrated support classifier, fixed from training data only.

The world model reads the calibrated probability ``P(SUPP)`` of a pair; a
confusion table needs a *rule* that turns it into SUPP / not-SUPP.  With 5 %
SUPP pairs and calibrated P, ``P >= 0.5`` asks for strong evidence, and the
rule that balances the two error rates sits much lower.  A rule reported against
test pairs must be fixed before looking at them, so each rule here is chosen on
the training pairs only and expressed with scikit-learn's threshold tools:

- ``"half"``: ``P >= 0.5``;
- ``"prior"``: ``P >= `` the training SUPP rate, the Bayes rule for the balanced
  error under calibrated P;
- ``"tuned"``: the threshold of the best balanced accuracy over cross-validation
  folds of the training pairs grouped by scene
  (:class:`sklearn.model_selection.TunedThresholdClassifierCV` on a copy of the
  classifier with its chosen hyper-parameters).

Every rule is a :class:`sklearn.model_selection.FixedThresholdClassifier` around
the fitted classifier, frozen (:class:`sklearn.frozen.FrozenEstimator`): its
``predict`` applies the threshold, and its ``predict_proba`` is the classifier's
own, unchanged, so the probabilities that feed the world model stay calibrated.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import clone
from sklearn.frozen import FrozenEstimator
from sklearn.model_selection import (
    FixedThresholdClassifier,
    StratifiedGroupKFold,
    StratifiedKFold,
    TunedThresholdClassifierCV,
)

from ..exceptions import InvalidInputError
from ._folds import fold_count

__all__ = ["RULES", "threshold_rule"]

#: The decision rules of :func:`threshold_rule`.
RULES = ("half", "prior", "tuned")


def _positive_label(classifier):
    classes = list(classifier.classes_)
    return next(c for c in classes if c == 1)


def _tuning_copy(classifier):
    """An unfitted copy with the fitted hyper-parameters fixed (no second grid search)."""
    copy = clone(classifier)
    best = getattr(classifier, "best_params_", None)
    if best and {"C", "gamma"} <= set(copy.get_params()):
        copy.set_params(C=best["C"], gamma=best["gamma"])
    return copy


def threshold_rule(
    classifier, X, y, rule: str = "prior", *, groups=None, cv: int = 5, random_state=0
) -> FixedThresholdClassifier:
    """A decision rule ``P(SUPP) >= t`` on a fitted classifier, ``t`` from training data.

    Parameters
    ----------
    classifier : fitted binary classifier with ``predict_proba``
        E.g. a :class:`prsr.classifier.SupportClassifier`; classes False / True.
    X : array_like of shape (m, n_features)
        The training pairs the classifier was fitted on (never the test pairs).
    y : array_like of bool, shape (m,)
        Their labels, True = SUPP.
    rule : {"half", "prior", "tuned"}, default "prior"
        See the module docstring.
    groups : array_like of shape (m,), optional
        Scene of each pair: the "tuned" folds then never split a scene.
    cv : int, default 5
        Folds of the "tuned" rule (fewer where fewer scenes hold a class).
    random_state : int, default 0
        Seeds the "tuned" folds.

    Returns
    -------
    sklearn.model_selection.FixedThresholdClassifier
        Fitted, around the frozen ``classifier``; ``threshold`` holds t.

    Examples
    --------
    >>> from sklearn.linear_model import LogisticRegression
    >>> X = np.arange(20.0)[:, None]
    >>> y = np.arange(20) >= 16
    >>> clf = LogisticRegression().fit(X, y)
    >>> r = threshold_rule(clf, X, y, "prior")
    >>> r.threshold, bool(np.array_equal(r.predict_proba(X), clf.predict_proba(X)))
    (0.2, True)
    """
    if rule not in RULES:
        raise InvalidInputError(f"rule must be one of {list(RULES)}; got {rule!r}.")
    y = np.asarray(y)
    if y.ndim != 1 or len(y) != len(X) or len(np.unique(y)) != 2:
        raise InvalidInputError(
            f"y must label each of the {len(X)} training pairs with both classes present; "
            f"got {len(y)} labels of {len(np.unique(y))} class(es)."
        )
    pos = _positive_label(classifier)
    if rule == "half":
        threshold = 0.5
    elif rule == "prior":
        threshold = float(np.mean(y == pos))
    else:
        k = fold_count(y, groups, cv)
        if k < 2:
            where = "scene" if groups is not None else "pair"
            raise InvalidInputError(
                f"rule='tuned' needs at least 2 folds with both classes; the {len(y)} training "
                f"pairs hold a class in only one {where}. Use rule='prior' or more training "
                "data."
            )
        if groups is not None:
            folds = StratifiedGroupKFold(k, shuffle=True, random_state=random_state)
            splits = list(folds.split(X, y, groups))
        else:
            folds = StratifiedKFold(k, shuffle=True, random_state=random_state)
            splits = list(folds.split(X, y))
        tuner = TunedThresholdClassifierCV(
            _tuning_copy(classifier),
            scoring="balanced_accuracy",
            response_method="predict_proba",
            cv=splits,
            refit=True,
        )
        try:
            threshold = float(tuner.fit(X, y).best_threshold_)
        except ValueError as error:  # e.g. a fold's model predicts one constant
            raise InvalidInputError(
                f"rule='tuned' could not tune a threshold on these {len(y)} training pairs "
                f"({error}); use rule='prior' or more training data."
            ) from error
    return FixedThresholdClassifier(
        FrozenEstimator(classifier),
        threshold=threshold,
        pos_label=pos,
        response_method="predict_proba",
    ).fit(X, y)
