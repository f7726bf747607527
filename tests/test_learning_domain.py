"""Out-of-domain warnings: scenes unlike the default classifier's training data."""

from __future__ import annotations

import numpy as np
import pytest

from prsr import Box
from prsr._domain import (
    DENSITY_FACTOR,
    angular_spacing_ratio,
    box_tilts,
    domain_warnings,
    training_domain,
)
from prsr._validation import check_random_state
from prsr.classifier import load_default_classifier
from prsr.geometry import quaternion_matrix
from prsr.sim import SimulationOptions, draw_layout, scan, settle


@pytest.fixture(scope="module")
def metadata():
    return load_default_classifier().metadata_


@pytest.fixture(scope="module")
def domain(metadata):
    return training_domain(metadata)


@pytest.fixture(scope="module")
def training_scene(metadata):
    """A small scene made as the training scenes were: the recorded simulator settings."""
    opts = SimulationOptions.from_dict(metadata["data"]["params"])
    layout = opts.layout.replace(min_boxes=8, max_boxes=8)
    boxes = draw_layout(check_random_state(3), opts.container, layout)
    settled = settle(boxes, container=opts.container, physics=opts.physics).boxes
    points, _ = scan(settled, random_state=3, container=opts.container, sensor=opts.sensor)
    return settled, points, opts


def kinds(warnings):
    return [w.kind for w in warnings]


def test_domain_read_from_the_default_model(domain):
    assert domain.box_sizes == ((0.4, 0.4, 0.6), (0.3, 0.3, 0.4))
    np.testing.assert_allclose(domain.camera_position, [0.0, -0.3, 1.2])
    # 57 x 43 degrees over 160 x 120 pixels
    assert domain.pixel_pitch == pytest.approx(np.radians(57 / 160 + 43 / 120) / 2)


def test_training_like_scene_gives_no_warning(training_scene, domain):
    boxes, points, _ = training_scene
    assert len(boxes) == 8 and len(points) > 10_000
    assert domain_warnings(boxes, points, domain) == []


def _tilted(box, degrees, axis):
    half = np.radians(degrees) / 2
    q_tilt = np.r_[np.sin(half) * np.asarray(axis, float), np.cos(half)]
    # compose: the tilt applied after the box's own rotation (world frame)
    R = quaternion_matrix(q_tilt) @ quaternion_matrix(box.orientation)
    from scipy.spatial.transform import Rotation

    return box.moved(orientation=tuple(Rotation.from_matrix(R).as_quat()))


def test_tilted_pile_warns(training_scene, domain):
    boxes, points, _ = training_scene
    rng = np.random.default_rng(0)
    tilted = [
        _tilted(b, rng.uniform(25, 30), [1, 0, 0] if k % 2 else [0, 1, 0])
        for k, b in enumerate(boxes)
    ]
    tilts = box_tilts(tilted)
    assert np.all((tilts > 24.9) & (tilts < 30.1)), tilts
    found = domain_warnings(tilted, points, domain, ids=[f"b{k}" for k in range(8)])
    assert kinds(found) == ["tilt"]
    assert found[0].boxes == tuple(range(8))
    assert "8 of 8 boxes" in found[0].message and "b0" in found[0].message
    # A third of the boxes tilted is still like training (at most a third there).
    some = [b if k % 3 else _tilted(b, 28, [1, 0, 0]) for k, b in enumerate(boxes)]
    assert "tilt" not in kinds(domain_warnings(some, points, domain))


def test_unlike_carton_sizes_warn(training_scene, domain):
    boxes, points, _ = training_scene
    odd = {2: (0.5, 0.35, 0.25), 5: (0.45, 0.45, 0.45)}
    changed = [b.moved() if k not in odd else Box(odd[k], b.position, b.orientation)
               for k, b in enumerate(boxes)]  # fmt: skip
    found = domain_warnings(changed, points, domain)
    assert kinds(found) == ["box_size"]
    assert found[0].boxes == (2, 5)
    # Within 10% of a type in every extent (any axis order) is a training type.
    near = [Box((0.42, 0.57, 0.38), boxes[0].position), *boxes[1:]]
    assert domain_warnings(near, points, domain) == []


@pytest.mark.parametrize(("scale", "word"), [(10**-0.5, "sparser"), (10**0.5, "denser")])
def test_ten_times_sparser_or_denser_cloud_warns(training_scene, domain, scale, word):
    boxes, points, opts = training_scene
    cols, rows = opts.sensor.resolution
    resolution = (round(cols * scale), round(rows * scale))
    other, _ = scan(boxes, random_state=4, container=opts.container,
                    sensor=opts.sensor.replace(resolution=resolution))  # fmt: skip
    assert len(other) / len(points) == pytest.approx(scale**2, rel=0.1)  # 10x fewer / more
    found = domain_warnings(boxes, other, domain)
    assert kinds(found) == ["cloud_density"]
    assert word in found[0].message
    ratio = angular_spacing_ratio(other, domain)
    assert (ratio > DENSITY_FACTOR) if word == "sparser" else (ratio < 1 / DENSITY_FACTOR)
    # the training-like cloud itself: about one pixel pitch
    assert 0.9 < angular_spacing_ratio(points, domain) < 1.1


def test_no_cloud_and_unknown_domain(training_scene, domain):
    boxes, points, _ = training_scene
    assert kinds(domain_warnings(boxes, None, domain)) == ["cloud_empty"]
    assert kinds(domain_warnings(boxes, np.zeros((0, 3)), domain)) == ["cloud_empty"]
    assert kinds(domain_warnings(boxes, points[:5], domain)) == ["cloud_density"]
    assert kinds(domain_warnings(boxes, points, None)) == ["unknown_domain"]
    assert training_domain({"box_types": []}) is None
    assert training_domain(None) is None
    assert training_domain({"features": {}}) is None


def test_repeated_points_warn_and_are_not_spacing(training_scene, domain):
    """A sensor that writes its pixels without a return as (0, 0, 0): warned, and the
    density is judged on the distinct points (a cloud of repeats used to crash)."""
    boxes, points, _ = training_scene
    zeros = np.zeros((len(points) // 4, 3))
    found = domain_warnings(boxes, np.vstack([points, zeros]), domain)
    assert kinds(found) == ["cloud_duplicates"]
    assert "[0.0, 0.0, 0.0]" in found[0].message and "20%" in found[0].message
    assert 0.9 < angular_spacing_ratio(np.vstack([points, zeros]), domain) < 1.1
    # every point written 20 times: the spacing of the distinct points, one warning each
    tiled = np.tile(points, (20, 1))
    assert 0.9 < angular_spacing_ratio(tiled, domain) < 1.1
    assert kinds(domain_warnings(boxes, tiled, domain)) == ["cloud_duplicates"]
    # one point, many times: nothing to measure, said so
    found = domain_warnings(boxes, np.tile(points[:1], (100, 1)), domain)
    assert kinds(found) == ["cloud_duplicates", "cloud_density"]
    assert "fewer than two distinct points" in found[1].message
    # a simulated scan repeats no point
    assert "cloud_duplicates" not in kinds(domain_warnings(boxes, points, domain))
