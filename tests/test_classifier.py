import warnings

import numpy as np
import pytest
import skops.io as sio
from sklearn.base import clone
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.utils.estimator_checks import parametrize_with_checks

from prsr import Box
from prsr.classifier import (
    DEFAULT_PARAM_GRID,
    SupportClassifier,
    load_classifier,
    save_classifier,
    support_probabilities,
)
from prsr.exceptions import (
    InvalidInputError,
    ModelFileError,
    ModelVersionWarning,
    NotFittedError,
)
from prsr.features import ordered_pairs, pair_features
from prsr.learning import model_file

# Tiny grids and few folds keep the ~50 scikit-learn checks fast.
CHECKED = [
    SupportClassifier(C=1.0, gamma="scale", cv=3),
    SupportClassifier(param_grid={"C": [0.5, 2.0], "gamma": ["scale"]}, cv=3),
    SupportClassifier(C=1.0, gamma=0.5, calibration="isotonic", cv=3),
]


@parametrize_with_checks(CHECKED)
def test_scikit_learn_estimator_checks(estimator, check):
    check(estimator)


def _blobs(rng, n=60, gap=4.0, dim=3):
    X = rng.normal(size=(2 * n, dim))
    X[n:, 0] += gap
    y = np.r_[np.zeros(n, bool), np.ones(n, bool)]
    return X, y


def test_separable_toy_problem_is_learned(rng):
    X, y = _blobs(rng, gap=8.0)
    Xt, yt = _blobs(np.random.default_rng(7), gap=8.0)
    clf = SupportClassifier(
        param_grid={"C": [0.1, 1.0, 10.0], "gamma": [0.1, 1.0]}, cv=5, random_state=0
    ).fit(X, y)
    assert clf.cv_ == 5
    assert clf.best_params_["C"] in (0.1, 1.0, 10.0)
    assert clf.search_results_["mean_test_score"].shape == (6,)
    np.testing.assert_array_equal(clf.predict(Xt), yt)
    proba = clf.predict_proba(Xt)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert proba[yt, 1].mean() > 0.95 and proba[~yt, 1].mean() < 0.05
    assert list(clf.classes_) == [False, True]


