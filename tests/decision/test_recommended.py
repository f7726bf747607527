"""The recommended decision maker (issue 16): hard geometry, unseen load, height ties."""

import json

import numpy as np
import pytest

from prsr import Box
from prsr.decision.recommended import RecommendedDecisionMaker, impossible_support, unseen_load
from prsr.exceptions import InvalidInputError
from prsr.policies import PayoffDecisionMaker, recommended
from prsr.sim import simulate_configuration

CARTON = (0.4, 0.4, 0.4)


def _random_boxes(rng, n):
    out = []
    for _ in range(n):
        size = rng.uniform(0.2, 0.6, 3)
        pos = (rng.uniform(-1, 1), rng.uniform(1, 3), rng.uniform(0.1, 1.5))
        yaw = rng.uniform(-0.3, 0.3)
        out.append(Box(size, pos, (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2))))
    return out


def test_default_bounds_are_the_default_container():
    from prsr.decision.evidence import DEFAULT_BOUNDS
    from prsr.sim import Container

    np.testing.assert_allclose(DEFAULT_BOUNDS, Container().bounds)


def test_impossible_support_is_bottom_above_top_by_corners():
    rng = np.random.default_rng(0)
    boxes = _random_boxes(rng, 12)
    got = impossible_support(boxes, tol=0.02)
    for i, a in enumerate(boxes):
        for j, b in enumerate(boxes):
            # independent reference: the lowest corner of i against the highest corner of j
            expect = i != j and a.corners[:, 2].min() >= b.corners[:, 2].max() - 0.02
            assert got[i, j] == expect


def test_unseen_load_sees_the_undetected_box_on_a_detected_one():
    # a two-box tower and a lone box beside it, scanned by the simulated sensor
    boxes = [
        Box(CARTON, (-0.3, 2.5, 0.2), mass=5.0),
        Box(CARTON, (-0.3, 2.5, 0.6), mass=5.0),
        Box(CARTON, (0.5, 2.5, 0.2), mass=5.0),
    ]
    scene = simulate_configuration(boxes)
    assert scene.support[0, 1] and not scene.support[2].any()  # the physics agrees
    low, top, lone = scene.boxes
    # only the bottom of the tower and the lone box are detected
    load = unseen_load([low, lone], scene.points)
    assert load.tolist() == [1.0, 0.0]
    # with the top box detected too, its points are explained
    assert unseen_load([low, top, lone], scene.points).tolist() == [0.0, 0.0, 0.0]
    # a three-box tower of which only the bottom is seen carries two unseen boxes
    three = simulate_configuration([Box(CARTON, (0.0, 2.5, 0.2 + 0.4 * k)) for k in range(3)])
    assert unseen_load([three.boxes[0]], three.points).tolist() == [2.0]


def test_unseen_load_beside_and_below_a_detected_box_is_an_option():
    # A row of three cartons on the floor and one on the middle of them, scanned by the
    # simulated sensor.  Only the middle floor carton and the one on top are detected.
    boxes = [Box(CARTON, (x, 2.5, 0.2), mass=5.0) for x in (-0.41, 0.0, 0.41)]
    scene = simulate_configuration([*boxes, Box(CARTON, (0.0, 2.5, 0.6), mass=5.0)])
    _, middle, _, top = scene.boxes
    seen = [middle, top]
    assert unseen_load(seen, scene.points).tolist() == [0.0, 0.0]  # nothing on top
    # undetected neighbours touch the middle carton on both sides
    assert unseen_load(seen, scene.points, sides=0.1).tolist() == [2.0, 0.0]
    # the top carton stands on a detected box: nothing unexplained beneath either
    assert unseen_load(seen, scene.points, below=0.1).tolist() == [0.0, 0.0]
    # with the middle floor carton undetected, the top one has an undetected box under it
    assert unseen_load([top], scene.points, below=0.1).tolist() == [1.0]
    # and with every box detected nothing is unexplained anywhere
    every = unseen_load(list(scene.boxes), scene.points, sides=0.1, below=0.1)
    assert every.tolist() == [0.0] * 4
    with pytest.raises(InvalidInputError, match="sides"):
        unseen_load(seen, scene.points, sides=-0.1)


def _front_face(box, steps=12):
    # points on the face of ``box`` that looks at the door (local -y), inside its edges
    g = np.linspace(-0.45, 0.45, steps)
    half = 0.5 * np.asarray(box.size)
    local = np.array([(u * 2 * half[0], -half[1], v * 2 * half[2]) for u in g for v in g])
    return np.asarray(box.position) + local @ box.rotation.T


