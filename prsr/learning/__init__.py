"""Learning support relations: pair features, the support classifier, its training and
its training domain (Section III.A of the paper).

``P[i, j]`` from :func:`support_probabilities` is the probability that box i supports box j.
"""

from .classifier import SupportClassifier
from .features import check_feature_params, dbaf, pair_features
from .model_file import load_classifier, load_default_classifier, save_classifier
from .probabilities import support_probabilities

__all__ = [
    "SupportClassifier",
    "check_feature_params",
    "dbaf",
    "load_classifier",
    "load_default_classifier",
    "pair_features",
    "save_classifier",
    "support_probabilities",
]
