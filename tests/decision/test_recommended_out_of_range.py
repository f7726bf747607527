"""Issue 16: outside the training data the recommended maker still takes a box with nothing
on top, on the rebuilt real pile (``prsr.experiments.paper.real_configuration``: four carton
sizes, two of them outside the shipped model's training sizes, a carton leaning 44 degrees
and one lying tilted 18 degrees, a smaller container).  Ground truth: the simulator's
support labels and a removal test of the true pile.  The whole measurement is
``benchmarks/out_of_range.py`` (docs/decisions.md, "Out of the training range")."""

import itertools

import numpy as np
import pytest

from prsr.decision.evidence import impossible_support
from prsr.experiments.paper import MOCKUP_OPTIONS, real_configuration_scene, registration_errors
from prsr.policies import recommended
from prsr.sim import Container, removal_test

BOX_KEYS = ("width", "height", "length", "wall_thickness")
MOCKUP = {k: v for k, v in MOCKUP_OPTIONS.items() if k in BOX_KEYS}


@pytest.fixture(scope="module")
def pile():
    return real_configuration_scene(0)


def _free_topped(scene):
    return {k for k in range(scene.n) if not scene.support[k].any()}


def test_the_pile_is_outside_the_training_data_and_has_loaded_boxes(pile):
    from prsr.learning.model_file import load_default_classifier

    trained = {tuple(t[:3]) for t in load_default_classifier().metadata_["box_types"]}
    sizes = {tuple(float(x) for x in b.size) for b in pile.boxes}
    assert sizes - trained  # carton sizes the model never saw
    free = _free_topped(pile)
    assert free and len(free) < pile.n  # a wrong choice is possible


def test_with_the_whole_pile_detected_the_choice_has_nothing_on_top(pile):
    container = Container(**MOCKUP)
    maker = recommended(container=container)
    d = maker.decide(
        maker.probabilities(list(pile.boxes), pile.points),
        list(pile.boxes),
        points=pile.points,
        random_state=0,
        bounds=container.bounds,
    )
    assert d.action in _free_topped(pile)
    assert not removal_test(list(pile.boxes), remove=d.action, **MOCKUP).moved.any()
    # the hard factors: no box lying wholly above another supports it in the model
    assert np.all(d.P[impossible_support(list(pile.boxes))] == 0)
    # with registration errors of 2 cm / 5 degrees (one draw) it still is
    seen = registration_errors(pile.boxes, 0.02, 5.0, random_state=0)
    c = maker.choose(seen, pile.points, random_state=0)
    assert c.index in _free_topped(pile)


def test_every_set_of_five_gets_a_box_with_nothing_on_top(pile):
    """Each of the 21 sets of 5 of the 7 boxes holds a free-topped box (only 4 are loaded)."""
    maker = recommended(physics=False)
    bounds = Container(**MOCKUP).bounds
    free = _free_topped(pile)
    for idx in itertools.combinations(range(pile.n), 5):
        boxes = [pile.boxes[i] for i in idx]
        P = maker.probabilities(boxes, pile.points)
        c = maker.choose_from_probabilities(P, boxes, points=pile.points, bounds=bounds)
        assert idx[c.index] in free, idx