def test_unseen_load_on_the_face_a_tilted_box_leans_away_from_is_an_option():
    # Two cartons of a toppled pile, both turned 15 degrees about the depth axis (y),
    # so that their tops lean towards +x: the one on the -x side leans on the other.
    tilt = np.radians(15.0)
    q = (0.0, np.sin(tilt / 2), 0.0, np.cos(tilt / 2))
    low = Box(CARTON, (0.0, 2.0, 0.35), orientation=q)
    uphill = Box(
        CARTON, tuple(np.asarray(low.position) - 0.405 * low.rotation[:, 0]), orientation=q
    )
    # the uphill carton undetected: its front face is unexplained, beside the lower one
    assert unseen_load([low], _front_face(uphill)).tolist() == [0.0]  # off by default
    assert unseen_load([low], _front_face(uphill), uphill=0.1).tolist() == [1.0]
    # the other way round the undetected carton lies on the side the box leans towards
    assert unseen_load([uphill], _front_face(low), uphill=0.1).tolist() == [0.0]
    # upright, or tilted less than LEAN_TILT, a neighbour is not counted
    flat = Box(CARTON, (0.0, 2.0, 0.2))
    beside = Box(CARTON, (-0.405, 2.0, 0.2))
    assert unseen_load([flat], _front_face(beside), uphill=0.1).tolist() == [0.0]
    small = np.radians(3.0)
    q3 = (0.0, np.sin(small / 2), 0.0, np.cos(small / 2))
    a3 = Box(CARTON, (0.0, 2.0, 0.25), orientation=q3)
    b3 = Box(CARTON, tuple(np.asarray(a3.position) - 0.405 * a3.rotation[:, 0]), orientation=q3)
    assert unseen_load([a3], _front_face(b3), uphill=0.1).tolist() == [0.0]
    with pytest.raises(InvalidInputError, match="uphill"):
        unseen_load([low], _front_face(uphill), uphill=-1.0)


def test_the_recommended_maker_takes_the_free_box_not_the_loaded_one():
    boxes = [
        Box(CARTON, (-0.3, 2.5, 0.2), mass=5.0),
        Box(CARTON, (-0.3, 2.5, 0.6), mass=5.0),
        Box(CARTON, (0.5, 2.5, 0.2), mass=5.0),
    ]
    scene = simulate_configuration(boxes)
    detected = [scene.boxes[0], scene.boxes[2]]
    P = np.array([[0.0, 0.05], [0.1, 0.0]])  # the classifier sees nothing between them
    choice = RecommendedDecisionMaker().choose_from_probabilities(P, detected, points=scene.points)
    assert choice.index == 1  # the lone box: the tower's bottom carries an unseen box
    assert choice.expected_costs[0] >= 1.0
    # the paper's payoff cannot tell them apart and takes the lowest index
    assert PayoffDecisionMaker().choose_from_probabilities(P).index == 0
    # switched off, the unseen load no longer counts
    off = RecommendedDecisionMaker(use_unseen_load=False, tie_tolerance=0.0)
    assert off.choose_from_probabilities(P, detected, points=scene.points).index == 0


def test_with_every_ingredient_off_it_is_the_payoff_decision():
    rng = np.random.default_rng(3)
    boxes = [Box(CARTON, (0.5 * k, 2.0, 0.2)) for k in range(5)]
    plain = RecommendedDecisionMaker(rule_out_above=False, use_unseen_load=False, tie_tolerance=0)
    for _ in range(20):
        P = rng.uniform(0, 1, (5, 5))
        np.fill_diagonal(P, 0)
        ref = PayoffDecisionMaker().choose_from_probabilities(P)
        got = plain.choose_from_probabilities(P, boxes)
        assert got.index == ref.index
        np.testing.assert_allclose(got.expected_costs, ref.expected_costs, atol=1e-12)


