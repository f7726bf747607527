"""Tests of prsr.sim: scenes, settling, removal tests, the sensor and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from prsr import Box
from prsr.exceptions import InvalidInputError, SceneError, SimulationError
from prsr.sim import (
    Container,
    GroundTruthOptions,
    LayoutOptions,
    PhysicsOptions,
    SensorOptions,
    SimulatedScene,
    generate_scene,
    kinect_axial_sigma,
    removal_test,
    remove_box,
    scan,
    settle,
    simulate_configuration,
    support_ground_truth,
)
from prsr.sim.sensor import MAX_RAYS_PER_BATCH

SMALL = {"min_boxes": 8, "max_boxes": 10, "resolution": (48, 36)}
CUBE = (0.4, 0.4, 0.4)


def _cube(x, y, z, size=CUBE, mass=5.0):
    return Box(size=size, position=(x, y, z), mass=mass)


def _box_surface_distance(points, box: Box) -> np.ndarray:
    """Unsigned distance of each point to the surface of a box (independent reference)."""
    local = (points - np.asarray(box.position)) @ box.rotation
    half = 0.5 * np.asarray(box.size)
    q = np.abs(local) - half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(q.max(axis=1), 0.0)
    return np.abs(outside + inside)


def _container_parts(c: Container) -> list[Box]:
    """The container's floor and walls as boxes, rebuilt from the documented frame."""
    w, h, length, t = c.width, c.height, c.length, c.wall_thickness
    d = length + t
    return [
        Box((w + 2 * t, d, t), (0.0, d / 2, -t / 2)),
        Box((t, d, h), (-w / 2 - t / 2, d / 2, h / 2)),
        Box((t, d, h), (w / 2 + t / 2, d / 2, h / 2)),
        Box((w + 2 * t, t, h), (0.0, length + t / 2, h / 2)),
    ]


def _surface_distances(points, point_box, boxes, container):
    d = np.full(len(points), np.inf)
    for k, b in enumerate(boxes):
        m = point_box == k
        d[m] = _box_surface_distance(points[m], b)
    m = point_box == -1
    if m.any():
        d[m] = np.min(
            [_box_surface_distance(points[m], b) for b in _container_parts(container)], axis=0
        )
    return d


# --- determinism -------------------------------------------------------------------


def _assert_same_scene(a: SimulatedScene, b: SimulatedScene):
    assert a.n == b.n
    for x, y in zip(a.boxes, b.boxes, strict=True):
        assert x.position == y.position and x.orientation == y.orientation
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.point_box, b.point_box)
    np.testing.assert_array_equal(a.support, b.support)
    np.testing.assert_array_equal(a.displacement, b.displacement)


def test_same_seed_same_scene_whatever_ran_before():
    first = generate_scene(3, **SMALL)
    generate_scene(4, **SMALL)  # another simulation in between must not matter
    simulate_configuration([_cube(0, 2, 0.2)], resolution=(8, 6))
    again = generate_scene(3, **SMALL)
    _assert_same_scene(first, again)
    other = generate_scene(5, **SMALL)
    assert other.n != first.n or not np.array_equal(other.points, first.points)


def test_scene_invariants():
    s = generate_scene(11, labeller="removal", **SMALL)
    assert 8 <= s.n <= 10
    assert s.points.shape == (len(s.point_box), 3) and s.points.dtype == np.float64
    assert s.support.shape == (s.n, s.n) and s.support.dtype == bool
    assert not s.support.diagonal().any()
    assert set(np.unique(s.point_box)) <= set(range(-1, s.n))
    np.testing.assert_array_equal(s.detectable, np.unique(s.point_box[s.point_box >= 0]))
    # settled boxes are inside the container and at rest (the control test passed)
    lo, hi = np.array(Container().bounds[:3]), np.array(Container().bounds[3:])
    for b in s.boxes:
        assert np.all(b.aabb[:3] > lo - 0.006) and np.all(b.aabb[3:] < hi + 0.006)
    assert s.diagnostics["control_max_displacement"] < 0.01
    # labels agree with the recorded displacements and thresholds
    gt = GroundTruthOptions()
    expect = (s.displacement > gt.position_threshold) | (s.rotation > gt.rotation_threshold)
    np.fill_diagonal(expect, False)
    np.testing.assert_array_equal(s.support, expect)
    assert s.params["layout"]["min_boxes"] == 8 and s.seed == 11


