"""The support classifier: P(SUPP(X, Y) | F_XY) from pair features (Section III.A).

:class:`SupportClassifier` is a scikit-learn estimator: standardisation and an
RBF-kernel SVM, C and gamma chosen by k-fold grid-search cross-validation, and
probabilities from a sigmoid fitted to cross-validated SVM decision values.

The paper uses libsvm's probability estimates (Wu, Lin and Weng 2004).  For two
classes their pairwise coupling reduces to Platt scaling of cross-validated
decision values, which is what ``CalibratedClassifierCV(SVC(), method="sigmoid",
ensemble=False)`` computes (with Platt's smoothed targets).  scikit-learn 1.9
deprecated ``SVC(probability=True)`` in favour of exactly that construction, so
prsr uses it by default; ``calibration="libsvm"`` still runs libsvm's own code
(while scikit-learn has it) for comparison.  :func:`prsr.learning.support_probabilities` turns a
scene into the matrix P of the world model; :mod:`prsr.learning.model_file` writes and
reads model files and loads the model shipped with prsr.
"""

from __future__ import annotations

import numbers
import warnings

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.calibration import CalibratedClassifierCV
from sklearn.exceptions import NotFittedError as SklearnNotFittedError
from sklearn.frozen import FrozenEstimator
from sklearn.model_selection import (
    GridSearchCV,
    PredefinedSplit,
    StratifiedGroupKFold,
    StratifiedKFold,
)
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.utils.class_weight import compute_sample_weight
from sklearn.utils.multiclass import check_classification_targets, unique_labels
from sklearn.utils.validation import check_is_fitted, validate_data

from .._moved import moved_names
from .._validation import check_random_state
from ..exceptions import InvalidInputError, NotFittedError
from ._folds import fold_count

# Names this module held before issue 12 split it; ``prsr.classifier.X`` keeps working.
_MOVED = {
    name: "prsr.learning.probabilities"
    for name in ("classifier_feature_params", "support_probabilities")
} | {
    name: "prsr.learning.model_file"
    for name in (
        "DEFAULT_MODEL_NAME",
        "FILE_FORMAT",
        "FILE_FORMAT_VERSION",
        "TRUSTED_TYPES",
        "default_model_path",
        "feature_set",
        "load_classifier",
        "load_default_classifier",
        "save_classifier",
    )
}

__getattr__ = moved_names(__name__, _MOVED)


#: Grid searched when neither C nor gamma is fixed (features are standardised first).
DEFAULT_PARAM_GRID = {
    "C": [1.0, 10.0, 100.0, 1000.0, 10000.0],
    "gamma": [0.0001, 0.0003, 0.001, 0.003, 0.01, 0.03],
}


class _NotFittedError(NotFittedError, SklearnNotFittedError):
    """prsr's NotFittedError that scikit-learn's checks also recognise as their own."""


def _check_param(name, value, ok, requirement):
    if not ok:
        raise InvalidInputError(f"SupportClassifier {name} must be {requirement}; got {value!r}.")


def _is_positive_real(value) -> bool:
    return (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and np.isfinite(value)
        and value > 0
    )


