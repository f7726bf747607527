"""Decision rules: thresholds from training data, probabilities untouched."""

import numpy as np
import pytest
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import balanced_accuracy_score
from sklearn.model_selection import StratifiedGroupKFold, cross_val_predict

from prsr.classifier import SupportClassifier
from prsr.exceptions import InvalidInputError
from prsr.learning.thresholds import threshold_rule


@pytest.fixture(scope="module")
def imbalanced():
    """Two overlapping classes, 8 % positive, in 20 groups."""
    rng = np.random.default_rng(0)
    y = rng.random(1000) < 0.08
    X = rng.normal(size=(1000, 3)) + 1.3 * y[:, None]
    groups = np.arange(1000) % 20
    return X, y, groups


@pytest.mark.parametrize("rule", ["half", "prior", "tuned"])
def test_rules_keep_the_calibrated_probabilities_and_threshold_them(imbalanced, rule):
    X, y, groups = imbalanced
    clf = SupportClassifier(C=1.0, gamma=0.3, cv=3, random_state=0).fit(X, y)
    before = clf.predict_proba(X)
    r = threshold_rule(clf, X, y, rule, groups=groups)
    assert np.array_equal(r.predict_proba(X), before)
    assert np.array_equal(clf.predict_proba(X), before)  # the classifier was not refitted
    p = before[:, list(clf.classes_).index(True)]
    assert np.array_equal(r.predict(X), p >= r.threshold)
    want = {"half": 0.5, "prior": y.mean()}.get(rule)
    if want is not None:
        assert r.threshold == pytest.approx(want)


def test_tuned_threshold_balances_the_errors_out_of_fold(imbalanced):
    X, y, groups = imbalanced
    clf = LogisticRegression().fit(X, y)
    r = threshold_rule(clf, X, y, "tuned", groups=groups, cv=5, random_state=0)
    # out-of-fold probabilities of the same folds, scored independently
    folds = list(StratifiedGroupKFold(5, shuffle=True, random_state=0).split(X, y, groups))
    oof = cross_val_predict(LogisticRegression(), X, y, cv=folds, method="predict_proba")[:, 1]
    grid = np.linspace(0.01, 0.99, 99)
    scores = [balanced_accuracy_score(y, oof >= t) for t in grid]
    tuned = balanced_accuracy_score(y, oof >= r.threshold)
    assert tuned >= max(scores) - 0.02
    assert tuned > balanced_accuracy_score(y, oof >= 0.5) + 0.05
    assert r.threshold < 0.5  # the rare class needs a low threshold


def test_bad_rule_and_labels(imbalanced):
    X, y, _ = imbalanced
    clf = LogisticRegression().fit(X, y)
    with pytest.raises(InvalidInputError, match="rule must be one of"):
        threshold_rule(clf, X, y, "best")
    with pytest.raises(InvalidInputError, match="both classes present"):
        threshold_rule(clf, X, np.zeros(len(y), bool))


def test_tuning_a_constant_model_is_refused_with_a_way_out(imbalanced):
    from sklearn.dummy import DummyClassifier

    X, y, _ = imbalanced
    clf = DummyClassifier(strategy="prior").fit(X, y)
    with pytest.raises(InvalidInputError, match="use rule='prior'"):
        threshold_rule(clf, X, y, "tuned")
