"""The public API given the wrong kind of value: a clear InvalidInputError naming the argument,
not Python's TypeError, ValueError or AttributeError from deep inside (each case below
raised one of those before)."""

from __future__ import annotations

import numpy as np
import pytest

from prsr import Box, decide, pair_features, support_probabilities
from prsr.exceptions import InvalidInputError
from prsr.experiments.detection import detection_model
from prsr.experiments.study import unload_containers
from prsr.interactive import decision_figure
from prsr.io import Scene, check_output_folder, save_points, save_scene, scene_to_dict
from prsr.learning import dbaf, load_classifier, save_classifier
from prsr.plotting import plot_decision, plot_marginals, plot_payoff_matrix, plot_scene
from prsr.policies import PayoffDecisionMaker, recommended
from prsr.sim import (
    derive_seed,
    generate_dataset,
    incomplete_sets,
    kinect_axial_sigma,
    kinect_lateral_sigma,
    load_dataset,
)

BOXES = (Box((0.4, 0.4, 0.4), (0.0, 2.0, 0.2)),)
SCENE = Scene(ids=("a",), boxes=BOXES)
CLOUD = np.zeros((0, 3))
DECISION = decide([[0.0, 0.5], [0.5, 0.0]])

CASES = [
    (lambda: Scene(ids=3, boxes=BOXES), r"^Scene ids must be a sequence \(one per box\); got 3\."),
    (lambda: Scene(ids="a", boxes=BOXES), r"^Scene ids must be a sequence .*; got 'a'\."),
    (lambda: Scene(ids=("a",), boxes=None), r"^Scene boxes must be a sequence .*; got None\."),
    (lambda: save_scene(3, SCENE), r"^path must be the scene file's path to write; got 3\."),
    (lambda: save_scene("s.json", 3), r"^scene must be a prsr\.io\.Scene or an \(ids, boxes\)"),
    (lambda: save_scene("s.json", "ab"), r"an \(ids, boxes\) pair; got \"ab\"\."),
    (lambda: scene_to_dict([SCENE]), r"^scene must be a prsr\.io\.Scene; got list\."),
    (lambda: save_points(None, np.zeros((1, 3))), r"^path must be the point-cloud file's"),
    (lambda: save_points("p.npy", "x"), r"^points must be an \(N, 3\) array .*; got 'x'\."),
    (lambda: check_output_folder(None), r"^--out must be a folder's path; got None\."),
    (lambda: generate_dataset(3, 1, 0, progress=False), r"^out_dir must be a folder's path"),
    (lambda: load_dataset(None), r"^directory must be a data set folder's path; got None\."),
    (lambda: derive_seed(2.5, 1), r"got seed=2\.5\.$"),  # was derive_seed(2, 1), silently
    (lambda: derive_seed(1, -1), r"got keys\[0\]=-1\.$"),
    (lambda: derive_seed("7"), r"integers >= 0 \(a seed, then keys\); got seed='7'\.$"),
    (lambda: incomplete_sets(SCENE), r"^scene must be a prsr\.sim\.SimulatedScene .*; got Scene"),
    # AttributeError: 'str' object has no attribute 'classes_', at the first decision
    (lambda: PayoffDecisionMaker("model.skops"), r"^classifier must be a fitted binary class"),
    (lambda: support_probabilities(BOXES, CLOUD, 3), r"; got int 3\. A model file is read"),
    (lambda: support_probabilities(None, CLOUD), r"^boxes must be a sequence of prsr\.Box; got"),
    (lambda: pair_features(3, CLOUD), r"^boxes must be a sequence of prsr\.Box; got 3\.$"),
    (lambda: recommended(method=np.zeros(0)), r"^method must be one of"),  # numpy's truth
    (lambda: unload_containers(1, [np.zeros(0)]), r"^policy must be one of"),
    (lambda: detection_model(np.zeros(0)), r"^detection must be one of"),
    (lambda: load_classifier(None), r"^path must be a model file's path \(\.skops\); got None"),
    (lambda: save_classifier(None, "m.skops"), r"^classifier must be a fitted scikit-learn"),
    (lambda: save_classifier(None, 3), r"^path must be the model file's path to write; got 3"),
    # the arguments swapped: TypeError 'Decision' object is not iterable
    (lambda: decision_figure(DECISION, BOXES), r"^boxes must be a sequence of prsr\.Box"),
    (lambda: decision_figure(BOXES, BOXES), r"^decision_figure takes \(boxes, decision, \.\.\.\)"),
    (lambda: plot_decision(BOXES, None), r"^plot_decision takes .*; got NoneType\.$"),
    (lambda: plot_scene(3), r"^boxes must be a sequence of prsr\.Box; got int\.$"),
    (lambda: plot_payoff_matrix(DECISION), r"^payoff must be a prsr\.PayoffMatrix"),
    (lambda: plot_marginals("x"), r"must be a square \(n, n\) matrix of numbers; got 'x'\."),
    # numpy's "cannot reshape" and "could not convert string to float"
    (lambda: dbaf([1.0, 2.0], CLOUD), r"^centres must be an \(n, 3\) array .*; got shape \(2,\)"),
    (lambda: dbaf("x", CLOUD), r"^centres must be an \(n, 3\) array of box centres; got 'x'\."),
    (lambda: kinect_axial_sigma("far"), r"^depth must be a number or an array of depths"),
    (lambda: kinect_lateral_sigma(1.0, None), r"^incidence must be a number .*; got None\."),
]


@pytest.mark.parametrize("call, match", CASES, ids=[str(k) for k in range(len(CASES))])
def test_the_wrong_kind_of_value_is_refused_by_name(call, match, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InvalidInputError, match=match):
        call()
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_a_data_set_file_given_for_its_folder_says_which_folder(tmp_path):
    data = tmp_path / "data"
    generate_dataset(data, 1, 0, progress=False)
    for given in (data / "manifest.json", data / "scene_00000.npz"):
        with pytest.raises(InvalidInputError, match=rf"is a file; .*: pass '{data}'\.$"):
            load_dataset(given)  # NotADirectoryError on 'manifest.json/manifest.json' before
    with pytest.raises(InvalidInputError, match=r"out_dir .*manifest\.json: is a file, not a fol"):
        generate_dataset(data / "manifest.json", 1, 0, progress=False)  # FileExistsError
    assert len(load_dataset(data)) == 1
