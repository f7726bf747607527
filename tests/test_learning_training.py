from types import SimpleNamespace

import numpy as np
import pytest
from sklearn.linear_model import LogisticRegression

from prsr import Box
from prsr.classifier import SupportClassifier
from prsr.exceptions import InvalidInputError
from prsr.features import pair_features
from prsr.training import (
    PAPER_FIG5A,
    classification_report,
    draw_incomplete_sets,
    evaluate_protocol,
    expected_calibration_error,
    pair_dataset,
    plot_confusion,
    plot_reliability,
    plot_roc,
    reliability_curve,
    roc_summary,
    split_by_configuration,
    train_support_classifier,
    training_pairs,
)


def _fake_scene(rng, n_columns=4, height=3):
    """Columns of stacked boxes; in a column every box supports all boxes above it."""
    boxes, column, level = [], [], []
    for c in range(n_columns):
        for h in range(height):
            boxes.append(
                Box((0.6, 0.4, 0.4), (0.7 * c + rng.uniform(-0.02, 0.02), 2.0, 0.2 + 0.4 * h))
            )
            column.append(c)
            level.append(h)
    column, level = np.array(column), np.array(level)
    support = (column[:, None] == column[None, :]) & (level[:, None] < level[None, :])
    points = np.array([b.position for b in boxes]) - [0.0, 0.2, 0.0]
    detectable = np.flatnonzero(rng.random(len(boxes)) < 0.8)
    if len(detectable) < 5:
        detectable = np.arange(5)
    return SimpleNamespace(boxes=boxes, points=points, support=support, detectable=detectable)


def _draw(scene, size, num_sets, random_state):
    det = np.asarray(scene.detectable)
    return [np.sort(random_state.choice(det, size, replace=False)) for _ in range(num_sets)]


@pytest.fixture
def scenes(rng):
    return [_fake_scene(rng) for _ in range(10)]


def test_pair_dataset_matches_the_features_of_each_set(scenes):
    sets = [[[0, 3, 5], [1, 2]], [[4, 0, 7]]]
    data = pair_dataset(scenes[:2], sets)
    assert len(data) == 6 + 2 + 6
    assert data.X.shape == (14, 19)
    for row in range(len(data)):
        scene = scenes[data.scene[row]]
        i, j = data.pairs[row]
        assert data.y[row] == scene.support[i, j]
        members = next(s for s in sets[data.scene[row]] if i in s and j in s)
        F = pair_features([scene.boxes[b] for b in members], scene.points)
        a, b = members.index(i), members.index(j)
        np.testing.assert_allclose(data.X[row], F[a, b], rtol=1e-12)
    assert sorted(set(data.set_id.tolist())) == [0, 1, 2]


def test_all_detected_pairs_and_unique(scenes):
    scene = scenes[0]
    k = len(scene.detectable)
    data = pair_dataset([scene])
    assert len(data) == k * (k - 1)
    assert np.all(data.set_id == -1)
    doubled = pair_dataset([scene], [[scene.detectable, scene.detectable]])
    assert len(doubled) == 2 * k * (k - 1)
    assert len(doubled.unique()) == k * (k - 1)


def test_pair_dataset_refuses_bad_sets(scenes):
    with pytest.raises(InvalidInputError, match="outside"):
        pair_dataset(scenes[:1], [[[0, 99]]])
    with pytest.raises(InvalidInputError, match="repeated"):
        pair_dataset(scenes[:1], [[[0, 0, 1]]])
    with pytest.raises(InvalidInputError, match="each of the 2 scenes"):
        pair_dataset(scenes[:2], [[[0, 1]]])
    with pytest.raises(InvalidInputError, match="support"):
        pair_dataset([SimpleNamespace(boxes=[], points=[], detectable=[])])


def test_split_by_configuration():
    train, test = split_by_configuration(200, 0.3, random_state=4)
    assert len(train) == 140 and len(test) == 60
    assert not set(train) & set(test)
    assert sorted([*train, *test]) == list(range(200))
    again = split_by_configuration(200, 0.3, random_state=4)
    np.testing.assert_array_equal(train, again[0])
    with pytest.raises(InvalidInputError, match="test_fraction"):
        split_by_configuration(10, 1.0)