def test_the_unseen_load_propagates_to_the_carrier_of_the_carrier():
    # box 0 surely carries box 1 (detected), and box 1 carries one unseen box
    boxes = [Box(CARTON, (0.0, 2.0, 0.2)), Box(CARTON, (0.0, 2.0, 0.6)), Box(CARTON, (1, 2, 0.2))]
    patch = np.column_stack([np.zeros(30), np.full(30, 1.85), np.linspace(0.9, 1.1, 30)])
    P = np.array([[0, 0.999, 0.0], [0.0, 0, 0.0], [0.0, 0.0, 0]])
    c = RecommendedDecisionMaker().choose_from_probabilities(P, boxes, points=patch)
    # C_0 = 0 + P(0->1) (1 + 1), C_1 = 1, C_2 = 0
    np.testing.assert_allclose(c.expected_costs, [2 * 0.999 / (0.999 + 0.001), 1.0, 0.0], atol=1e-3)
    assert c.index == 2


def test_out_of_training_sizes_and_tilts_still_prefer_a_box_with_nothing_on_top():
    """A pile unlike the training data: flat wide cartons, a tilted one, a small cube on top."""
    tilt = np.deg2rad(12) / 2
    boxes = [
        Box((0.9, 0.7, 0.25), (-0.35, 2.6, 0.125), mass=8.0),
        Box((0.9, 0.7, 0.25), (0.6, 2.6, 0.125), mass=8.0),
        Box((0.8, 0.6, 0.2), (0.1, 2.6, 0.36), mass=4.0),  # bridges the two
        Box((0.25, 0.25, 0.25), (0.1, 2.6, 0.6), mass=1.0),  # small cube on the bridge
        Box((0.35, 0.5, 0.5), (-0.99, 2.6, 0.3), (np.sin(tilt), 0, 0, np.cos(tilt)), mass=3.0),
    ]
    scene = simulate_configuration(boxes)
    truth = scene.support
    free = {k for k in range(scene.n) if not truth[k].any()}
    assert free and len(free) < scene.n
    for seed in range(2):
        choice = recommended().choose(scene.boxes, scene.points, random_state=seed)
        assert choice.index in free
    # with only the two bottom boxes and the bridge detected, the bridge carries the
    # unseen cube: the bridge is not taken
    detected = [scene.boxes[k] for k in (0, 1, 2)]
    choice = recommended().choose(detected, scene.points, random_state=0)
    assert choice.expected_costs[2] >= 1.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"tie_tolerance": -1}, "tie_tolerance must be a finite number >= 0; got -1"),
        ({"rule_out_above": "yes"}, "rule_out_above must be True or False"),
        ({"method": "fast"}, "method must be one of"),
    ],
)
def test_bad_options_are_refused(kwargs, message):
    with pytest.raises(InvalidInputError, match=message):
        RecommendedDecisionMaker(**kwargs)


def test_bad_calls_are_refused():
    dm = RecommendedDecisionMaker()
    with pytest.raises(InvalidInputError, match="pass boxes= with P"):
        dm.choose_from_probabilities([[0, 0.5], [0.5, 0]])
    with pytest.raises(InvalidInputError, match="P describes 2 objects but 1 boxes"):
        dm.choose_from_probabilities([[0, 0.5], [0.5, 0]], [Box(CARTON, (0, 2, 0.2))])
    with pytest.raises(InvalidInputError, match="box_height must be > 0"):
        unseen_load([Box(CARTON, (0, 2, 0.2))], np.zeros((1, 3)), box_height=0)


def test_unload_command_runs_the_recommended_policy(tmp_path, capsys):
    from prsr import cli

    argv = ["unload", "--containers", "1", "--policy", "recommended,height", "--max-steps", "3"]
    argv += ["--min-boxes", "8", "--max-boxes", "8", "--quiet", "--out", str(tmp_path)]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert "| recommended |" in out and "| height |" in out
    results = json.loads((tmp_path / "unload_results.json").read_text())["results"]
    rec = [r for r in results if r["policy"] == "recommended"]
    assert len(rec) == 1 and len(rec[0]["steps"]) == 3
    # every step chose a detected box and says how it inferred
    for step in rec[0]["steps"]:
        assert step["chosen"] in step["detected"]
        assert step["info"]["method"] in ("exact", "mcmc")


def test_unload_command_refuses_a_bad_policy_name(capsys):
    from prsr import cli

    assert cli.main(["unload", "--quiet", "--policy", "recomended"]) == 2
    err = capsys.readouterr().err
    assert "--policy must be one of" in err and "recommended" in err and "'recomended'" in err
    assert "Traceback" not in err