@pytest.mark.slow
def test_default_scene_follows_the_paper_protocol():
    s = generate_scene(0)
    assert 30 <= s.n <= 40
    assert len(s.detectable) >= 6  # enough for incomplete sets of 5 (a strict subset)
    assert s.support.any()
    assert s.diagnostics["control_max_displacement"] < GroundTruthOptions().position_threshold / 2


def test_npz_round_trip(tmp_path):
    s = generate_scene(2, min_boxes=4, max_boxes=5, resolution=(24, 18))
    path = s.to_npz(tmp_path / "scene.npz")
    back = SimulatedScene.from_npz(path)
    _assert_same_scene(s, back)
    assert back.params == s.params and back.seed == s.seed and back.kind == "random"
    assert back.options.layout.max_boxes == 5
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(InvalidInputError, match="cannot read scene file") as err:
        SimulatedScene.from_npz(tmp_path / "junk.npz")
    # numpy's reason for such a file is that it holds a pickle: not repeated to the user
    assert str(err.value).endswith("junk.npz: it is not an .npz archive")
    np.savez(tmp_path / "other.npz", a=np.zeros(2))
    with pytest.raises(InvalidInputError, match="not a prsr scene file"):
        SimulatedScene.from_npz(tmp_path / "other.npz")


# --- known configurations -------------------------------------------------------------


def test_tower_of_three():
    tower = [_cube(0, 3.0, 0.2), _cube(0, 3.0, 0.6), _cube(0, 3.0, 1.0)]
    s = simulate_configuration(tower, resolution=(32, 24))
    expected = np.array([[0, 1, 1], [0, 0, 1], [0, 0, 0]], dtype=bool)
    np.testing.assert_array_equal(s.support, expected)


def test_plank_bridging_two_bases():
    bases = [_cube(-0.5, 3.0, 0.2), _cube(0.5, 3.0, 0.2)]
    plank = Box(size=(1.4, 0.4, 0.1), position=(0.0, 3.0, 0.45), mass=3.0)
    s = simulate_configuration([*bases, plank], resolution=(32, 24))
    expected = np.zeros((3, 3), dtype=bool)
    expected[0, 2] = expected[1, 2] = True
    np.testing.assert_array_equal(s.support, expected)


def test_boxes_side_by_side_support_nothing():
    row = [_cube(x, 3.0, 0.2) for x in (-0.8, -0.2, 0.4)]
    s = simulate_configuration(row, resolution=(32, 24), labeller="removal")
    assert not s.support.any()
    assert s.displacement.max() < 0.005


def test_hidden_box_is_not_detectable():
    wall = Box(size=(1.0, 0.4, 1.0), position=(0.0, 2.5, 0.5), mass=10.0)
    small = Box(size=(0.3, 0.3, 0.3), position=(0.0, 3.5, 0.15), mass=2.0)
    s = simulate_configuration([wall, small], resolution=(80, 60))
    np.testing.assert_array_equal(s.detectable, [0])
    # the same small box in the open is seen: the test above could fail
    alone = simulate_configuration([small], resolution=(80, 60))
    np.testing.assert_array_equal(alone.detectable, [0])


# --- settling and removal -------------------------------------------------------------


def test_settle_drops_a_floating_box_onto_the_floor():
    r = settle([_cube(0.0, 2.0, 0.35)])
    assert abs(r.boxes[0].position[2] - 0.2) < 2e-3
    assert abs(r.displacement[0] - 0.15) < 3e-3
    assert 0 < r.simulated_time < PhysicsOptions().max_settle_time


def test_removal_test_and_remove_box():
    tower = [_cube(0, 3.0, 0.2), _cube(0, 3.0, 0.6), _cube(-0.8, 3.0, 0.2)]
    r = removal_test(tower, remove=0)
    np.testing.assert_array_equal(r.kept, [1, 2])
    np.testing.assert_array_equal(r.moved, [True, False])
    control = removal_test(tower)
    assert control.removed == () and not control.moved.any()
    after = remove_box(tower, 0)
    assert after.settled
    top = after.boxes[0]
    assert abs(top.position[2] - 0.2) < 5e-3  # the top box now rests on the floor
    assert after.displacement[0] > 0.3 and after.moved[0] and not after.moved[1]
    nothing = remove_box(tower, [1])
    assert not nothing.moved.any()