def test_classification_report_by_hand():
    y = np.array([1, 1, 1, 0, 0, 0, 0, 0], bool)
    p = np.array([0.9, 0.6, 0.2, 0.1, 0.1, 0.7, 0.3, 0.0])
    r = classification_report(y, p)
    assert r["confusion"] == [[4, 1], [1, 2]]
    assert r["supp_success"] == pytest.approx(2 / 3)
    assert r["not_supp_success"] == pytest.approx(4 / 5)
    assert r["balanced_error_rate"] == pytest.approx(1 - (2 / 3 + 4 / 5) / 2)
    assert r["accuracy"] == pytest.approx(6 / 8)
    assert r["brier"] == pytest.approx(np.mean((p - y) ** 2))


def test_calibration_error_by_hand():
    # bins [0.1, 0.2): p = 0.15 twice, one positive; [0.9, 1]: p = 0.95, positive
    y = [1, 0, 1]
    p = [0.15, 0.15, 0.95]
    expected = (2 / 3) * abs(0.5 - 0.15) + (1 / 3) * abs(1 - 0.95)
    assert expected_calibration_error(y, p) == pytest.approx(expected)
    curve = reliability_curve(y, p)
    assert curve["count"].tolist() == [0, 2, 0, 0, 0, 0, 0, 0, 0, 1]
    assert curve["frequency"][1] == pytest.approx(0.5)


def test_roc_summary_by_hand():
    # positives at 0.9 and 0.4, negatives at 0.8, 0.3, 0.2, 0.1, 0.05, 0.0 (6):
    # a not-SUPP rate >= 87.5 % allows no false positive -> only the 0.9 positive
    y = [True, True, False, False, False, False, False, False]
    p = [0.9, 0.4, 0.8, 0.3, 0.2, 0.1, 0.05, 0.0]
    assert roc_summary(y, p)["supp_success_at_paper_not_supp"] == 0.5
    assert np.isnan(roc_summary([True, True], [0.3, 0.4])["supp_success_at_paper_not_supp"])


def test_draw_incomplete_sets_is_seeded(scenes):
    a = draw_incomplete_sets(scenes, set_size=4, num_sets=2, random_state=1, draw_sets=_draw)
    b = draw_incomplete_sets(scenes, set_size=4, num_sets=2, random_state=1, draw_sets=_draw)
    assert all(np.array_equal(x, y) for sa, sb in zip(a, b) for x, y in zip(sa, sb))
    assert all(len(s) == 2 and all(len(x) == 4 for x in s) for s in a)


def test_training_pairs_modes(scenes):
    sets = training_pairs(
        scenes, pairs="sets", set_size=5, num_sets=3, random_state=0, draw_sets=_draw
    )
    every = training_pairs(scenes, pairs="all")
    assert len(sets) <= 10 * 3 * 20
    assert len(every) == sum(len(s.detectable) * (len(s.detectable) - 1) for s in scenes)
    with pytest.raises(InvalidInputError, match="pairs"):
        training_pairs(scenes, pairs="some")


def test_scenes_that_give_no_training_pair_are_refused_before_scikit_learn(rng):
    small = _fake_scene(rng, n_columns=1, height=2)
    small.detectable = np.arange(2)  # two detected boxes: no strict subset of 2
    with pytest.raises(InvalidInputError, match="no training pairs: the one scene has more"):
        train_support_classifier([small], set_size=2)
    single = _fake_scene(rng, n_columns=1, height=1)
    single.detectable = np.arange(1)
    with pytest.raises(InvalidInputError, match="none of the 2 scenes has two detected boxes"):
        train_support_classifier([single, single], pairs="all")
    fitted = train_support_classifier([small], SupportClassifier(C=1.0, gamma=1.0), pairs="all")
    assert fitted.metadata_["training"]["num_pairs"] == 2  # both orders of the one pair


def test_protocol_holds_test_scenes_out(scenes, rng):
    more = scenes + [_fake_scene(rng) for _ in range(10)]
    clfs = {
        "svm": SupportClassifier(C=10.0, gamma="scale", cv=3, random_state=0),
        "logistic": LogisticRegression(max_iter=1000),
    }
    r = evaluate_protocol(more, clfs, set_size=5, num_sets=2, random_state=3, draw_sets=_draw)
    train, test = set(r["split"]["train"]), set(r["split"]["test"])
    assert len(test) == 6 and len(train) == 14 and not train & test
    assert r["counts"]["test_pairs"] == 6 * 2 * 20
    assert r["paper"] == PAPER_FIG5A
    for name in clfs:
        res = r["results"][name]
        assert sum(map(sum, res["confusion"])) == r["counts"]["test_pairs"]
        assert 0 <= res["balanced_error_rate"] <= 1
    # the columns are learnable from the bounding-box differences
    assert r["results"]["svm"]["balanced_error_rate"] < 0.2
    again = evaluate_protocol(more, clfs, set_size=5, num_sets=2, random_state=3, draw_sets=_draw)
    assert again["results"]["svm"]["confusion"] == r["results"]["svm"]["confusion"]


