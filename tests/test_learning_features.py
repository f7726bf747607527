import math

import numpy as np
import pytest

from prsr import Box
from prsr.exceptions import InvalidInputError
from prsr.features import (
    FEATURE_NAMES,
    NUM_FEATURES,
    dbaf,
    ordered_pairs,
    pair_features,
)
from prsr.geometry import yaw_quaternion


def _reference_features(boxes, points, d, sigma, normaliser):
    """Eq. 2-7 evaluated literally, one pair and one point at a time."""
    if normaliser == "density":
        z = 1.0 / math.sqrt((2 * math.pi * sigma * sigma) ** 3)
    else:
        z = 1.0 / math.sqrt((2 * math.pi * sigma) ** 3)

    def f(cp):
        if len(points) == 0:
            return 0.0
        total = 0.0
        for p in points:
            sq = sum((cp[a] - p[a]) ** 2 for a in range(3))
            total += z * math.exp(-sq / (2 * sigma * sigma))
        return total / len(points)

    def f_dbaf(box):
        c = box.position
        out = []
        for a in range(3):
            for s in (+1, -1):
                cp = list(c)
                cp[a] += s * d
                out.append(f(cp))
        return out

    def bb(box):
        corners = box.corners
        return [min(corners[:, a]) for a in range(3)] + [max(corners[:, a]) for a in range(3)]

    n = len(boxes)
    F = np.zeros((n, n, 19))
    for i, x in enumerate(boxes):
        for j, y in enumerate(boxes):
            dcc = math.dist(x.position, y.position)
            bbx, bby = bb(x), bb(y)
            F[i, j] = [dcc, *(u - v for u, v in zip(bbx, bby)), *f_dbaf(x), *f_dbaf(y)]
    return F


@pytest.fixture
def scene(rng):
    boxes = [
        Box(size=(0.6, 0.4, 0.4), position=(0.0, 1.0, 0.2)),
        Box(size=(0.6, 0.4, 0.4), position=(0.0, 1.0, 0.6)),
        Box(size=(0.4, 0.3, 0.3), position=(0.7, 1.2, 0.15), orientation=yaw_quaternion(0.4)),
        Box(size=(0.4, 0.3, 0.3), position=(-0.6, 2.0, 0.15), orientation=yaw_quaternion(1.3)),
    ]
    points = rng.uniform([-1.2, 0.5, 0.0], [1.2, 2.5, 1.0], size=(150, 3))
    return boxes, points


@pytest.mark.parametrize("normaliser", ["density", "paper"])
@pytest.mark.parametrize(("d", "sigma"), [(1.0, 0.5), (0.5, 0.1), (1.5, 1.0)])
def test_features_match_loop_reference(scene, d, sigma, normaliser):
    boxes, points = scene
    F = pair_features(boxes, points, d=d, sigma=sigma, normaliser=normaliser)
    ref = _reference_features(boxes, points, d, sigma, normaliser)
    assert F.shape == (4, 4, NUM_FEATURES) == ref.shape
    np.testing.assert_allclose(F, ref, rtol=1e-10, atol=1e-300)
    # the DBAF columns are not trivially zero here: the test can fail
    assert (F[..., 7:] > 1e-6).any()


def test_direct_path_matches_loop_reference(scene):
    """Tiny sigma and d far from the cloud force the overflow-safe direct path."""
    boxes, points = scene
    d, sigma = 1.0, 0.03  # d R / sigma^2 > 600: the separable path is skipped
    F = pair_features(boxes, points, d=d, sigma=sigma)
    ref = _reference_features(boxes, points, d, sigma, "density")
    np.testing.assert_allclose(F, ref, rtol=1e-9, atol=1e-300)


def test_points_far_from_the_origin(scene):
    """The result does not depend on where the world origin is (centring inside dbaf)."""
    boxes, points = scene
    shift = np.array([300.0, -250.0, 40.0])
    moved = [b.moved(position=np.asarray(b.position) + shift) for b in boxes]
    np.testing.assert_allclose(
        pair_features(moved, points + shift), pair_features(boxes, points), rtol=1e-9, atol=1e-12
    )


def test_invariants(scene):
    boxes, points = scene
    F = pair_features(boxes, points)
    np.testing.assert_array_equal(F[:, :, 0], F[:, :, 0].T)  # dcc symmetric
    np.testing.assert_array_equal(F[:, :, 1:7], -F.transpose(1, 0, 2)[:, :, 1:7])  # F_BB antisym
    # Eq. 7: F[Y, X] swaps the two DBAF blocks of F[X, Y]
    np.testing.assert_array_equal(F[:, :, 7:13], F.transpose(1, 0, 2)[:, :, 13:19])
    assert np.all(np.diag(F[:, :, 0]) == 0)