@pytest.mark.parametrize("calibration", ["sigmoid", "isotonic", "libsvm"])
def test_calibration_methods_give_probabilities(rng, calibration):
    X, y = _blobs(rng, gap=2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "libsvm" must not leak scikit-learn's deprecation
        clf = SupportClassifier(
            C=1.0, gamma="scale", calibration=calibration, cv=4, random_state=0
        ).fit(X, y)
    p = clf.predict_proba(X)[:, 1]
    assert 0 <= p.min() and p.max() <= 1
    # overlapping blobs: not all probabilities are saturated, and they rank the classes
    assert 0.05 < p.mean() < 0.95
    assert p[y].mean() > p[~y].mean() + 0.3


def test_same_seed_same_model(rng):
    X, y = _blobs(rng, gap=1.5)
    a = SupportClassifier(param_grid={"C": [1.0, 10.0]}, cv=4, random_state=3).fit(X, y)
    b = SupportClassifier(param_grid={"C": [1.0, 10.0]}, cv=4, random_state=3).fit(X, y)
    np.testing.assert_array_equal(a.predict_proba(X), b.predict_proba(X))


def test_groups_are_never_split(rng):
    X, y = _blobs(rng, gap=3.0)
    groups = np.repeat(np.arange(12), 10)
    rng.shuffle(groups)
    clf = SupportClassifier(C=1.0, gamma="scale", cv=10, random_state=0)
    splits = clf._splits(X, y, groups, seed=0)
    assert len(splits) == 10
    for train, test in splits:
        assert not set(groups[train]) & set(groups[test])
    with pytest.raises(InvalidInputError, match="groups"):
        clf.fit(X, y, groups=groups[:-1])


def test_small_data_fall_back_to_fewer_folds(rng):
    X, y = _blobs(rng, n=3, gap=5.0)
    clf = SupportClassifier(random_state=0).fit(X, y)  # 3 per class < 10 folds
    assert clf.cv_ == 3
    one = SupportClassifier(random_state=0).fit(np.r_[X[:1], X[-1:]], np.array([False, True]))
    assert one.cv_ == 0 and one.best_params_ == {"C": 1.0, "gamma": "scale"}
    assert one.predict_proba(X).shape == (6, 2)


def test_class_weight_shifts_probabilities_towards_the_weighted_class(rng):
    X, y = _blobs(rng, n=80, gap=1.0)
    y[::3] = False  # imbalance: about 1/3 True
    plain = SupportClassifier(C=1.0, gamma="scale", cv=4, random_state=0).fit(X, y)
    balanced = clone(plain).set_params(class_weight="balanced").fit(X, y)
    assert balanced.predict_proba(X)[:, 1].mean() > plain.predict_proba(X)[:, 1].mean() + 0.05


@pytest.mark.parametrize(
    ("params", "name"),
    [
        ({"C": -1.0}, "C"),
        ({"C": 0}, "C"),
        ({"gamma": "wide"}, "gamma"),
        ({"gamma": -0.1}, "gamma"),
        ({"cv": 1}, "cv"),
        ({"cv": 2.5}, "cv"),
        ({"calibration": "platt"}, "calibration"),
        ({"class_weight": "even"}, "class_weight"),
        ({"param_grid": {"kernel": ["rbf"]}}, "param_grid"),
        ({"param_grid": {"C": []}}, "param_grid"),
    ],
)
def test_bad_parameters_are_refused(rng, params, name):
    X, y = _blobs(rng)
    with pytest.raises(InvalidInputError, match=name):
        SupportClassifier(**params).fit(X, y)


def test_one_class_and_unfitted_are_refused(rng):
    X, _ = _blobs(rng)
    with pytest.raises(InvalidInputError, match="two classes"):
        SupportClassifier().fit(X, np.ones(len(X), bool))
    with pytest.raises(NotFittedError, match="fit"):
        SupportClassifier().predict_proba(X)


def test_default_grid_is_used_when_nothing_is_fixed():
    grid = SupportClassifier()._validate_params()
    assert grid == DEFAULT_PARAM_GRID
    assert SupportClassifier(C=5.0)._validate_params()["C"] == [5.0]


# ----------------------------------------------------------------- scenes and files


def _toy_scene(rng, offset):
    """A two-box tower and a box standing apart; support[i, j]: i holds j up."""
    x = offset + rng.uniform(-0.05, 0.05)
    boxes = [
        Box(size=(0.6, 0.4, 0.4), position=(x, 1.0, 0.2)),
        Box(size=(0.6, 0.4, 0.4), position=(x + rng.uniform(-0.1, 0.1), 1.0, 0.6)),
        Box(size=(0.4, 0.3, 0.3), position=(x + rng.uniform(0.8, 1.2), 1.0, 0.15)),
    ]
    support = np.zeros((3, 3), bool)
    support[0, 1] = True
    points = np.array([b.position for b in boxes]) - [0.0, 0.2, 0.0]
    return boxes, points, support


@pytest.fixture(scope="module")
def toy_model():
    rng = np.random.default_rng(0)
    X, y = [], []
    for k in range(40):
        boxes, points, support = _toy_scene(rng, offset=0.1 * k)
        F = pair_features(boxes, points)
        rows, cols = ordered_pairs(3)
        X.append(F[rows, cols])
        y.append(support[rows, cols])
    clf = SupportClassifier(C=10.0, gamma="scale", cv=5, random_state=0)
    return clf.fit(np.concatenate(X), np.concatenate(y))


def test_support_probabilities_on_a_toy_scene(toy_model):
    boxes, points, support = _toy_scene(np.random.default_rng(99), offset=0.5)
    P = support_probabilities(boxes, points, toy_model)
    assert P.shape == (3, 3)
    assert np.all(np.diag(P) == 0)
    assert P[0, 1] > 0.8
    assert P[~support & ~np.eye(3, dtype=bool)].max() < 0.2
    # P[i, j] is the classifier's probability for the feature vector F[i, j]
    F = pair_features(boxes, points)
    np.testing.assert_allclose(P[2, 0], toy_model.predict_proba(F[2, 0][None])[0, 1])


def test_support_probabilities_small_cases(toy_model):
    assert support_probabilities([], np.zeros((0, 3)), toy_model).shape == (0, 0)
    one = support_probabilities([Box((1, 1, 1), (0, 1, 0.5))], [], toy_model)
    np.testing.assert_array_equal(one, [[0.0]])


def test_support_probabilities_refuse_coordinates_out_of_range(toy_model):
    boxes = [Box((0.6, 0.4, 0.4), (0, 3, 0.2)), Box((0.6, 0.4, 0.4), (0, 1e300, 0.6))]
    with pytest.raises(InvalidInputError, match=r"boxes\[0\] and boxes\[1\] are not finite"):
        support_probabilities(boxes, [[0, 2.8, 0.2]], toy_model)


def test_support_probabilities_needs_a_binary_classifier(rng):
    X, _ = _blobs(rng, dim=19)
    multi = SupportClassifier(C=1.0, gamma="scale", cv=3).fit(X, np.arange(len(X)) % 3)
    boxes, points, _ = _toy_scene(rng, 0.0)
    with pytest.raises(InvalidInputError, match="binary"):
        support_probabilities(boxes, points, multi)


@pytest.mark.parametrize("calibration", ["sigmoid", "isotonic", "libsvm", "hgb"])
def test_save_load_round_trip(tmp_path, toy_model, calibration):
    if calibration == "hgb":  # any trusted scikit-learn classifier can be saved too
        clf = HistGradientBoostingClassifier(max_iter=20, random_state=0)
    else:
        clf = clone(toy_model).set_params(calibration=calibration)
    X = np.random.default_rng(1).normal(size=(50, 19))
    clf.fit(np.r_[X, X + 3], np.r_[np.zeros(50, bool), np.ones(50, bool)])
    path = tmp_path / "model.skops"
    save_classifier(
        clf, path, metadata={"box_types": [[0.6, 0.4, 0.4, 10.0]], "training": {"seed": 3}}
    )
    loaded = load_classifier(path)
    np.testing.assert_array_equal(loaded.predict_proba(X), clf.predict_proba(X))
    assert loaded.metadata_["box_types"] == [[0.6, 0.4, 0.4, 10.0]]
    assert loaded.metadata_["training"] == {"seed": 3}
    assert loaded.metadata_["features"] == {"d": 1.0, "sigma": 0.5, "normaliser": "density"}
    assert set(loaded.metadata_["versions"]) == {"prsr", "scikit-learn"}


def test_loaded_feature_parameters_are_enforced(tmp_path, toy_model):
    path = tmp_path / "m.skops"
    save_classifier(
        toy_model, path, metadata={"features": {"d": 1.0, "sigma": 0.3, "normaliser": "density"}}
    )
    with pytest.raises(ModelFileError, match="sigma"):
        load_classifier(path, feature_params={"d": 1.0, "sigma": 0.5, "normaliser": "density"})
    loaded = load_classifier(path, feature_params={"d": 1.0, "sigma": 0.3})
    boxes, points, _ = _toy_scene(np.random.default_rng(5), 0.0)
    with pytest.raises(ModelFileError, match="sigma"):
        support_probabilities(boxes, points, loaded, sigma=0.5)
    # unset parameters come from the model: same as passing them explicitly
    np.testing.assert_array_equal(
        support_probabilities(boxes, points, loaded),
        support_probabilities(boxes, points, toy_model, sigma=0.3),
    )


def test_model_of_another_version_warns(tmp_path, toy_model, monkeypatch):
    path = tmp_path / "old.skops"
    monkeypatch.setattr(model_file, "_versions", lambda: {"prsr": "0.0.9", "scikit-learn": "1.2.0"})
    save_classifier(toy_model, path)
    monkeypatch.undo()
    with pytest.warns(ModelVersionWarning, match="0.0.9"):
        loaded = load_classifier(path)
    assert loaded.metadata_["versions"]["prsr"] == "0.0.9"


def _dump(payload, path):
    sio.dump(payload, path)
    return path


class Untrusted:
    def __init__(self):
        self.x = 1


@pytest.mark.parametrize(
    ("payload", "match"),
    [
        ({"format": "something else"}, "not a prsr classifier file"),
        ({"format": model_file.FILE_FORMAT, "format_version": 99}, "format version 99"),
        (
            {"format": model_file.FILE_FORMAT, "format_version": 1},
            "version 1 files do not record their feature definition",
        ),
        (
            {
                "format": model_file.FILE_FORMAT,
                "format_version": model_file.FILE_FORMAT_VERSION,
                "metadata": {},
                "classifier": None,
            },
            "lacks",
        ),
        ({"format": model_file.FILE_FORMAT, "evil": Untrusted()}, "does not trust"),
    ],
)
def test_bad_model_files_are_refused(tmp_path, payload, match):
    path = _dump(payload, tmp_path / "bad.skops")
    with pytest.raises(ModelFileError, match=match):
        load_classifier(path)


def test_bad_feature_parameters_in_file_are_refused(tmp_path, toy_model):
    path = tmp_path / "f.skops"
    _dump(
        {
            "format": model_file.FILE_FORMAT,
            "format_version": model_file.FILE_FORMAT_VERSION,
            "metadata": {"features": {"d": -1.0, "sigma": 0.5, "normaliser": "density"}},
            "classifier": toy_model,
        },
        path,
    )
    with pytest.raises(ModelFileError, match="invalid feature parameters"):
        load_classifier(path)


def _model_file(path, classifier, **feature_set):
    """A model file as another prsr version (or another tool) might have written it."""
    definition = {**model_file.feature_set(), **feature_set}
    return _dump(
        {
            "format": model_file.FILE_FORMAT,
            "format_version": model_file.FILE_FORMAT_VERSION,
            "metadata": {
                "features": {"d": 1.0, "sigma": 0.5, "normaliser": "density"},
                "feature_set": definition,
                "versions": model_file._versions(),
            },
            "classifier": classifier,
        },
        path,
    )


def test_save_records_the_feature_definition(tmp_path, toy_model):
    from prsr.features import FEATURE_NAMES, FEATURE_SET_VERSION

    path = tmp_path / "m.skops"
    save_classifier(toy_model, path)
    meta = load_classifier(path).metadata_
    assert meta["feature_set"] == {"version": FEATURE_SET_VERSION, "names": list(FEATURE_NAMES)}
    assert meta["features"] == {"d": 1.0, "sigma": 0.5, "normaliser": "density"}
    # the file written by hand with the same definition loads the same
    same = _model_file(tmp_path / "same.skops", toy_model)
    assert load_classifier(same).metadata_["feature_set"] == meta["feature_set"]


def test_save_refuses_a_classifier_of_other_features(tmp_path, rng):
    X, y = _blobs(rng, dim=20)
    clf = SupportClassifier(C=1.0, gamma="scale", cv=3).fit(X, y)
    with pytest.raises(InvalidInputError, match="fitted on 20 features"):
        save_classifier(clf, tmp_path / "x.skops")
    assert not list(tmp_path.iterdir())  # nothing written, no temporary file left


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"version": 2}, "feature set version 2; this prsr computes version 1"),
        ({"names": ["dcc"] * 19}, "names feature 1 'dcc'; this prsr computes 'bb_x_min'"),
        ({"names": [f"f{k}" for k in range(20)]}, "trained on 20 features; this prsr computes 19"),
        ({"names": None}, "records no feature definition"),
    ],
)
def test_another_feature_definition_is_refused(tmp_path, toy_model, change, match):
    path = _model_file(tmp_path / "other.skops", toy_model, **change)
    with pytest.raises(ModelFileError, match=match):
        load_classifier(path)