class SupportClassifier(ClassifierMixin, BaseEstimator):
    """Standardisation + RBF SVM with calibrated probabilities, tuned by grid-search CV.

    Parameters
    ----------
    C : float or None, default None
        SVM regularisation.  None searches it over ``param_grid``.
    gamma : float, "scale", "auto" or None, default None
        RBF kernel width (on standardised features).  None searches it.
    param_grid : dict or None, default None
        Values to search, ``{"C": [...], "gamma": [...]}``; None means
        :data:`DEFAULT_PARAM_GRID`.  A fixed ``C`` or ``gamma`` overrides its list.
    cv : int, default 10
        Number of cross-validation folds of the grid search and of the
        probability calibration.  With fewer samples of the rarest class (or,
        when ``fit`` gets ``groups``, fewer groups) than ``cv``, that many folds
        are used.  With fewer than 2, no search runs (C = 1 and gamma = "scale",
        the libsvm defaults, fill in what is not fixed) and the sigmoid is fitted
        to the training decision values themselves.  ``cv_`` records the folds.
    class_weight : None, "balanced" or dict, default None
        Reweights the classes in the SVM and in the calibration alike, as if the
        training set held the classes in those proportions: probabilities are
        then calibrated for the reweighted class frequencies ("balanced": equal
        priors), not the true ones.  Keep None for probabilities that feed the
        world model; "balanced" trades calibration for balanced recall.
    calibration : "sigmoid", "isotonic" or "libsvm", default "sigmoid"
        How decision values become probabilities.  "sigmoid" (Platt scaling) and
        "isotonic" are fitted on the cross-validated decision values of the same
        folds as the search (``CalibratedClassifierCV(ensemble=False)``);
        "libsvm" uses ``SVC(probability=True)`` (libsvm's internal 5-fold
        Platt scaling; deprecated by scikit-learn 1.9, removed in 1.11).
    scoring : str or None, default None
        Grid-search score (scikit-learn scorer name); None is accuracy.
    random_state : int, numpy Generator or None, default None
        Seeds the fold shuffling (and libsvm's probability CV).

    Attributes
    ----------
    classes_ : ndarray
        Class labels; prsr uses ``False`` / ``True`` (True = SUPP(X, Y)).
    best_params_ : dict
        The C and gamma used.
    cv_ : int
        Folds used by the search (0 when no search ran).
    search_results_ : dict
        ``params``, ``mean_test_score``, ``std_test_score`` of the grid search.
    estimator_ : sklearn estimator
        The fitted CalibratedClassifierCV around the scaler + SVC pipeline (the
        pipeline itself for "libsvm").
    n_features_in_ : int

    References
    ----------
    .. [1] Mojtahedzadeh et al., ICRA 2014, Section III.A and V.A.
    .. [2] T.-F. Wu, C.-J. Lin, R. C. Weng, "Probability Estimates for Multi-class
       Classification by Pairwise Coupling", JMLR 5, 2004.

    Examples
    --------
    >>> X = np.r_[np.zeros((10, 2)), np.ones((10, 2))] + 0.01 * np.arange(20)[:, None]
    >>> y = np.r_[np.zeros(10, bool), np.ones(10, bool)]
    >>> clf = SupportClassifier(C=1.0, gamma="scale", random_state=0).fit(X, y)
    >>> clf.predict([[0, 0], [1, 1]]).tolist()
    [False, True]
    """

    def __init__(
        self,
        C=None,
        gamma=None,
        param_grid=None,
        cv=10,
        class_weight=None,
        calibration="sigmoid",
        scoring=None,
        random_state=None,
    ):
        self.C = C
        self.gamma = gamma
        self.param_grid = param_grid
        self.cv = cv
        self.class_weight = class_weight
        self.calibration = calibration
        self.scoring = scoring
        self.random_state = random_state

    def _validate_params(self):
        _check_param("C", self.C, self.C is None or _is_positive_real(self.C), "None or > 0")
        _check_param(
            "gamma",
            self.gamma,
            self.gamma is None or self.gamma in ("scale", "auto") or _is_positive_real(self.gamma),
            'None, "scale", "auto" or a float > 0',
        )
        _check_param(
            "cv",
            self.cv,
            isinstance(self.cv, numbers.Integral)
            and not isinstance(self.cv, bool)
            and self.cv >= 2,
            "an integer >= 2",
        )
        _check_param(
            "calibration",
            self.calibration,
            self.calibration in ("sigmoid", "isotonic", "libsvm"),
            '"sigmoid", "isotonic" or "libsvm"',
        )
        _check_param(
            "class_weight",
            self.class_weight,
            self.class_weight is None
            or self.class_weight == "balanced"
            or isinstance(self.class_weight, dict),
            'None, "balanced" or a dict {label: weight}',
        )
        grid = DEFAULT_PARAM_GRID if self.param_grid is None else self.param_grid
        _check_param(
            "param_grid",
            self.param_grid,
            isinstance(grid, dict)
            and set(grid) <= {"C", "gamma"}
            and all(len(list(v)) > 0 for v in grid.values()),
            'None or a dict {"C": [...], "gamma": [...]} of non-empty lists',
        )
        grid = {
            key: list(grid.get(key, [default])) for key, default in (("C", 1.0), ("gamma", "scale"))
        }
        if self.C is not None:
            grid["C"] = [self.C]
        if self.gamma is not None:
            grid["gamma"] = [self.gamma]
        return grid

    def _pipeline(self, C, gamma, seed, probability=None):
        svc_options = {} if probability is None else {"probability": probability}
        return Pipeline(
            [
                ("scale", StandardScaler()),
                (
                    "svc",
                    SVC(
                        kernel="rbf",
                        C=C,
                        gamma=gamma,
                        class_weight=self.class_weight,
                        random_state=seed,
                        **svc_options,
                    ),
                ),
            ]
        )

    def _splits(self, X, y, groups, seed):
        """Fold indices, or None when the data are too few for two folds."""
        if groups is not None:
            groups = np.asarray(groups)
            if groups.shape != (len(y),):
                raise InvalidInputError(
                    f"groups must have one entry per sample, shape ({len(y)},); got shape "
                    f"{groups.shape}."
                )
        # no more folds than scenes holding each class: a test fold without SUPP pairs
        # scores NaN, and a search over NaN scores picks a corner of the grid
        n_splits = fold_count(y, groups, self.cv)
        if n_splits < 2:
            return None
        if groups is not None:
            splitter = StratifiedGroupKFold(n_splits=n_splits, shuffle=True, random_state=seed)
        else:
            splitter = StratifiedKFold(n_splits=n_splits, shuffle=True, random_state=seed)
        return list(splitter.split(X, y, groups))

    def fit(self, X, y, groups=None):
        """Search C and gamma, then fit the probability model on all of (X, y).

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features)
            Pair feature vectors (:func:`prsr.features.pair_features`).
        y : array_like of shape (n_samples,)
            Labels, True where X supports Y.
        groups : array_like of shape (n_samples,), optional
            Group of each sample (e.g. its scene): folds then never split a group,
            so the search scores on unseen scenes.

        Returns
        -------
        self : SupportClassifier
        """
        grid = self._validate_params()
        X, y = validate_data(self, X, y)
        check_classification_targets(y)
        self.classes_ = unique_labels(y)
        if len(self.classes_) < 2:
            raise InvalidInputError(
                f"y must contain at least two classes to learn from; got 1 class "
                f"({getattr(self.classes_[0], 'item', lambda: self.classes_[0])()!r}). Add "
                "examples of both SUPP and not-SUPP pairs."
            )
        seed = int(check_random_state(self.random_state).integers(2**31 - 1))
        splits = self._splits(X, y, groups, seed)
        combos = [{"C": c, "gamma": g} for c in grid["C"] for g in grid["gamma"]]
        if len(combos) == 1 or splits is None:
            if len(combos) > 1:  # too few samples to search: libsvm's defaults
                combos = [
                    {
                        "C": 1.0 if self.C is None else self.C,
                        "gamma": "scale" if self.gamma is None else self.gamma,
                    }
                ]
            self.cv_ = 0
            self.best_params_ = combos[0]
            self.search_results_ = {
                "params": combos[:1],
                "mean_test_score": np.array([np.nan]),
                "std_test_score": np.array([np.nan]),
            }
        else:
            search = GridSearchCV(
                self._pipeline(1.0, "scale", seed),
                {"svc__C": grid["C"], "svc__gamma": grid["gamma"]},
                scoring=self.scoring,
                cv=splits,
                refit=False,
                error_score="raise",
            ).fit(X, y)
            best = int(search.best_index_)
            params = [
                {"C": p["svc__C"], "gamma": p["svc__gamma"]} for p in search.cv_results_["params"]
            ]
            self.cv_ = len(splits)
            self.best_params_ = params[best]
            self.search_results_ = {
                "params": params,
                "mean_test_score": np.asarray(search.cv_results_["mean_test_score"], float),
                "std_test_score": np.asarray(search.cv_results_["std_test_score"], float),
            }
        C, gamma = self.best_params_["C"], self.best_params_["gamma"]
        if self.calibration == "libsvm":
            with warnings.catch_warnings():
                # the paper's method, kept for comparison while scikit-learn has it
                warnings.filterwarnings("ignore", "The `probability` parameter", FutureWarning)
                self.estimator_ = self._pipeline(C, gamma, seed, probability=True).fit(X, y)
        else:
            if splits is not None:
                # The folds as one array of fold numbers: the fitted calibrator keeps its
                # cv, and a list of index arrays would dominate the model file.
                test_fold = np.empty(len(y), dtype=np.int64)
                for fold, (_, test) in enumerate(splits):
                    test_fold[test] = fold
                base, cv = self._pipeline(C, gamma, seed), PredefinedSplit(test_fold)
            else:
                # too few samples for folds: calibrate on the training decision values
                everything = np.arange(len(y))
                base = FrozenEstimator(self._pipeline(C, gamma, seed).fit(X, y))
                cv = [(everything, everything)]
            calibrator = CalibratedClassifierCV(
                base, method=self.calibration, cv=cv, ensemble=False
            )
            if self.class_weight is None:
                self.estimator_ = calibrator.fit(X, y)
            else:
                # Weight the calibration like the SVM, so that class_weight reweights the
                # whole model (the SVM gets it through its own class_weight, hence the
                # warning that it takes no sample_weight does not apply).
                with warnings.catch_warnings():
                    warnings.filterwarnings("ignore", "Since .* does not appear to accept")
                    self.estimator_ = calibrator.fit(
                        X, y, sample_weight=compute_sample_weight(self.class_weight, y)
                    )
        return self

    def _check_fitted(self):
        try:
            check_is_fitted(self, "estimator_")
        except SklearnNotFittedError:
            raise _NotFittedError(
                "This SupportClassifier is not fitted yet: call fit(X, y) first, or load a "
                "trained one with prsr.load_default_classifier() / load_classifier(path)."
            ) from None

    def predict_proba(self, X) -> np.ndarray:
        """Class probabilities, shape (n_samples, n_classes), columns in ``classes_`` order."""
        self._check_fitted()
        X = validate_data(self, X, reset=False)
        return self.estimator_.predict_proba(X)

    def predict(self, X) -> np.ndarray:
        """The most probable class (consistent with :meth:`predict_proba`)."""
        proba = self.predict_proba(X)
        return self.classes_[np.argmax(proba, axis=1)]
