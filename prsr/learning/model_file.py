"""Model files of the support classifier: :func:`save_classifier`, :func:`load_classifier`
and the model shipped with prsr (:func:`load_default_classifier`).

Model files are written with skops (``skops.io``), which rebuilds objects from an
explicit list of trusted types (:data:`TRUSTED_TYPES`) instead of executing pickle
code, and carry their metadata (versions, feature parameters, box types, training seeds).
"""

from __future__ import annotations

import functools
import importlib.resources
import os
import warnings
import zipfile

import sklearn
from sklearn.exceptions import NotFittedError as SklearnNotFittedError
from sklearn.pipeline import Pipeline
from sklearn.utils.validation import check_is_fitted

from .. import __version__
from .._files import as_path, output_path
from .._files import atomic_target as _atomic_target
from ..exceptions import InvalidInputError, ModelFileError, ModelVersionWarning, NotFittedError
from ._skops import sio
from .features import (
    FEATURE_NAMES,
    FEATURE_SET_VERSION,
    check_feature_params,
)
from .pipeline import PairFeatures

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


def _versions() -> dict:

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
        :data:`prsr.features.NUM_FEATURES` columns of :func:`feature_set`.  A
        :func:`~prsr.learning.pipeline.support_pipeline` is saved as its classifier with
        the parameters of its :class:`~prsr.learning.pipeline.PairFeatures` step as
        ``features`` (the file format is the same).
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

    path = output_path(path, "model")
    if isinstance(classifier, Pipeline) and isinstance(classifier.steps[0][1], PairFeatures):
        features = classifier.steps[0][1].params
        classifier = classifier.steps[-1][1]
        recorded = (getattr(classifier, "metadata_", None) or {}).get("features")
        if recorded is not None and check_feature_params(**recorded) != features:
            raise InvalidInputError(
                f"the pipeline's PairFeatures {features} differ from the features its "
                f"classifier was trained with, {recorded}; build it with support_pipeline."
            )
        metadata = {"features": features, **(metadata or {})}
    try:
        check_is_fitted(classifier)
    except SklearnNotFittedError:
        raise NotFittedError("save_classifier needs a fitted classifier; call fit first.") from None
    except TypeError:  # scikit-learn's "... is not an estimator instance"
        raise InvalidInputError(
            f"classifier must be a fitted scikit-learn classifier (or a support_pipeline); got "
            f"{type(classifier).__name__} {classifier!r:.60}."
        ) from None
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


def read_trusted(path, trusted, *, kind: str, writer: str, missing: str):
    """The content of a skops file of prsr, read without executing code: refused with a
    ModelFileError when missing (``missing`` says how to make one), unreadable as a
    ``kind``, or naming a type outside skops's own list and ``trusted`` (not written by
    ``writer``).  Shared by the classifier's and the removal risk's files."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ModelFileError(f"No {kind} at {path!r}. {missing}")
    try:
        untrusted = sio.get_untrusted_types(file=path)
    except Exception as exc:
        raise ModelFileError(f"{path!r} is not a readable {kind} ({exc}).") from None
    unexpected = sorted(set(untrusted) - set(trusted))
    if unexpected:
        raise ModelFileError(
            f"{path!r} contains types prsr does not trust: {unexpected}. It was not written by "
            f"{writer}; refusing to load it."
        )
    try:
        return sio.load(path, trusted=list(untrusted))
    except Exception as exc:
        raise ModelFileError(f"Could not load the model in {path!r} ({exc}).") from None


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

    as_path(path, "path must be a model file's path (.skops)")
    path = os.fspath(path)  # the messages quote it as given
    payload = read_trusted(
        path,
        TRUSTED_TYPES,
        kind="skops model file",
        writer="prsr.save_classifier",
        missing=f"Train one with `prsr train --out {path}`.",
    )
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