def test_support_ground_truth_two_boxes_on_one_base():
    # a wide base carrying two cubes side by side: the base supports both, no one else
    base = Box(size=(1.2, 0.4, 0.3), position=(0.0, 3.0, 0.15), mass=10.0)
    boxes = [base, _cube(-0.3, 3.0, 0.5), _cube(0.3, 3.0, 0.5)]
    gt = support_ground_truth(settle(boxes).boxes, labeller="removal")
    expected = np.zeros((3, 3), dtype=bool)
    expected[0, 1:] = True
    np.testing.assert_array_equal(gt.support, expected)
    assert np.all(np.diag(gt.displacement) == 0)
    assert gt.control_displacement.max() < 1e-3
    assert gt.displacement[0, 1] > 0.2  # the cubes fall to the floor


@pytest.mark.parametrize(
    ("remove", "match"),
    [
        (5, r"indices in \[0, 1\]"),
        (-1, r"indices in \[0, 1\]"),
        ("a", "box indices"),
        (1.5, "box indices"),
    ],
)
def test_bad_removal_indices(remove, match):
    pair = [_cube(-0.5, 3.0, 0.2), _cube(0.5, 3.0, 0.2)]
    with pytest.raises(InvalidInputError, match=match):
        removal_test(pair, remove=remove)
    with pytest.raises(InvalidInputError, match="at least one box index"):
        remove_box(pair, [])


def test_unsettled_configuration_fails_the_control_test():
    floating = [_cube(0.0, 2.0, 0.8)]
    with pytest.raises(SimulationError, match="control test failed"):
        simulate_configuration(floating, settle=False, resolution=(8, 6))


# --- sensor --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_box_scene():
    boxes = [
        Box(size=(0.6, 0.4, 0.4), position=(-0.4, 3.0, 0.2), mass=10.0),
        Box(
            size=(0.4, 0.3, 0.3),
            position=(0.3, 2.6, 0.15),
            orientation=(0, 0, 0.2588190451, 0.9659258263),
        ),
    ]
    return boxes


def test_noiseless_points_lie_on_surfaces(two_box_scene):
    c = Container()
    pts, ids = scan(two_box_scene, noise=False, resolution=(120, 90))
    assert (ids == 0).sum() > 50 and (ids == 1).sum() > 50 and (ids == -1).sum() > 1000
    d = _surface_distances(pts, ids, two_box_scene, c)
    assert d.max() < 1e-4


def test_noisy_points_follow_the_kinect_model(two_box_scene):
    c = Container()
    pts, ids = scan(two_box_scene, random_state=0, resolution=(160, 120))
    clean, clean_ids = scan(two_box_scene, noise=False, resolution=(160, 120))
    np.testing.assert_array_equal(ids, clean_ids)  # noise moves points, not hits
    d = _surface_distances(pts, ids, two_box_scene, c)
    depth = (clean - np.asarray(SensorOptions().camera_position)) @ np.array(
        [0, math.cos(math.radians(-5)), math.sin(math.radians(-5))]
    )
    sigma = kinect_axial_sigma(depth)
    # within 5 sigma (axial, plus lateral slack) of a surface
    assert np.all(d < 5 * sigma + 0.01)
    # on the back wall, seen nearly head-on, the residual along the ray is the axial noise
    back = (ids == -1) & (np.abs(clean[:, 1] - c.length) < 1e-6) & (clean[:, 2] > 0.2)
    ray = clean[back] - np.asarray(SensorOptions().camera_position)
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    along = np.sum((pts[back] - clean[back]) * ray, axis=1)
    z = depth[back]
    cos_axis = ray @ np.array([0, math.cos(math.radians(-5)), math.sin(math.radians(-5))])
    standardised = along * cos_axis / kinect_axial_sigma(z)
    assert back.sum() > 2000
    assert abs(standardised.std() - 1.0) < 0.1
    assert abs(standardised.mean()) < 0.1


