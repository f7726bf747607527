"""The matrix P of a scene from a fitted support classifier (:func:`support_probabilities`).

``P[i, j]`` is the probability that box i supports box j.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np

from ..exceptions import InvalidInputError, ModelFileError
from ..scene.geometry import Box
from .features import (
    check_feature_params,
    ordered_pairs,
    pair_features,
)
from .model_file import load_default_classifier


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
