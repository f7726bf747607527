"""The feature definition inside the estimator: :class:`PairFeatures`, a scikit-learn
transformer from scenes to pair feature rows, in a :class:`~sklearn.pipeline.Pipeline`
with the support classifier (:func:`support_pipeline`).

``P[i, j]`` read from the pipeline's ``predict_proba`` is the probability that box i
supports box j.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.pipeline import Pipeline

from ..exceptions import InvalidInputError
from .features import (
    FEATURE_NAMES,
    NUM_FEATURES,
    check_feature_params,
    ordered_pairs,
    pair_features,
)

__all__ = ["PairFeatures", "support_pipeline"]


def _boxes_and_points(scene):
    if hasattr(scene, "boxes") and hasattr(scene, "points"):
        return list(scene.boxes), scene.points
    try:
        boxes, points = scene
    except (TypeError, ValueError):
        raise InvalidInputError(
            "each sample of X must be a scene: an object with .boxes and .points (a "
            f"prsr.sim.SimulatedScene) or a pair (boxes, points); got {type(scene).__name__}."
        ) from None
    return list(boxes), points


class PairFeatures(TransformerMixin, BaseEstimator):
    """Scenes to the feature rows of their ordered pairs of boxes (Eq. 2-7).

    A sample of ``X`` is one scene: an object with ``boxes`` and ``points`` (as
    :class:`prsr.sim.SimulatedScene`) or a pair ``(boxes, points)``.
    :meth:`transform` returns the rows ``F[i, j]`` of :func:`pair_features` for the
    ordered pairs i != j of each scene, in the order of :func:`ordered_pairs`, one
    scene after the other: the rows a support classifier reads.  Nothing is learnt,
    so the transformer needs no ``fit``; its parameters are the feature definition that
    a model file records.

    Parameters
    ----------
    d : float, default 1.0
        Distance (m) of the six DBAF interest points from a box's centroid.
    sigma : float, default 0.5
        Width (m) of the DBAF Gaussian.
    normaliser : {"density", "paper"}, default "density"
        The DBAF normalising constant (see :mod:`prsr.learning.features`).

    Examples
    --------
    >>> from prsr import Box
    >>> boxes = [Box((0.6, 0.4, 0.4), (0, 1, 0.2)), Box((0.6, 0.4, 0.4), (0, 1, 0.6))]
    >>> PairFeatures().transform([(boxes, [[0, 0.8, 0.3]])]).shape
    (2, 19)
    """

    def __init__(self, d=1.0, sigma=0.5, normaliser="density"):
        self.d = d
        self.sigma = sigma
        self.normaliser = normaliser

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.requires_fit = False
        return tags

    @property
    def params(self) -> dict:
        """The validated feature parameters, as a model file records them."""
        return check_feature_params(self.d, self.sigma, self.normaliser)

    def fit(self, X=None, y=None):
        """Check the parameters (nothing is learnt); returns self."""
        self.params
        return self

    def transform(self, X) -> np.ndarray:
        """The feature rows of every scene's ordered pairs, shape (sum n (n - 1), 19)."""
        params = self.params
        rows = [self._rows(*_boxes_and_points(scene), params) for scene in X]
        return np.concatenate(rows) if rows else np.zeros((0, NUM_FEATURES))

    @staticmethod
    def _rows(boxes, points, params) -> np.ndarray:
        F = pair_features(boxes, points, **params)  # checks the boxes and the cloud
        rows, cols = ordered_pairs(len(boxes))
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
        return X

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        """The 19 column names (:data:`prsr.learning.features.FEATURE_NAMES`)."""
        return np.asarray(FEATURE_NAMES, dtype=object)


def support_pipeline(classifier, **feature_params) -> Pipeline:
    """``Pipeline([("features", PairFeatures(...)), ("classifier", classifier)])``.

    The feature parameters are those given, else those the classifier was trained with
    (a loaded model's ``metadata_["features"]``), else the paper's.  A classifier that
    is already such a pipeline comes back as it is.

    >>> from prsr import load_default_classifier
    >>> support_pipeline(load_default_classifier()).named_steps["features"].params
    {'d': 1.0, 'sigma': 0.5, 'normaliser': 'density'}
    """
    if isinstance(classifier, Pipeline) and isinstance(classifier.steps[0][1], PairFeatures):
        return classifier
    meta = getattr(classifier, "metadata_", None)
    trained = meta.get("features") if isinstance(meta, dict) else None
    params = check_feature_params(**(feature_params or trained or {}))
    return Pipeline([("features", PairFeatures(**params)), ("classifier", classifier)])