def test_decide_command_defaults_to_recommended_and_keeps_payoff(tmp_path, capsys):
    """A tower of two boxes and a lone box; only the tower's bottom and the lone box are
    in the scene file: the cloud shows the undetected top box."""
    from prsr import cli
    from prsr.io import json_schema

    properties = set(json_schema("decision")["properties"])

    boxes = [
        Box(CARTON, (-0.3, 2.5, 0.2), mass=5.0),
        Box(CARTON, (-0.3, 2.5, 0.6), mass=5.0),
        Box(CARTON, (0.5, 2.5, 0.2), mass=5.0),
    ]
    scene = simulate_configuration(boxes)
    low, _, lone = scene.boxes
    doc = {
        "schema": "prsr.scene/1",
        "boxes": [
            {"id": "low", "size": list(low.size), "position": list(low.position),
             "orientation": list(low.orientation)},
            {"id": "lone", "size": list(lone.size), "position": list(lone.position),
             "orientation": list(lone.orientation)},
        ],
    }  # fmt: skip
    (tmp_path / "s.json").write_text(json.dumps(doc))
    np.save(tmp_path / "c.npy", scene.points)
    np.save(tmp_path / "P.npy", np.array([[0.0, 0.05], [0.1, 0.0]]))
    base = ["decide", str(tmp_path / "s.json"), "--quiet"]
    assert cli.main([*base, "--points", str(tmp_path / "c.npy")]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) <= properties
    assert report["policy"] == "recommended"
    assert report["unseen_load"]["low"] >= 1.0 and report["unseen_load"]["lone"] == 0.0
    assert report["chosen"] == "lone"
    assert report["expected_costs"]["low"] >= 1.0
    # the removal check rebuilt the two boxes of the file: removing either moves nothing
    assert report["physics_movers"] == {"lone": 0.0, "low": 0.0}
    argv = [*base, "--points", str(tmp_path / "c.npy"), "--policy", "recommended-nophysics"]
    assert cli.main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["policy"] == "recommended-nophysics" and "physics_movers" not in report
    assert report["chosen"] == "lone"
    # --policy payoff is the paper's Eq. 13 on the given P: box 'low' (0.05 < 0.1)
    assert cli.main([*base, "--probabilities", str(tmp_path / "P.npy"), "--policy", "payoff"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) <= properties
    assert report["policy"] == "payoff" and report["chosen"] == "low"
    with pytest.raises(SystemExit) as exit_:
        cli.main([*base, "--policy", "best"])
    assert exit_.value.code == 2
    assert "--policy: invalid choice: 'best'" in capsys.readouterr().err


# --- the physics ingredient: a removal check among the best candidates -------------------


class _Check:
    """A removal check with known answers, recording what it was asked."""

    def __init__(self, movers):
        self.movers, self.calls = dict(movers), []

    def __call__(self, boxes, candidates, *, random_state=None):
        self.calls.append([int(c) for c in candidates])
        return [self.movers.get(int(c), 0) for c in candidates]


def _row(n):
    return [Box(CARTON, (-0.9 + 0.45 * k, 2.0, 0.2)) for k in range(n)]


def test_the_check_tests_the_lowest_costs_and_the_choice_adds_its_movers():
    boxes = _row(4)
    # expected costs 0.3, 0.1, 0.9, 0.2 (each box supports the next with that probability)
    P = np.zeros((4, 4))
    P[0, 1], P[1, 2], P[2, 3], P[3, 0] = 0.3, 0.1, 0.9, 0.2
    costs = RecommendedDecisionMaker().choose_from_probabilities(P, boxes).expected_costs
    order = np.argsort(costs)
    check = _Check({int(order[0]): 2, int(order[1]): 1})
    dm = RecommendedDecisionMaker(removal_check=check, physics_candidates=3, tie_tolerance=0)
    d = dm.decide(P, boxes)
    assert check.calls == [order[:3].tolist()]
    # C + movers over the three tested boxes; the untested one is never chosen
    score = {int(k): costs[k] + check.movers.get(int(k), 0) for k in order[:3]}
    assert d.action == min(score, key=score.get) == int(order[2])
    np.testing.assert_array_equal(np.isnan(d.physics_movers), [k == order[3] for k in range(4)])
    np.testing.assert_allclose(d.expected_costs, costs)  # C itself is reported unchanged
    # weight 0 makes the check a filter only: the best of the tested boxes by C
    d0 = RecommendedDecisionMaker(removal_check=check, physics_weight=0.0, tie_tolerance=0)
    assert d0.decide(P, boxes).action == int(order[0])


def test_the_simulators_check_on_a_tower_takes_the_top_box_a_fooled_model_would_not():
    """P says the top box holds the bottom one up; the rebuilt scene says otherwise."""
    tower = [Box(CARTON, (0.0, 2.0, 0.2)), Box(CARTON, (0.0, 2.0, 0.6))]
    P = [[0.0, 0.0], [0.9, 0.0]]
    plain = RecommendedDecisionMaker(rule_out_above=False)
    assert plain.choose_from_probabilities(P, tower).index == 0
    full = recommended(rule_out_above=False)
    d = full.decide(P, tower, random_state=0)
    assert d.action == 1
    np.testing.assert_array_equal(d.physics_movers, [1.0, 0.0])


def test_recommended_wires_the_simulators_check_and_keeps_the_maker_without_it():
    from prsr.sim import Container
    from prsr.sim.detected import DetectedRemovalCheck

    assert isinstance(recommended().removal_check, DetectedRemovalCheck)
    assert recommended(physics=False).removal_check is None
    narrow = Container(width=1.5)
    assert recommended(container=narrow).removal_check.container == narrow
    mine = _Check({})
    assert recommended(removal_check=mine).removal_check is mine
    with pytest.raises(InvalidInputError, match="physics must be True or False; got 'yes'"):
        recommended(physics="yes")
    with pytest.raises(InvalidInputError, match="container applies to the simulator's"):
        recommended(physics=False, container=narrow)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"removal_check": "sim"}, "removal_check must be a callable"),
        ({"physics_candidates": 0}, "physics_candidates must be an integer >= 1; got 0"),
        ({"physics_candidates": 2.5}, "physics_candidates must be a non-negative integer"),
        ({"physics_weight": -1}, "physics_weight must be a finite number >= 0; got -1"),
    ],
)
def test_bad_physics_options_are_refused(kwargs, message):
    with pytest.raises(InvalidInputError, match=message):
        RecommendedDecisionMaker(**kwargs)


