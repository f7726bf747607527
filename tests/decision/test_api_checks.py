"""What the Python API checks before it decides, as ``prsr decide`` does: sizes that are not
metres (a warning) and sets too large for the inference (refused before any feature)."""

import warnings

import numpy as np
import pytest

from prsr import Box
from prsr.decision import makers
from prsr.decision.recommended import RecommendedDecisionMaker
from prsr.exceptions import InvalidInputError, SceneWarning, TooLargeError
from prsr.learning.probabilities import support_probabilities
from prsr.policies import HeightDecisionMaker, PayoffDecisionMaker, recommended

CARTON = (0.6, 0.4, 0.4)


def _tower(scale=1.0, n=3):
    return [
        Box(tuple(scale * v for v in CARTON), (0.0, scale * 2.0, scale * (0.2 + 0.4 * k)))
        for k in range(n)
    ]


def _cloud(boxes):
    tops = [(b.position[0], b.position[1], b.aabb[5]) for b in boxes]
    return np.array(tops, dtype=float)


@pytest.mark.parametrize(
    "maker",
    [lambda: recommended(physics=False), PayoffDecisionMaker],
    ids=["recommended", "payoff"],
)
def test_a_scene_in_millimetres_is_decided_with_a_warning_naming_the_box(maker):
    boxes = _tower(1000.0)
    with pytest.warns(SceneWarning, match=r"boxes\[0\] is 600 m long .*3 boxes are over 12\.1 m"):
        maker().choose(boxes, _cloud(boxes), random_state=0)
    with warnings.catch_warnings(record=True) as seen:  # the user's default filter
        warnings.simplefilter("default")
        maker().choose(boxes, _cloud(boxes), random_state=0)
    messages = [str(w.message) for w in seen if w.category is SceneWarning]
    assert len(messages) == 1, messages  # once, though several steps check the boxes
    assert "millimetres or centimetres" in messages[0]
    # the same scene in metres: no warning (the suite turns warnings into errors)
    maker().choose(_tower(), _cloud(_tower()), random_state=0)


@pytest.mark.parametrize(
    "maker",
    [lambda: recommended(physics=False), PayoffDecisionMaker],
    ids=["recommended", "payoff"],
)
def test_one_box_detected_twice_is_decided_with_a_warning_naming_the_pair(maker):
    boxes = _tower()
    twice = [*boxes, boxes[2].moved(position=(0.03, 2.0, 1.0))]  # the top box, 3 cm aside
    with pytest.warns(SceneWarning, match=r"boxes\[2\] and boxes\[3\] interpenetrate by 40\.0 cm"):
        choice = maker().choose(twice, _cloud(twice), random_state=0)
    assert 0 <= choice.index < 4
    # registration errors of a few centimetres are no mark of a wrong scene: no warning
    shaken = [boxes[0], boxes[1], boxes[2].moved(position=(0.0, 2.0, 0.97))]  # 3 cm into box 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        maker().choose(shaken, _cloud(shaken), random_state=0)


@pytest.mark.parametrize(
    "maker",
    [lambda: recommended(physics=False), PayoffDecisionMaker, HeightDecisionMaker],
    ids=["recommended", "payoff", "height"],
)
def test_poses_in_a_camera_frame_are_decided_with_a_warning(maker):
    # A camera's frame (x right, y down, z forward) read as prsr's (x across, y from the
    # door, z up): "highest" is then the lowest box and the features see gravity sideways.
    # prsr decide refuses such a scene; the API said nothing.
    camera = [b.moved(position=(b.position[0], -b.position[2], b.position[1])) for b in _tower()]
    with pytest.warns(
        SceneWarning,
        match=r"boxes\[0\] pokes 40\.0 cm through the container.s door "
        r"plane \(y = 0\) .*3 boxes are outside\): are the poses in another frame",
    ):
        maker().choose(camera, _cloud(camera), random_state=0)
    below = [b.moved(position=(0.0, 2.0, -b.position[2])) for b in _tower()]  # z down
    with pytest.warns(SceneWarning, match=r"through the container's floor \(z = 0\)"):
        maker().choose(below, _cloud(below), random_state=0)
    # (w, x, y, z) quaternions of upright boxes
    wxyz = [Box(b.size, b.position, (1.0, 0.0, 0.0, 0.0)) for b in _tower()]
    with pytest.warns(SceneWarning, match=r"did you give w, x, y, z\?"):
        maker().choose(wxyz, _cloud(wxyz), random_state=0)
    # a box 5 cm into the floor (registration noise): no warning (warnings are errors here)
    sunk = [_tower()[0].moved(position=(0.0, 2.0, 0.15)), *_tower()[1:]]
    maker().choose(sunk, _cloud(sunk), random_state=0)


