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
(while scikit-learn has it) for comparison.  :func:`support_probabilities` turns a
scene into the matrix P of the world model; :func:`load_default_classifier`
loads the model shipped with prsr.

Model files are written with skops (``skops.io``), which rebuilds objects from
an explicit list of trusted types instead of executing pickle code, and carry
their metadata (versions, feature parameters, box types, training seeds).
"""

from __future__ import annotations

import functools
import importlib.resources
import numbers
import os
import warnings
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import sklearn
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

from .._validation import check_random_state
from ..exceptions import InvalidInputError, ModelFileError, ModelVersionWarning, NotFittedError
from ..scene.geometry import Box
from .features import (
    FEATURE_NAMES,
    FEATURE_SET_VERSION,
    check_feature_params,
    ordered_pairs,
    pair_features,
)

#: Grid searched when neither C nor gamma is fixed (features are standardised first).
DEFAULT_PARAM_GRID = {
    "C": [1.0, 10.0, 100.0, 1000.0, 10000.0],
    "gamma": [0.0001, 0.0003, 0.001, 0.003, 0.01, 0.03],
}

#: File name of the default model inside ``prsr/data``.
DEFAULT_MODEL_NAME = "support_svm.skops"

FILE_FORMAT = "prsr.SupportClassifier"
#: Version 2 added the feature definition (``metadata["feature_set"]``).
FILE_FORMAT_VERSION = 2

# Types a prsr model file may hold beyond those skops trusts by default (its list covers
# the scikit-learn estimators, numpy arrays and plain Python data).  Loading refuses a
# file that names any other type.
TRUSTED_TYPES = frozenset(
    {
        "prsr.classifier.SupportClassifier",  # where it lived before prsr.learning (issue 12)
        "prsr.learning.classifier.SupportClassifier",
        "sklearn.calibration._CalibratedClassifier",
        "sklearn.calibration._SigmoidCalibration",
        "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor",
        "sklearn.model_selection._split.PredefinedSplit",
    }
)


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
        _, counts = np.unique(y, return_counts=True)
        n_splits = min(int(self.cv), int(counts.min()))
        if groups is not None:
            groups = np.asarray(groups)
            if groups.shape != (len(y),):
                raise InvalidInputError(
                    f"groups must have one entry per sample, shape ({len(y)},); got shape "
                    f"{groups.shape}."
                )
            n_splits = min(int(self.cv), len(np.unique(groups)))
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
                f"({self.classes_[0]!r}). Add examples of both SUPP and not-SUPP pairs."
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


def _positive_column(classifier) -> int:
    classes = list(classifier.classes_)
    hits = [
        k
        for k, c in enumerate(classes)
        if isinstance(c, (bool, np.bool_, numbers.Integral, np.integer)) and c == 1
    ]
    if len(classes) != 2 or len(hits) != 1:
        raise InvalidInputError(
            f"classifier must be a binary classifier with classes False/True (or 0/1, "
            f"1 = SUPP); got classes_ = {classes}."
        )
    return hits[0]


def classifier_feature_params(classifier) -> dict | None:
    """Feature parameters a classifier was trained with (from its metadata), or None."""
    meta = getattr(classifier, "metadata_", None)
    if isinstance(meta, dict) and isinstance(meta.get("features"), dict):
        return dict(meta["features"])
    return None


def support_probabilities(
    boxes: Sequence[Box],
    points,
    classifier=None,
    *,
    d: float | None = None,
    sigma: float | None = None,
    normaliser: str | None = None,
) -> np.ndarray:
    """Estimate P[i, j] = P(box i supports box j) for all detected boxes.

    Parameters
    ----------
    boxes : sequence of prsr.Box, length n
        The detected boxes.
    points : array_like of shape (N, 3)
        The scene's point cloud (may be empty).
    classifier : fitted binary classifier with ``predict_proba``, optional
        Default: :func:`load_default_classifier`.  Its column for class True (or 1)
        is read.
    d, sigma, normaliser : optional
        Feature parameters.  None takes those the classifier was trained with
        (recorded in a loaded model's ``metadata_``), else the paper's defaults.
        Values that differ from the recorded ones raise ModelFileError.

    Returns
    -------
    P : ndarray of shape (n, n)
        ``P[i, j]`` = probability that object i supports object j; zero diagonal.

    References
    ----------
    .. [1] Mojtahedzadeh et al., ICRA 2014, Section III.A, Eq. 6-7.

    Examples
    --------
    >>> from prsr import Box
    >>> boxes = [Box((0.6, 0.4, 0.4), (0, 1, 0.2)), Box((0.6, 0.4, 0.4), (0, 1, 0.6))]
    >>> P = support_probabilities(boxes, [[0, 0.8, 0.3], [0, 0.8, 0.7]])
    >>> P.shape, float(P[0, 0]), bool(0 <= P.min() and P.max() <= 1)
    ((2, 2), 0.0, True)
    """
    if classifier is None:
        classifier = load_default_classifier()
    trained = classifier_feature_params(classifier)
    given = {"d": d, "sigma": sigma, "normaliser": normaliser}
    base = trained if trained is not None else check_feature_params()
    if trained is not None:
        for key, value in given.items():
            if value is not None and value != trained[key]:
                raise ModelFileError(
                    f"The classifier was trained with features {trained}; got {key}={value!r}. "
                    "Leave it unset to use the trained value, or train a model for it with "
                    "`prsr train`."
                )
    params = check_feature_params(**{k: base[k] if v is None else v for k, v in given.items()})
    boxes = list(boxes)
    n = len(boxes)
    F = pair_features(boxes, points, **params)
    P = np.zeros((n, n))
    if n >= 2:
        rows, cols = ordered_pairs(n)
        column = _positive_column(classifier)
        X = F[rows, cols]
        bad = ~np.isfinite(X).all(axis=1)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            i, j = int(rows[k]), int(cols[k])
            raise InvalidInputError(
                f"the features of boxes[{i}] and boxes[{j}] are not finite (positions "
                f"{list(boxes[i].position)} and {list(boxes[j].position)}, sizes "
                f"{list(boxes[i].size)} and {list(boxes[j].size)}); coordinates that large are "
                "out of range. Give them in metres in the container's frame."
            )
        P[rows, cols] = classifier.predict_proba(X)[:, column]
    return P


# --------------------------------------------------------------------------- files


def _versions() -> dict:
    from .. import __version__

    return {"prsr": __version__, "scikit-learn": sklearn.__version__}


def feature_set() -> dict:
    """The feature definition a model file records besides d, sigma and normaliser.

    ``version`` is :data:`prsr.features.FEATURE_SET_VERSION` and ``names`` the
    columns of a pair feature vector in order (:data:`prsr.features.FEATURE_NAMES`).

    >>> version, names = feature_set().values()
    >>> version, len(names), names[0]
    (1, 19, 'dcc')
    """
    return {"version": FEATURE_SET_VERSION, "names": list(FEATURE_NAMES)}


def save_classifier(classifier, path, *, metadata: dict | None = None) -> None:
    """Write a fitted classifier and its metadata to a skops file, atomically.

    Parameters
    ----------
    classifier : fitted SupportClassifier (or another trusted scikit-learn classifier)
        Trained on pair feature vectors: ``n_features_in_`` must be the
        :data:`prsr.features.NUM_FEATURES` columns of :func:`feature_set`.
    path : str or path-like
    metadata : dict, optional
        Plain data (str, numbers, lists, dicts) recorded with the model, e.g.
        ``box_types`` and ``training`` seeds.  ``features`` (d, sigma, normaliser)
        defaults to the classifier's recorded ones or the paper's; ``feature_set``
        (version and column names, :func:`feature_set`) and the prsr and
        scikit-learn versions are always set.

    Notes
    -----
    The file is written through a temporary file and renamed over ``path``
    (mode ``0o666`` less the umask, as :func:`prsr.io.atomic_write_text`).
    """
    import skops.io as sio

    from ..io import _atomic_target

    try:
        check_is_fitted(classifier)
    except SklearnNotFittedError:
        raise NotFittedError("save_classifier needs a fitted classifier; call fit first.") from None
    definition = feature_set()
    n_in = getattr(classifier, "n_features_in_", None)
    if n_in is not None and n_in != len(definition["names"]):
        raise InvalidInputError(
            f"classifier was fitted on {n_in} features; a prsr model takes the "
            f"{len(definition['names'])} pair features of feature set version "
            f"{definition['version']} (prsr.features.FEATURE_NAMES). Fit it on pair_features."
        )
    meta = dict(getattr(classifier, "metadata_", None) or {})
    meta.update(metadata or {})
    meta["features"] = check_feature_params(**meta.get("features", check_feature_params()))
    meta["feature_set"] = definition
    meta["versions"] = _versions()
    payload = {
        "format": FILE_FORMAT,
        "format_version": FILE_FORMAT_VERSION,
        "metadata": meta,
        "classifier": classifier,
    }
    path = Path(path)
    with _atomic_target(path, suffix=".skops") as tmp:
        sio.dump(payload, os.fspath(tmp), compression=zipfile.ZIP_DEFLATED)


def _feature_set_mismatch(recorded, n_in) -> str | None:
    """Why a model's recorded feature definition is not the one prsr computes, or None."""
    current = feature_set()
    if not isinstance(recorded, dict) or not isinstance(recorded.get("names"), list):
        return f"records no feature definition (expected {{'version', 'names'}}); got {recorded!r}"
    if recorded.get("version") != current["version"]:
        return (
            f"has feature set version {recorded.get('version')!r}; this prsr computes version "
            f"{current['version']}"
        )
    names, want = recorded["names"], current["names"]
    if names != want:
        if len(names) != len(want):
            return f"was trained on {len(names)} features; this prsr computes {len(want)}"
        k = next(k for k, (a, b) in enumerate(zip(names, want)) if a != b)
        return f"names feature {k} {names[k]!r}; this prsr computes {want[k]!r} there"
    if n_in is not None and n_in != len(want):
        return (
            f"holds a classifier fitted on {n_in} features; the feature set has {len(want)} "
            f"({want[0]}, ..., {want[-1]})"
        )
    return None


def _major_minor(version: str) -> tuple[str, ...]:
    return tuple(str(version).split(".")[:2])


def load_classifier(path, *, feature_params: dict | None = None):
    """Load a classifier written by :func:`save_classifier`, without executing code.

    Parameters
    ----------
    path : str or path-like
    feature_params : dict, optional
        Feature parameters the caller will use (``d``, ``sigma``, ``normaliser``);
        a model trained with other ones raises ModelFileError.

    Returns
    -------
    classifier
        With ``metadata_`` (dict) set from the file.

    Raises
    ------
    ModelFileError
        Missing or unreadable file, a type outside the trusted list, another file
        format version, invalid or mismatched feature parameters, or a feature
        definition (``metadata["feature_set"]``: version and column names) other
        than the one this prsr computes; the message names what differs.

    Warns
    -----
    ModelVersionWarning
        The file was written by another prsr (major.minor) or scikit-learn version.
    """
    import skops.io as sio

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ModelFileError(
            f"No model file at {path!r}. Train one with `prsr train --out {path}`."
        )
    try:
        untrusted = sio.get_untrusted_types(file=path)
    except Exception as exc:
        raise ModelFileError(f"{path!r} is not a readable skops model file ({exc}).") from None
    unexpected = sorted(set(untrusted) - TRUSTED_TYPES)
    if unexpected:
        raise ModelFileError(
            f"{path!r} contains types prsr does not trust: {unexpected}. It was not written by "
            "prsr.save_classifier; refusing to load it."
        )
    try:
        payload = sio.load(path, trusted=list(untrusted))
    except Exception as exc:
        raise ModelFileError(f"Could not load the model in {path!r} ({exc}).") from None
    if not isinstance(payload, dict) or payload.get("format") != FILE_FORMAT:
        raise ModelFileError(f"{path!r} is not a prsr classifier file (format {FILE_FORMAT!r}).")
    if payload.get("format_version") != FILE_FORMAT_VERSION:
        why = (
            " (version 1 files do not record their feature definition)"
            if payload.get("format_version") == 1
            else ""
        )
        raise ModelFileError(
            f"{path!r} has file format version {payload.get('format_version')!r}; this prsr "
            f"reads version {FILE_FORMAT_VERSION}{why}. Retrain it with `prsr train`."
        )
    meta = payload.get("metadata")
    classifier = payload.get("classifier")
    if not isinstance(meta, dict) or not hasattr(classifier, "predict_proba"):
        raise ModelFileError(f"{path!r} lacks its metadata or its classifier.")
    try:
        features = check_feature_params(**meta.get("features", {}))
    except (InvalidInputError, TypeError) as exc:
        raise ModelFileError(
            f"{path!r} records invalid feature parameters {meta.get('features')!r} ({exc})."
        ) from None
    mismatch = _feature_set_mismatch(
        meta.get("feature_set"), getattr(classifier, "n_features_in_", None)
    )
    if mismatch:
        raise ModelFileError(
            f"{path!r} {mismatch}. It was made for other features; retrain it with "
            "`prsr train` (or use the prsr version that wrote it)."
        )
    if feature_params is not None:
        wanted = check_feature_params(**feature_params)
        if wanted != features:
            raise ModelFileError(
                f"{path!r} was trained with features {features}; the caller uses {wanted}. "
                "Use the model's parameters or train a model for yours with `prsr train`."
            )
    written = meta.get("versions", {})
    now = _versions()
    if (
        _major_minor(written.get("prsr", "?")) != _major_minor(now["prsr"])
        or written.get("scikit-learn") != now["scikit-learn"]
    ):
        warnings.warn(
            f"{path!r} was written by prsr {written.get('prsr')} with scikit-learn "
            f"{written.get('scikit-learn')}; running prsr {now['prsr']} with scikit-learn "
            f"{now['scikit-learn']}. Predictions may differ; retrain with `prsr train`.",
            ModelVersionWarning,
            stacklevel=2,
        )
    meta["features"] = features
    classifier.metadata_ = meta
    return classifier


def default_model_path():
    """Path of the default model file shipped in ``prsr/data``."""
    return importlib.resources.files("prsr") / "data" / DEFAULT_MODEL_NAME


@functools.lru_cache(maxsize=1)
def load_default_classifier():
    """The support classifier shipped with prsr (loaded once, then cached).

    Trained by the command recorded in its ``metadata_["training"]`` on the
    simulator's default containers (see docs/learning.md).  The object is shared
    between callers: clone it (``sklearn.base.clone``) before refitting.

    >>> clf = load_default_classifier()
    >>> sorted(clf.metadata_["features"])
    ['d', 'normaliser', 'sigma']
    """
    with importlib.resources.as_file(default_model_path()) as path:
        return load_classifier(path)