def test_a_check_returning_the_wrong_shape_is_refused():
    dm = RecommendedDecisionMaker(removal_check=lambda boxes, c, random_state=None: [0])
    with pytest.raises(InvalidInputError, match=r"one number per candidate \(3\); got shape"):
        dm.decide(np.zeros((3, 3)), _row(3))


def test_the_physics_policy_is_reproducible_and_its_check_is_timed_apart():
    from prsr.sim import derive_seed, generate_scene
    from prsr.unload import DetectionModel, unload

    scene = generate_scene(derive_seed(3, 0, 0), min_boxes=8, max_boxes=8)
    runs = [
        unload(scene, "recommended", DetectionModel(rate=0.5), random_state=5, max_steps=3)
        for _ in range(2)
    ]
    assert [s.chosen for s in runs[0].steps] == [s.chosen for s in runs[1].steps]
    for step in runs[0].steps:
        assert step.times["decision"] > 0 and step.times["inference"] > 0
        assert 1 <= step.info["physics_tested"] == len(step.info["physics_movers"]) <= 5
    nophysics = unload(scene, "recommended-nophysics", "perfect", random_state=5, max_steps=2)
    assert all(s.times["decision"] == 0 for s in nophysics.steps)
    assert all("physics_movers" not in s.info for s in nophysics.steps)
    # under a noisy detector the check draws poses under the detector's noise
    noisy = unload(scene, "recommended", "incomplete+noisy", random_state=5, max_steps=2)
    again = unload(scene, "recommended", "incomplete+noisy", random_state=5, max_steps=2)
    assert [s.chosen for s in noisy.steps] == [s.chosen for s in again.steps]
    assert [s.info["physics_movers"] for s in noisy.steps] == [
        s.info["physics_movers"] for s in again.steps
    ]


def test_unload_and_decide_commands_take_the_policy_without_physics(tmp_path, capsys):
    from prsr import cli

    argv = ["unload", "--containers", "1", "--policy", "recommended-nophysics", "--quiet"]
    argv += ["--min-boxes", "6", "--max-boxes", "6", "--max-steps", "2", "--out", str(tmp_path)]
    assert cli.main(argv) == 0
    assert "| recommended-nophysics |" in capsys.readouterr().out
    assert cli.main(["unload", "--quiet", "--policy", "recommended-physics"]) == 2
    assert "'recommended-physics'" in capsys.readouterr().err


