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


def test_folds_by_scene_are_no_more_than_the_scenes_holding_supp(imbalanced):
    """3 scenes hold SUPP pairs: the tuned rule and the classifier's search take 3 folds
    where 5 and 10 were asked (scikit-learn refused 5 folds of 3 groups; a search over
    folds without SUPP scored NaN and chose a corner of the grid)."""
    import warnings

    X, y, groups = imbalanced
    rare = y & (groups >= 3)
    y, X = y & ~rare, X[~rare]  # drop the SUPP pairs of every scene but 0, 1 and 2
    y, groups = y[~rare], groups[~rare]
    assert len(np.unique(groups[y])) == 3
    clf = LogisticRegression().fit(X, y)
    r = threshold_rule(clf, X, y, "tuned", groups=groups, cv=5, random_state=0)
    assert 0.0 < r.threshold < 0.5
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # scikit-learn warns of non-finite test scores
        search = SupportClassifier(cv=10, random_state=0).fit(X, y, groups=groups)
    assert search.cv_ == 3
    assert np.isfinite(search.search_results_["mean_test_score"]).all()
    only = y & (groups == 0)  # SUPP in one scene: no two folds can score
    with pytest.raises(InvalidInputError, match="rule='tuned' needs at least 2 folds"):
        threshold_rule(clf, X, only, "tuned", groups=groups, cv=5)