def test_local_protocol_and_the_paper_class_mix(scenes, rng):
    more = scenes + [_fake_scene(rng) for _ in range(10)]
    clfs = {"logistic": LogisticRegression(max_iter=1000)}
    runs = {
        protocol: evaluate_protocol(more, clfs, num_sets=2, random_state=3, protocol=protocol)
        for protocol in ("random", "local")
    }
    share = {k: r["counts"]["test_supp"] / r["counts"]["test_pairs"] for k, r in runs.items()}
    # a column's boxes are each other's nearest neighbours: local sets hold its supports
    assert share["local"] > share["random"]
    assert runs["local"]["settings"]["protocol"] == "local"
    mixed = evaluate_protocol(
        more, clfs, num_sets=2, random_state=3, protocol="local", not_supp_per_supp=2.0
    )
    for kind in ("train", "test"):
        supp, pairs = mixed["counts"][f"{kind}_supp"], mixed["counts"][f"{kind}_pairs"]
        assert supp == runs["local"]["counts"][f"{kind}_supp"]  # every SUPP pair kept
        assert pairs - supp == 2 * supp
    res = mixed["results"]["logistic"]
    prior = mixed["counts"]["train_supp"] / mixed["counts"]["train_pairs"]
    assert res["at_prior"]["threshold"] == pytest.approx(prior)
    assert 0 < res["at_tuned"]["threshold"] < 1
    for rule in ("at_prior", "at_tuned"):
        assert sum(map(sum, res[rule]["confusion"])) == mixed["counts"]["test_pairs"]
    with pytest.raises(InvalidInputError, match="protocol must be"):
        evaluate_protocol(more, clfs, protocol="near")


def test_figures_are_written(tmp_path):
    r = classification_report([True, False, True, False], [0.8, 0.3, 0.4, 0.1])
    r["reliability"] = {
        k: v.tolist() for k, v in reliability_curve([1, 0, 1, 0], [0.8, 0.3, 0.4, 0.1]).items()
    }
    plot_confusion(r, tmp_path / "cm.png", title="toy")
    r["roc"] = roc_summary([True, False, True, False], [0.8, 0.3, 0.4, 0.1])
    plot_reliability({"toy": r}, tmp_path / "rel.png")
    plot_roc({"toy": r}, tmp_path / "roc.png")
    assert (tmp_path / "roc.png").stat().st_size > 1000
    assert (tmp_path / "cm.png").stat().st_size > 1000
    assert (tmp_path / "rel.png").stat().st_size > 1000


# ------------------------------------------------------------------ prsr train (CLI)


# A fixed SVM (no grid search) and few folds keep the command tests fast.
_FIXED = ["--C", "1", "--gamma", "0.1", "--cv", "3", "--num-sets", "3"]


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """A small simulated data set of the user's own box types, made by `prsr train`."""
    from prsr.cli import main

    folder = tmp_path_factory.mktemp("train")
    data = folder / "data"
    model = folder / "model.skops"
    code = main(
        [
            "train", "--data", str(data), "--scenes", "8", "--seed", "3",
            "--box-type", "0.5,0.4,0.4,8", "--box-type", "0.4,0.4,0.3,5",
            "--min-boxes", "14", "--max-boxes", "16", "--workers", "1",
            *_FIXED, "--out", str(model), "--quiet",
        ]
    )  # fmt: skip
    assert code == 0
    return folder, data, model