def test_the_phantom_maker_sees_the_undetected_load_and_is_reproducible():
    from prsr.sim import scan

    low, hidden, beside = (
        Box(CARTON, (0.0, 2.0, 0.2)),
        Box(CARTON, (0.0, 2.0, 0.6)),
        Box(CARTON, (0.6, 2.0, 0.2)),
    )
    points, _ = scan([low, hidden, beside], random_state=2)
    P = np.zeros((2, 2))
    # no unseen load term: the phantom is the only thing that tells the boxes apart, and
    # the tie would go to box 0 (same height, lowest index)
    opts = {"use_unseen_load": False, "tie_tolerance": 0.0}
    plain = recommended(**opts).decide(P, [low, beside], points=points, random_state=0)
    assert plain.action == 0 and plain.physics_movers.tolist() == [0.0, 0.0]
    dm = recommended(phantoms=True, **opts)
    runs = [dm.decide(P, [low, beside], points=points, random_state=0) for _ in range(2)]
    assert runs[0].action == 1 and runs[0].physics_movers[0] >= 1.0
    np.testing.assert_array_equal(runs[0].physics_movers, runs[1].physics_movers)
    half = recommended(phantoms=True, phantom_weight=0.5, **opts)
    d = half.decide(P, [low, beside], points=points, random_state=0)
    np.testing.assert_allclose(d.physics_movers, 0.5 * runs[0].physics_movers)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"phantoms": "yes", "removal_check": _Check({})}, "phantoms must be True or False"),
        ({"phantoms": True}, "phantoms=True puts estimated undetected boxes"),
        ({"phantom_options": {"voxel": -1}}, "phantom option voxel must be a finite number > 0"),
        ({"phantom_options": {"size": 1}}, r"unknown phantom option\(s\) \['size'\]"),
        ({"phantom_options": [1]}, "phantom_options must be a dict"),
        ({"phantom_weight": -0.5}, "phantom_weight must be a finite number >= 0; got -0.5"),
    ],
)
def test_bad_phantom_options_are_refused(kwargs, message):
    with pytest.raises(InvalidInputError, match=message):
        RecommendedDecisionMaker(**kwargs)


def test_height_candidates_add_the_highest_boxes_to_the_tested_ones():
    boxes = [*_row(3), Box(CARTON, (0.0, 2.0, 0.6))]  # box 3, the highest, on box 1
    P = np.zeros((4, 4))
    P[3, 0] = 0.9  # a fooled model: box 3 looks costly, not among the 2 lowest costs
    check = _Check({})
    opts = {"physics_candidates": 2, "tie_tolerance": 0, "rule_out_above": False}
    RecommendedDecisionMaker(removal_check=check, **opts).decide(P, boxes)
    assert check.calls[-1] == [0, 1]
    RecommendedDecisionMaker(removal_check=check, height_candidates=1, **opts).decide(P, boxes)
    assert check.calls[-1] == [0, 1, 3]
    with pytest.raises(InvalidInputError, match="height_candidates must be a non-negative int"):
        RecommendedDecisionMaker(height_candidates=-1)


def _pyramid():
    """Boxes 0, 1, 2 on the floor, box 3 on box 1 and box 4 on box 3 (the highest)."""
    return [*_row(3), Box(CARTON, (-0.45, 2.0, 0.6)), Box(CARTON, (-0.45, 2.0, 1.0))]


def test_highest_still_takes_the_highest_candidate_the_check_sees_move_nothing():
    boxes = _pyramid()
    P = np.zeros((5, 5))
    P[4, 2] = 0.9  # a fooled model: the top box 4 looks costly (C = 0.9)
    opts = {"tie_tolerance": 0, "rule_out_above": False}

    def maker(movers, **kw):
        return RecommendedDecisionMaker(removal_check=_Check(movers), **opts, **kw)

    movers = {0: 1, 1: 2, 3: 1}  # boxes 2 and 4 move nothing
    # today's score, the least C + m: box 2 (0 + 0) before box 4 (0.9 + 0)
    assert maker(movers).decide(P, boxes).action == 2
    d = maker(movers, physics_rule="highest-still").decide(P, boxes)
    assert d.action == 4  # the highest of those that move nothing
    np.testing.assert_allclose(d.physics_movers, [1, 2, 0, 1, 0])  # reported as the check said
    np.testing.assert_allclose(d.expected_costs[4], 0.9)
    # half a phantom moves: not still at threshold 0, still at 0.5
    half = {**movers, 4: 0.5}
    assert maker(half, physics_rule="highest-still").decide(P, boxes).action == 2
    loose = maker(half, physics_rule="highest-still", still_threshold=0.5)
    assert loose.decide(P, boxes).action == 4
    # equally high still boxes: the lowest index, as the oracle's stable order
    assert maker({1: 2, 3: 1, 4: 1}, physics_rule="highest-still").decide(P, boxes).action == 0
    # nothing still: today's score decides (C + m: 1, 2, 1, 1, 1.9 -> box 0)
    busy = {0: 1, 1: 2, 2: 1, 3: 1, 4: 1}
    assert maker(busy, physics_rule="highest-still").decide(P, boxes).action == 0
    assert maker(busy).decide(P, boxes).action == 0
    # only the tested candidates count: with two, boxes 3 and 0 (the least C, the highest
    # first); neither still, so the score decides, and the still box 4 is never chosen
    few = maker(movers, physics_rule="highest-still", physics_candidates=2)
    assert few.decide(P, boxes).action == 0


