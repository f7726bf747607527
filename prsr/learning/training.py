"""Training the support classifier on simulated scenes, and recording how it was trained.

The paper (Section V.A) simulates 200 containers of 30-40 cartons of two sizes,
draws incomplete sets (ISets) of 5 boxes seen by the sensor, labels every ordered
pair of an ISet by the removal test, trains on 70 % and validates on 30 %.  Here
the split is by configuration (no test scene is ever seen in training) and the
hyper-parameter folds are grouped by scene too.  The pairs are made by
:mod:`prsr.learning.pairs`, the protocol of Fig. 5a is
:mod:`prsr.experiments.learning_protocol`.

A *scene* is anything with ``boxes`` (n prsr.Box), ``points`` (N, 3), ``support``
((n, n) bool, ``support[i, j]`` = i supports j) and ``detectable`` (indices), as
:class:`prsr.sim.SimulatedScene`.  Nothing here imports the simulator.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from functools import partial

from .._moved import moved_names
from .._validation import check_random_state
from ..exceptions import InvalidInputError
from ..scene.incomplete import check_protocol, draw_sets
from .classifier import SupportClassifier
from .features import check_feature_params
from .pairs import training_pairs

# Names this module held before issue 12 split it; ``prsr.training.X`` keeps working.
_MOVED = (
    {
        name: "prsr.learning.pairs"
        for name in ("PairDataset", "pair_dataset", "split_by_configuration", "training_pairs")
    }
    | {
        name: "prsr.learning.calibration"
        for name in (
            "PAPER_FIG5A",
            "classification_report",
            "expected_calibration_error",
            "fit_and_report",
            "positive_probabilities",
            "reliability_curve",
            "roc_summary",
        )
    }
    | {
        name: "prsr.experiments.learning_protocol"
        for name in ("evaluate_protocol", "plot_confusion", "plot_reliability", "plot_roc")
    }
    | {"draw_incomplete_sets": "prsr.scene.incomplete"}
)

__getattr__ = moved_names(__name__, _MOVED)


def train_support_classifier(
    scenes: Sequence,
    classifier=None,
    *,
    pairs: str = "sets",
    set_size: int = 5,
    num_sets: int = 1,
    random_state=0,
    draw_sets=None,
    progress=None,
    metadata: dict | None = None,
    **feature_params,
):
    """Fit a support classifier on the pairs of some scenes and record how.

    Parameters
    ----------
    scenes : sequence of scenes
    classifier : unfitted classifier, optional
        Default: ``SupportClassifier(random_state=<derived from random_state>)``.
    pairs, set_size, num_sets
        Which pairs to train on (:func:`training_pairs`).
    random_state : int or Generator
        Seeds the incomplete sets (and the default classifier).
    metadata : dict, optional
        Extra entries for the model's ``metadata_`` (box types, data seeds, ...).

    Returns
    -------
    classifier
        Fitted, with ``metadata_`` holding the feature parameters, the pair
        settings, the counts and ``metadata``; :func:`prsr.classifier.save_classifier`
        writes it all.
    """
    params = check_feature_params(**feature_params)
    rng = check_random_state(random_state)
    scenes = list(scenes)  # a data set on disk is read once
    if classifier is None:
        classifier = SupportClassifier(random_state=int(rng.integers(2**31 - 1)))
    data = training_pairs(
        scenes,
        pairs=pairs,
        set_size=set_size,
        num_sets=num_sets,
        random_state=rng,
        draw_sets=draw_sets,
        progress=progress,
        **params,
    )
    if len(data) == 0:  # before scikit-learn's "Found array with 0 sample(s)"
        who = "the one scene has" if len(scenes) == 1 else f"none of the {len(scenes)} scenes has"
        if pairs == "sets":
            why = (
                f"{who} more than set_size={set_size} detected boxes, so none gives an "
                "incomplete set (a strict subset of its detected boxes). Train on more or larger "
                "scenes (--scenes, --min-boxes), with a smaller set_size (--set-size) or "
                "pairs='all' (--pairs all)"
            )
        else:
            why = f"{who} two detected boxes. Train on more or larger scenes"
        raise InvalidInputError(f"no training pairs: {why}.")
    if "groups" in inspect.signature(classifier.fit).parameters:
        classifier.fit(data.X, data.y, groups=data.scene)
    else:
        classifier.fit(data.X, data.y)
    meta = dict(metadata or {})
    meta["features"] = params
    meta.setdefault("training", {}).update(
        pairs=pairs,
        set_size=set_size,
        num_sets=num_sets,
        num_scenes=len(scenes),
        num_pairs=len(data),
        num_supp=int(data.y.sum()),
    )
    classifier.metadata_ = meta
    return classifier


def train_classifier(
    scenes,
    *,
    pairs: str = "all",
    sets_per_scene: int = 5,
    protocol: str = "random",
    random_state=0,
    **classifier_options,
):
    """Fit a :class:`prsr.classifier.SupportClassifier` on the labelled pairs of some scenes.

    ``pairs="all"`` takes every ordered pair of detected boxes, the paper's training
    for its real configuration (section V.A.2); ``pairs="sets"`` the pairs of
    ``sets_per_scene`` random incomplete sets of 5 detected boxes per scene, as
    for its simulated configurations (section V.A.1).  The folds of the grid
    search are grouped by scene.

    Parameters
    ----------
    scenes : sequence of prsr.sim.SimulatedScene
    pairs : {"all", "sets"}, default "all"
    sets_per_scene : int, default 5
    protocol : {"random", "local"}, default "random"
        The kind of incomplete sets for ``pairs="sets"``
        (:func:`prsr.scene.incomplete.draw_sets`).
    random_state : int, default 0
        Seeds the set draws and the classifier (fold shuffling).
    **classifier_options
        Further :class:`SupportClassifier` parameters (``param_grid``, ``cv``, ...).

    Returns
    -------
    SupportClassifier
        Fitted by :func:`train_support_classifier` (the one trainer); ``training_``
        records the scenes, pairs and SUPP pairs used.
    """
    scenes = list(scenes)
    clf = train_support_classifier(
        scenes,
        SupportClassifier(random_state=random_state, **classifier_options),
        pairs=pairs,
        set_size=5,
        num_sets=sets_per_scene,
        random_state=random_state,
        draw_sets=partial(draw_sets, protocol=check_protocol(protocol)),
    )
    clf.training_ = {
        "scenes": len(scenes),
        "scene_seeds": [int(s.seed) for s in scenes],
        "pairs": clf.metadata_["training"]["num_pairs"],
        "supp_pairs": clf.metadata_["training"]["num_supp"],
        "pairs_from": pairs if pairs == "all" else f"{protocol} sets",
    }
    return clf
