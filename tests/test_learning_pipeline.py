"""prsr.learning.pipeline: PairFeatures in a Pipeline with the classifier gives the same
probabilities as the pair features fed to the classifier by hand."""

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.pipeline import Pipeline

from prsr import Box, load_default_classifier, support_probabilities
from prsr.exceptions import InvalidInputError, ModelFileError
from prsr.learning import PairFeatures, SupportClassifier, support_pipeline
from prsr.learning.features import ordered_pairs, pair_features
from prsr.learning.model_file import load_classifier, save_classifier


def _scene(rng, n):
    """A random stack-like scene: n boxes on a grid of columns, a cloud on their faces."""
    boxes = []
    for k in range(n):
        x, level = (k % 3) * 0.7 - 0.7, k // 3
        boxes.append(Box((0.6, 0.4, 0.4), (x + rng.normal(0, 0.02), 2.0, 0.2 + 0.4 * level)))
    points = np.concatenate(
        [b.position + rng.uniform(-0.2, 0.2, (40, 3)) * (1, 0, 1) - (0, 0.2, 0) for b in boxes]
    )
    return boxes, points


def _by_hand(boxes, points, clf, **params):
    """The old path: pair features of the off-diagonal pairs into predict_proba."""
    n = len(boxes)
    rows, cols = ordered_pairs(n)
    X = pair_features(boxes, points, **params)[rows, cols]
    column = list(clf.classes_).index(True)
    P = np.zeros((n, n))
    P[rows, cols] = clf.predict_proba(X)[:, column]
    return P


@pytest.mark.parametrize("n", [2, 5, 9])
def test_default_model_gives_the_same_probabilities_bit_for_bit(n):
    rng = np.random.default_rng(n)
    boxes, points = _scene(rng, n)
    clf = load_default_classifier()
    expected = _by_hand(boxes, points, clf, **clf.metadata_["features"])
    np.testing.assert_array_equal(support_probabilities(boxes, points), expected)
    pipe = support_pipeline(clf)
    rows, cols = ordered_pairs(n)
    np.testing.assert_array_equal(pipe.predict_proba([(boxes, points)])[:, 1], expected[rows, cols])
    assert support_probabilities(boxes, points, pipe).tolist() == expected.tolist()


def test_pipeline_carries_the_recorded_feature_definition():
    clf = load_default_classifier()
    pipe = support_pipeline(clf)
    assert isinstance(pipe, Pipeline) and pipe.named_steps["classifier"] is clf
    assert pipe.named_steps["features"].params == clf.metadata_["features"]
    assert support_pipeline(pipe) is pipe
    other = support_pipeline(clf, d=0.8, sigma=0.4, normaliser="paper")
    assert other.named_steps["features"].get_params() == {
        "d": 0.8,
        "normaliser": "paper",
        "sigma": 0.4,
    }
    boxes, points = _scene(np.random.default_rng(0), 4)
    with pytest.raises(ModelFileError, match="trained with features"):
        support_probabilities(boxes, points, pipe, d=0.8)


def _training_data(seed):
    rng = np.random.default_rng(seed)
    scenes = [_scene(rng, 6) for _ in range(4)]
    y = []
    for boxes, _ in scenes:
        rows, cols = ordered_pairs(len(boxes))
        z = np.array([b.position[2] for b in boxes])
        # "supports" = directly below in the same column
        x = np.array([b.position[0] for b in boxes])
        y.append((np.abs(x[rows] - x[cols]) < 0.2) & (z[cols] - z[rows] > 0.3))
    return scenes, np.concatenate(y)


def test_fitting_the_pipeline_is_fitting_the_classifier_on_the_pair_features(tmp_path):
    scenes, y = _training_data(1)
    grid = {"param_grid": {"C": [10.0], "gamma": [0.1]}, "cv": 2, "random_state": 0}
    pipe = Pipeline(
        [("features", PairFeatures(sigma=0.4)), ("classifier", SupportClassifier(**grid))]
    ).fit(scenes, y)
    X = np.concatenate([PairFeatures(sigma=0.4).transform([s]) for s in scenes])
    clf = SupportClassifier(**grid).fit(X, y)
    test = [_scene(np.random.default_rng(9), 5)]
    np.testing.assert_array_equal(
        pipe.predict_proba(test), clf.predict_proba(PairFeatures(sigma=0.4).transform(test))
    )
    # the file records the features of the pipeline and loads into the same probabilities
    save_classifier(pipe, tmp_path / "m.skops")
    loaded = load_classifier(tmp_path / "m.skops")
    assert loaded.metadata_["features"] == {"d": 1.0, "sigma": 0.4, "normaliser": "density"}
    boxes, points = test[0]
    np.testing.assert_array_equal(
        support_probabilities(boxes, points, loaded), support_probabilities(boxes, points, pipe)
    )


def test_pair_features_is_a_stateless_scikit_learn_transformer():
    t = PairFeatures(d=0.5)
    assert clone(t).get_params() == t.get_params()
    assert t.__sklearn_tags__().requires_fit is False
    assert t.get_feature_names_out()[0] == "dcc" and len(t.get_feature_names_out()) == 19
    assert PairFeatures().transform([]).shape == (0, 19)
    with pytest.raises(InvalidInputError, match="sigma must be a positive finite number"):
        PairFeatures(sigma=-1).fit()
    with pytest.raises(InvalidInputError, match="each sample of X must be a scene"):
        PairFeatures().transform([3])
    far = [Box((0.4, 0.4, 0.4), (1e200, 0, 0)), Box((0.4, 0.4, 0.4), (0, 1, 0.2))]
    with pytest.raises(InvalidInputError, match=r"features of boxes\[0\] and boxes\[1\]"):
        PairFeatures().transform([(far, [])])