def test_highest_still_with_the_simulators_check_takes_the_top_of_a_tower():
    """A tower of three and a lone box; the model is fooled about the top box."""
    boxes = [Box(CARTON, (0.0, 2.0, 0.2 + 0.4 * k)) for k in range(3)]
    boxes.append(Box(CARTON, (0.8, 2.0, 0.2)))
    P = np.zeros((4, 4))
    P[2, 3] = 0.9
    opts = {"rule_out_above": False, "tie_tolerance": 0}
    assert recommended(**opts).decide(P, boxes, random_state=0).action == 3
    d = recommended(physics_rule="highest-still", **opts).decide(P, boxes, random_state=0)
    assert d.action == 2
    np.testing.assert_array_equal(d.physics_movers, [2.0, 1.0, 0.0, 0.0])


class _Risk:
    def predict(self, X):
        return np.zeros(len(X))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"physics_rule": "highest"}, "physics_rule must be one of"),
        ({"physics_rule": None}, "physics_rule must be one of"),
        ({"physics_rule": "highest-still"}, "it needs a removal_check and no risk_model"),
        (
            {
                "physics_rule": "highest-still",
                "removal_check": _Check({}),
                "risk_model": _Risk(),
            },
            "it needs a removal_check and no risk_model",
        ),
        (
            {"physics_rule": "highest-still", "removal_check": _Check({}), "still_threshold": -1},
            "still_threshold must be a finite number >= 0; got -1",
        ),
    ],
)
def test_bad_physics_rules_are_refused(kwargs, message):
    with pytest.raises(InvalidInputError, match=message):
        RecommendedDecisionMaker(**kwargs)


def test_a_check_with_start_is_begun_before_the_sampler_and_decides_the_same(monkeypatch):
    """``removal_check.start(boxes)`` comes before the posterior (so the simulator's
    control run can go on meanwhile), its callable after it; the decision is the one a
    plain callable check gives."""
    import prsr.decision.recommended as module
    from prsr.sim.detected import DetectedRemovalCheck

    rng = np.random.default_rng(3)
    boxes = [Box(CARTON, (x, 2.0, z)) for x in (-0.9, -0.45, 0.0, 0.45) for z in (0.2, 0.6)]
    P = rng.uniform(0.0, 0.3, (8, 8))
    events = []
    sampler = module.sample_posterior

    def sampled(*args, **kwargs):
        events.append("sample")
        return sampler(*args, **kwargs)

    monkeypatch.setattr(module, "sample_posterior", sampled)
    real = DetectedRemovalCheck(workers=2)

    class Started:
        def __call__(self, boxes, candidates, *, random_state=None):
            raise AssertionError("a check with start is not called directly")

        def start(self, boxes):
            events.append("start")
            check = real.start(boxes)
            return lambda tested, random_state=None: events.append("check") or check(tested)

    opts = {"method": "mcmc", "num_samples": 200}
    ahead = RecommendedDecisionMaker(removal_check=Started(), **opts).decide(
        P, boxes, random_state=1
    )
    assert events == ["start", "sample", "check"]
    plain = RecommendedDecisionMaker(
        removal_check=lambda b, c, random_state=None: real(b, c), **opts
    ).decide(P, boxes, random_state=1)
    assert np.nanmax(plain.physics_movers) >= 1  # bottom boxes carry the top ones
    np.testing.assert_array_equal(ahead.physics_movers, plain.physics_movers)
    assert ahead.action == plain.action
