"""The matrix P of a scene from a fitted support classifier (:func:`support_probabilities`).

``P[i, j]`` is the probability that box i supports box j.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np
from sklearn.pipeline import Pipeline

from ..exceptions import InvalidInputError, ModelFileError
from ..scene.geometry import Box, box_list, warn_oversized
from .features import (
    check_feature_params,
    ordered_pairs,
)
from .model_file import load_default_classifier
from .pipeline import PairFeatures


def check_classifier(classifier):
    """``classifier`` if it can rate pairs (a fitted classifier with ``predict_proba`` and
    ``classes_``) or None (the default model), else InvalidInputError.

    >>> check_classifier("model.skops")
    Traceback (most recent call last):
    ...
    prsr.exceptions.InvalidInputError: classifier must be a fitted binary classifier with \
predict_proba and classes_ (or None: the default model); got str 'model.skops'. A model \
file is read with prsr.learning.load_classifier(path).
    """
    if classifier is None or (
        callable(getattr(classifier, "predict_proba", None)) and hasattr(classifier, "classes_")
    ):
        return classifier
    raise InvalidInputError(
        f"classifier must be a fitted binary classifier with predict_proba and classes_ (or "
        f"None: the default model); got {type(classifier).__name__} {classifier!r:.60}. A "
        "model file is read with prsr.learning.load_classifier(path)."
    )


def positive_column(classifier) -> int:
    """Index of the SUPP column of ``classifier.predict_proba``: class True (or 1).

    Raises InvalidInputError unless the classes are False/True (or 0/1).
    """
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
    """Feature parameters a classifier was trained with, or None.

    Those of the :class:`PairFeatures` step of a pipeline, else a loaded model's
    ``metadata_["features"]``.
    """
    if isinstance(classifier, Pipeline) and isinstance(classifier.steps[0][1], PairFeatures):
        return classifier.steps[0][1].params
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
    if check_classifier(classifier) is None:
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
    # a prsr pipeline predicts as it is; any other classifier with predict_proba (not
    # necessarily a scikit-learn estimator) reads the rows of the same PairFeatures
    boxes = box_list(boxes)
    warn_oversized([b for b in boxes if isinstance(b, Box)])  # the rest: PairFeatures says
    n = len(boxes)
    P = np.zeros((n, n))
    scene = [(boxes, points)]
    is_pipeline = isinstance(classifier, Pipeline) and isinstance(classifier[0], PairFeatures)
    if n < 2 or not is_pipeline:
        X = PairFeatures(**params).transform(scene)  # checks the boxes and the cloud
    if n < 2:
        return P
    column = positive_column(classifier)
    rows, cols = ordered_pairs(n)
    P[rows, cols] = (
        classifier.predict_proba(scene) if is_pipeline else classifier.predict_proba(X)
    )[:, column]
    return P