def test_scan_casts_more_rays_than_one_batch():
    # camera inside, looking at the back wall: every ray hits something
    cols, rows = 200, 100
    assert cols * rows > MAX_RAYS_PER_BATCH
    pts, ids = scan(
        [],
        noise=False,
        resolution=(cols, rows),
        camera_position=(0.0, 1.0, 1.2),
        camera_pitch=0.0,
        fov=(40.0, 30.0),
    )
    assert len(pts) == cols * rows
    assert np.all(ids == -1)


def test_scan_noise_is_seeded(two_box_scene):
    a, _ = scan(two_box_scene, random_state=7, resolution=(32, 24))
    b, _ = scan(two_box_scene, random_state=7, resolution=(32, 24))
    c, _ = scan(two_box_scene, random_state=8, resolution=(32, 24))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


# --- bad input -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("boxes", "match"),
    [
        ([_cube(0, 2, 0.2), _cube(0.2, 2, 0.2)], r"boxes\[0\] and boxes\[1\] interpenetrate"),
        ([_cube(0, 2, 0.2), _cube(-1.1, 2, 0.2)], r"boxes\[1\] pokes .* left wall"),
        ([_cube(0, 3.9, 0.2)], r"boxes\[0\] pokes .* back wall"),
        ([_cube(0, 2, 0.15)], r"boxes\[0\] pokes .* floor"),
        ([_cube(0, 2, 0.2), _cube(0, -1.0, 0.2)], r"boxes\[1\] lies outside the container"),
        ([_cube(0, 2, 2.5)], r"boxes\[0\] lies outside the container"),
    ],
)
def test_bad_configurations_name_the_box(boxes, match):
    with pytest.raises(SceneError, match=match):
        simulate_configuration(boxes)


@pytest.mark.parametrize(
    ("item", "match"),
    [
        (
            {"size": (0.4, 0.0, 0.4), "position": (0, 2, 0.2)},
            r"boxes\[1\]: Box size must be positive",
        ),
        (
            {"size": (0.4, -0.1, 0.4), "position": (0, 2, 0.2)},
            r"boxes\[1\]: Box size must be positive",
        ),
        (
            {"size": CUBE, "position": (0, 2, 0.2), "orientation": (0, 0, 0, 2)},
            r"boxes\[1\]: Box orientation must be a unit quaternion",
        ),
        ({"size": CUBE, "pos": (0, 2, 0.2)}, r"boxes\[1\] has unknown key"),
        # float()'s ValueError and TypeError before
        ({"size": CUBE, "position": (0, 2, 0.2), "mass": "x"}, r"Box mass must be a positive"),
        ({"size": CUBE, "position": (0, 2, 0.2), "mass": None}, r"positive number; got None"),
        ({"size": CUBE, "position": (0, 2, 0.2), "mass": True}, r"positive number; got True"),
        ("a string", r"boxes\[1\] must be a prsr.Box"),
    ],
)
def test_bad_boxes_name_the_index(item, match):
    with pytest.raises(InvalidInputError, match=match):
        simulate_configuration([_cube(-0.8, 2, 0.2), item])


def test_empty_and_non_sequence_boxes():
    with pytest.raises(InvalidInputError, match="at least one box"):
        settle([])
    with pytest.raises(InvalidInputError, match=r"sequence of prsr\.Box"):
        settle(3)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: generate_scene(0, num_boxes=30), "num_boxes"),
        (lambda: simulate_configuration([_cube(0, 2, 0.2)], min_boxes=3), "min_boxes"),
        (lambda: scan([], duration=1.0), "duration"),
        (lambda: settle([_cube(0, 2, 0.2)], resolution=(3, 3)), "resolution"),
    ],
)
def test_unknown_option_is_named_with_the_valid_ones(call, name):
    with pytest.raises(InvalidInputError, match=f"unknown option '{name}'; valid options are"):
        call()


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: LayoutOptions(min_boxes=10, max_boxes=5), "max_boxes must be >= min_boxes"),
        (lambda: LayoutOptions(box_types=[((0.4, 0.4), 1.0)]), r"box_types\[0\] size"),
        (lambda: LayoutOptions(box_types=[]), "non-empty"),
        (lambda: GroundTruthOptions(duration=0), "duration must be > 0"),
        (lambda: PhysicsOptions(time_step=0.2), "time_step must be <= 0.05"),
        (lambda: PhysicsOptions(separate="yes"), "separate must be True or False"),
        (lambda: SensorOptions(resolution=(10,)), r"resolution must be \(columns, rows\)"),
        (lambda: SensorOptions(min_range=3, max_range=2), "max_range must exceed min_range"),
        (lambda: Container(width=-1), "width must be > 0"),
        (lambda: generate_scene(-1), "random_state must be a non-negative int"),
    ],
)
def test_invalid_option_values(factory, match):
    with pytest.raises(InvalidInputError, match=match):
        factory()