def test_a_classifier_of_another_feature_count_is_refused(tmp_path, rng):
    X, y = _blobs(rng, dim=20)
    clf = SupportClassifier(C=1.0, gamma="scale", cv=3).fit(X, y)
    path = _model_file(tmp_path / "wide.skops", clf)
    with pytest.raises(ModelFileError, match="fitted on 20 features; the feature set has 19"):
        load_classifier(path)


def test_missing_and_garbage_files_are_refused(tmp_path):
    with pytest.raises(ModelFileError, match="prsr train"):
        load_classifier(tmp_path / "nope.skops")
    garbage = tmp_path / "garbage.skops"
    garbage.write_bytes(b"not a zip file")
    with pytest.raises(ModelFileError, match="not a readable"):
        load_classifier(garbage)


def test_save_needs_a_fitted_classifier(tmp_path):
    with pytest.raises(NotFittedError):
        save_classifier(SupportClassifier(), tmp_path / "x.skops")


def test_shipped_default_model_loads_and_predicts():
    from prsr.classifier import default_model_path, load_default_classifier

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no version warning for the shipped file
        clf = load_default_classifier()
    assert clf is load_default_classifier()  # cached
    meta = clf.metadata_
    assert meta["features"] == {"d": 1.0, "sigma": 0.5, "normaliser": "density"}
    assert meta["feature_set"] == model_file.feature_set()
    assert clf.n_features_in_ == len(meta["feature_set"]["names"])
    assert meta["box_types"] == [[0.6, 0.4, 0.4, 10.0], [0.4, 0.3, 0.3, 5.0]]
    assert meta["data"]["num_scenes"] == 200
    assert {"pair_seed", "num_sets", "command"} <= set(meta["training"])
    assert default_model_path().stat().st_size < 300_000
    # a tower of three cartons seen from the door, and one standing apart
    boxes = [
        Box((0.6, 0.4, 0.4), (0.0, 3.5, 0.2)),
        Box((0.6, 0.4, 0.4), (0.0, 3.5, 0.6)),
        Box((0.6, 0.4, 0.4), (0.0, 3.5, 1.0)),
        Box((0.4, 0.3, 0.3), (0.9, 3.6, 0.15)),
    ]
    rng = np.random.default_rng(0)
    points = np.concatenate(
        [
            b.position
            + rng.uniform(-0.5, 0.5, (200, 3)) * b.size * [1, 0, 1]
            - [0, b.size[1] / 2, 0]
            for b in boxes
        ]
    )
    P = support_probabilities(boxes, points)
    assert P.shape == (4, 4)
    assert np.all(np.diag(P) == 0)
    assert 0.0 <= P.min() and P.max() <= 1.0


@pytest.mark.slow
def test_shipped_default_model_ranks_a_fresh_simulated_scene():
    """On a container it never saw, SUPP pairs get higher P than the others."""
    from sklearn.metrics import roc_auc_score

    from prsr.sim import generate_scene

    scene = generate_scene(7)  # training scenes have seeds derive_seed(0, k)
    seen = scene.detectable
    P = support_probabilities([scene.boxes[i] for i in seen], scene.points)
    rows, cols = ordered_pairs(len(seen))
    truth = scene.support[np.ix_(seen, seen)][rows, cols]
    assert truth.sum() >= 10
    # 0.95 on the 60 held-out configurations of docs/learning.md; 0.97 measured here
    assert roc_auc_score(truth, P[rows, cols]) > 0.9