def test_rotated_box_uses_its_axis_aligned_bounding_box():
    quarter = yaw_quaternion(math.pi / 2)
    a = Box(size=(0.6, 0.4, 0.4), position=(0, 0, 0.2), orientation=quarter)
    b = Box(size=(0.6, 0.4, 0.4), position=(0, 0, 0.6))
    F = pair_features([a, b], np.zeros((0, 3)))
    # a is turned by 90 degrees: its x extent is 0.4, b's 0.6
    np.testing.assert_allclose(F[0, 1, 1:7], [0.1, -0.1, -0.4, -0.1, 0.1, -0.4], atol=1e-12)


def test_paper_normaliser_only_rescales(scene):
    boxes, points = scene
    sigma = 0.5
    a = pair_features(boxes, points, sigma=sigma, normaliser="density")
    b = pair_features(boxes, points, sigma=sigma, normaliser="paper")
    np.testing.assert_array_equal(a[..., :7], b[..., :7])
    np.testing.assert_allclose(b[..., 7:], a[..., 7:] * sigma**1.5, rtol=1e-12)


def test_empty_cloud_gives_zero_dbaf(scene):
    boxes, _ = scene
    for empty in ([], np.zeros((0, 3))):
        F = pair_features(boxes, empty)
        assert np.all(F[..., 7:] == 0)
        assert (F[..., 0] > 0).sum() == 12


def test_no_boxes_and_one_box(scene):
    _, points = scene
    assert pair_features([], points).shape == (0, 0, 19)
    one = pair_features([Box(size=(1, 1, 1), position=(0, 1, 0.5))], points)
    assert one.shape == (1, 1, 19)
    assert np.all(one[0, 0, :7] == 0)


def test_feature_names_and_pairs():
    assert len(FEATURE_NAMES) == NUM_FEATURES == 19
    assert len(set(FEATURE_NAMES)) == 19
    rows, cols = ordered_pairs(5)
    assert len(rows) == 20
    assert not np.any(rows == cols)
    assert len(set(zip(rows.tolist(), cols.tolist()))) == 20


def test_dbaf_chunking_gives_the_same_result(monkeypatch, scene):
    import prsr.features as features

    boxes, points = scene
    full = pair_features(boxes, points)
    full_direct = pair_features(boxes, points, sigma=0.03)
    monkeypatch.setattr(features, "_CHUNK_ELEMENTS", 37)
    np.testing.assert_allclose(pair_features(boxes, points), full, rtol=1e-12)
    np.testing.assert_allclose(pair_features(boxes, points, sigma=0.03), full_direct, rtol=1e-12)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_points_are_refused(scene, bad):
    boxes, points = scene
    points = points.copy()
    points[17, 1] = bad
    points[40, 0] = bad
    with pytest.raises(InvalidInputError, match=r"points\[17\]"):
        pair_features(boxes, points)


@pytest.mark.parametrize(
    "points", [np.zeros((5, 2)), np.zeros(6), np.zeros((2, 3, 1)), [["a", "b", "c"]]]
)
def test_wrong_points_shape_is_refused(scene, points):
    boxes, _ = scene
    with pytest.raises(InvalidInputError, match="points"):
        pair_features(boxes, points)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"d": 0.0}, "d"),
        ({"d": -1.0}, "d"),
        ({"sigma": 0.0}, "sigma"),
        ({"sigma": float("nan")}, "sigma"),
        ({"sigma": True}, "sigma"),
        ({"normaliser": "gauss"}, "normaliser"),
    ],
)
def test_bad_parameters_are_refused(scene, kwargs, name):
    boxes, points = scene
    with pytest.raises(InvalidInputError, match=name):
        pair_features(boxes, points, **kwargs)


def test_bad_boxes_are_refused(scene):
    boxes, points = scene
    with pytest.raises(InvalidInputError, match=r"boxes\[1\]"):
        pair_features([boxes[0], (0.0, 1.0, 0.2)], points)
    with pytest.raises(InvalidInputError, match="size"):
        pair_features([Box(size=(0.6, 0.0, 0.4), position=(0, 1, 0.2))], points)


def test_dbaf_single_point_by_hand():
    # one point 0.5 m above the centroid, sigma = 0.5, d = 1: the +z interest point is
    # 0.5 m away from it, the -z one 1.5 m, the four others sqrt(1.25) m.
    f = dbaf([[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.5]], d=1.0, sigma=0.5)[0]
    z = (2 * math.pi * 0.25) ** -1.5
    expected = z * np.exp(-np.array([1.25, 1.25, 1.25, 1.25, 0.25, 2.25]) / 0.5)
    np.testing.assert_allclose(f, expected, rtol=1e-12)