def test_more_boxes_than_fit_by_volume_are_refused_before_any_draw():
    from prsr.sim._options import make_options

    # 1 m^3 container, 0.125 m^3 cartons: at most 8 fit without gaps
    small = {"width": 1.0, "length": 1.0, "height": 1.0, "box_types": [((0.5, 0.5, 0.5), 1.0)]}
    assert make_options({**small, "min_boxes": 8, "max_boxes": 8}).layout.min_boxes == 8
    with pytest.raises(InvalidInputError, match=r"min_boxes=9 cartons cannot fit.*at most 8"):
        make_options({**small, "min_boxes": 9, "max_boxes": 9})
    with pytest.raises(InvalidInputError, match="at most 624"):  # 22.47 m^3 / 0.036 m^3
        generate_scene(0, min_boxes=1000, max_boxes=1000)
    # within the volume bound, but no random stack holds 8: the error says how many fit
    with pytest.raises(SimulationError, match=r"At most \d of the 8 cartons .* ask for fewer"):
        generate_scene(0, **small, min_boxes=8, max_boxes=8)


def test_a_container_no_carton_fits_is_refused_and_one_some_fit_is_stacked():
    from prsr.sim._options import make_options

    with pytest.raises(InvalidInputError, match=r"no carton type fits .*0\.3 x 4 x 2\.39 m"):
        make_options({"width": 0.3})
    # 0.45 m wide: the cartons fit across with their 0.3 or 0.4 m sides only; those drawn
    # the other way round are left out (they crashed the draw), the rest are stacked
    scene = generate_scene(0, width=0.45, min_boxes=10, max_boxes=30)
    assert len(scene.boxes) >= 10
    assert all(b.aabb[3] - b.aabb[0] < 0.45 for b in scene.boxes)


def test_option_objects_and_flat_keywords_combine():
    s = generate_scene(1, layout=LayoutOptions(min_boxes=3, max_boxes=3), resolution=(16, 12))
    assert s.n == 3 and s.params["sensor"]["resolution"] == [16, 12]


# --- registered poses that interpenetrate ---------------------------------------------


def test_separate_pushes_interpenetrating_boxes_apart():
    # registered from a scan: 3 cm overlap sideways, 1 cm into the floor
    boxes = [_cube(0.0, 3.0, 0.2), _cube(0.37, 3.0, 0.19)]
    with pytest.raises(SceneError, match=r"boxes\[1\] pokes 1.0 cm through the container's floor"):
        simulate_configuration(boxes, resolution=(8, 6))
    with pytest.raises(SceneError, match=r"boxes\[0\] and boxes\[1\] interpenetrate by 3.0 cm"):
        simulate_configuration([boxes[0], boxes[1].moved(position=(0.37, 3.0, 0.2))])
    s = simulate_configuration(boxes, separate=True, resolution=(8, 6))
    # each box takes half the 3 cm overlap; the lower one also comes up out of the floor
    half = 0.5 * (0.03 + 5e-4)
    np.testing.assert_allclose(s.separation, [half, np.hypot(half, 0.01)], atol=2e-3)
    a, b = s.boxes
    assert b.position[0] - a.position[0] >= 0.4 - 1e-3  # no longer overlapping
    assert not s.support.any()


def test_separate_refuses_overlaps_beyond_max_separation():
    boxes = [_cube(0.0, 3.0, 0.2), _cube(0.2, 3.0, 0.2)]  # half a box deep
    with pytest.raises(SceneError, match="more than max_separation"):
        simulate_configuration(boxes, separate=True)