def test_support_probabilities_warns_about_millimetres_too():
    boxes = _tower(1000.0, n=2)
    with pytest.warns(SceneWarning, match=r"boxes\[0\] is 600 m long"):
        P = support_probabilities(boxes, _cloud(boxes))
    assert P.shape == (2, 2)


@pytest.fixture
def no_features(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the features were computed before the size was checked")

    monkeypatch.setattr(makers, "support_probabilities", refuse)


@pytest.mark.parametrize(
    ("maker", "n", "message"),
    [
        (lambda: recommended(physics=False), 65, r"hold at most 64 objects; got P of shape"),
        (lambda: recommended(method="exact"), 9, r"stops at n = 8 .*got n = 9"),
        (PayoffDecisionMaker, 65, r"hold at most 64 objects"),
        (lambda: PayoffDecisionMaker(method="exact"), 9, r"stops at n = 8"),
        (lambda: PayoffDecisionMaker(method="pyro"), 6, r"stops at n = 5"),
    ],
)
def test_too_many_boxes_are_refused_before_any_feature(no_features, maker, n, message):
    rng = np.random.default_rng(0)
    boxes = [Box(CARTON, (rng.uniform(-1, 1), rng.uniform(1, 9), 0.2)) for _ in range(n)]
    with pytest.raises(TooLargeError, match=message):
        maker().choose(boxes, np.zeros((0, 3)), random_state=0)


def test_as_many_boxes_as_the_inference_holds_reach_the_features(no_features):
    boxes = _tower(n=8)
    with pytest.raises(AssertionError, match="features were computed"):
        recommended(method="exact", physics=False).choose(boxes, np.zeros((0, 3)))


def test_the_recommended_maker_refuses_pyro_instead_of_sampling_silently():
    with pytest.raises(
        InvalidInputError,
        match=r"one of \('auto', 'exact', 'mcmc'\); got 'pyro' \('pyro': PayoffDecisionMaker",
    ):
        RecommendedDecisionMaker(method="pyro")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"nonsense": 1}, r"'nonsense'; it takes \[.*'tie_tolerance'"),
        ({"physics_candidate": 3}, r"'physics_candidate' \(did you mean 'physics_candidates'\?\)"),
        ({"num_sample": 9, "zz": 1}, r"'num_sample' \(did you mean 'num_samples'\?\).*\['zz'\]"),
    ],
)
def test_an_unknown_option_is_refused_though_exact_inference_would_never_read_it(options, message):
    """Loose keywords go to the sampler, which a small set never runs: they used to be
    accepted and ignored."""
    with pytest.raises(
        InvalidInputError, match="RecommendedDecisionMaker: unknown option " + message
    ):
        recommended(physics=False, **options)
    sampled = recommended(physics=False, num_samples=50, num_warmup=20)
    assert sampled.sampler_options == {"num_samples": 50, "num_warmup": 20}


@pytest.mark.parametrize("seed", ["a", 1.5, -1, True])
def test_a_bad_seed_is_refused_also_where_exact_inference_reads_none(seed):
    from prsr import decide

    P = [[0, 0.9, 0.2], [0.1, 0, 0.8], [0.3, 0.2, 0]]
    with pytest.raises(InvalidInputError, match="random_state must be"):
        decide(P, method="exact", random_state=seed)
    with pytest.raises(InvalidInputError, match="random_state must be"):
        recommended(physics=False).choose(_tower(), np.zeros((0, 3)), random_state=seed)
    assert decide(P, method="exact", random_state=0).action == decide(P, method="exact").action