@pytest.mark.slow
def test_train_command_writes_a_model_with_its_metadata(simulated):
    from prsr.classifier import load_classifier, support_probabilities
    from prsr.sim import load_dataset

    _, data, model = simulated
    clf = load_classifier(model, feature_params={"d": 1.0, "sigma": 0.5})
    meta = clf.metadata_
    assert meta["box_types"] == [[0.5, 0.4, 0.4, 8.0], [0.4, 0.4, 0.3, 5.0]]
    assert meta["data"]["seed"] == 3 and meta["data"]["num_scenes"] == 8
    assert meta["training"]["set_size"] == 5 and meta["training"]["num_sets"] == 3
    assert "--num-sets 3" in meta["training"]["command"]
    scene = load_dataset(data)[0]
    P = support_probabilities([scene.boxes[i] for i in scene.detectable[:5]], scene.points, clf)
    assert P.shape == (5, 5) and np.all(np.diag(P) == 0)
    assert 0 <= P.min() and P.max() <= 1


@pytest.mark.slow
def test_train_command_is_reproducible(simulated):
    from prsr.classifier import load_classifier
    from prsr.cli import main

    folder, data, model = simulated
    again = folder / "again.skops"
    args = ["train", "--data", str(data), *_FIXED, "--out", str(again), "--quiet"]
    assert main(args) == 0
    X = np.random.default_rng(0).normal(size=(20, 19))
    np.testing.assert_array_equal(
        load_classifier(again).predict_proba(X), load_classifier(model).predict_proba(X)
    )


@pytest.mark.slow
def test_train_command_writes_a_gradient_boosting_model(simulated):
    from sklearn.ensemble import HistGradientBoostingClassifier

    from prsr.classifier import load_classifier
    from prsr.cli import main

    folder, data, _ = simulated
    path = folder / "hgb.skops"
    args = ["train", "--data", str(data), "--classifier", "hist-gradient-boosting",
            "--pairs", "all", "--out", str(path), "--quiet"]  # fmt: skip
    assert main(args) == 0
    clf = load_classifier(path)
    assert isinstance(clf, HistGradientBoostingClassifier)
    assert clf.metadata_["training"]["pairs"] == "all"
    assert "--classifier hist-gradient-boosting" in clf.metadata_["training"]["command"]


@pytest.mark.slow
def test_train_command_evaluates_the_protocol(simulated, capsys):
    import json

    from prsr.cli import main

    folder, data, _ = simulated
    top = folder / "report"
    args = ["train", "--data", str(data), "--evaluate", *_FIXED, "--report", str(top),
            "--protocol", "both", "--not-supp-ratio", "2"]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "paper, Fig. 5a" in out and "78.4%" in out
    assert "== local incomplete sets ==" in out and "@tuned" in out
    for protocol in ("random", "local"):
        report = top / protocol
        result = json.loads((report / "report.json").read_text())
        assert result["settings"]["protocol"] == protocol
        assert set(result["results"]) == {"svm", "hist-gradient-boosting"}
        assert not set(result["split"]["train"]) & set(result["split"]["test"])
        assert len(result["split"]["test"]) == 2  # 30 % of 8 configurations
        c = result["counts"]
        assert c["test_pairs"] - c["test_supp"] <= 2 * c["test_supp"]  # the 2:1 mix
        for name in result["results"]:
            for suffix in ("", "_prior", "_tuned"):
                assert (report / f"confusion_{name}{suffix}.png").exists()
        assert (report / "reliability.png").exists() and (report / "roc.png").exists()
        assert 0 <= result["results"]["svm"]["roc"]["supp_success_at_paper_not_supp"] <= 1


@pytest.mark.parametrize(
    "argv",
    [
        ["--box-type", "0.5,0.4"],
        ["--box-type", "0.5,0.4,-0.4,8"],
        ["--normaliser", "gauss"],
    ],
)
def test_train_command_bad_arguments(tmp_path, argv):
    from prsr.cli import main

    with pytest.raises(SystemExit) as info:
        main(["train", "--data", str(tmp_path), *argv])
    assert info.value.code == 2


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--set-size", "1"], "--set-size"),
        (["--sigma", "0"], "sigma"),
        (["--cv", "1"], "--cv"),
        (["--evaluate", "--not-supp-ratio", "0"], "--not-supp-ratio must be"),
        (["--protocol", "local"], "--protocol sets the --evaluate protocol"),
    ],
)
def test_train_command_bad_values(tmp_path, argv, message, capsys):
    from prsr.cli import main

    assert main(["train", "--data", str(tmp_path), *argv]) == 2
    assert message in capsys.readouterr().err


def test_train_command_unknown_model(tmp_path, capsys):
    from prsr.cli import main

    assert main(["train", "--data", str(tmp_path), "--evaluate", "--models", "svm,forest"]) == 2
    assert "--models" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # refused before simulating anything
