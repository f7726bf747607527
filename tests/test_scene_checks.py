import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from prsr import _scene_checks as checks
from prsr.exceptions import SceneError
from prsr.geometry import Box, obb_penetration, overlapping_pairs, yaw_quaternion
from prsr.io import Scene, scene_from_dict

ROOT = Path(__file__).resolve().parents[1]


def _scene(*boxes, frame=None):
    return Scene(ids=tuple(f"b{k}" for k in range(len(boxes))), boxes=boxes, frame=frame)


def test_axis_aligned_depth_is_the_smallest_axis_overlap(rng):
    # Reference: for axis-aligned boxes the separating-axis depth is the smallest of the
    # three interval overlaps.
    for _ in range(200):
        sa, sb = rng.uniform(0.2, 1.0, size=(2, 3))
        ca, cb = rng.uniform(-0.5, 0.5, size=(2, 3))
        expected = np.min(0.5 * (sa + sb) - np.abs(cb - ca))
        depth, axis = obb_penetration(Box(sa, ca), Box(sb, cb))
        assert depth == pytest.approx(expected, abs=1e-12)
        assert np.linalg.norm(axis) == pytest.approx(1.0)


def test_quarter_turns_match_swapped_sizes(rng):
    # A box turned 90 degrees about x is the axis-aligned box with y and z sizes swapped.
    q = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))
    for _ in range(50):
        size = rng.uniform(0.2, 1.0, size=3)
        a = Box(rng.uniform(0.2, 1.0, size=3), (0, 0, 0))
        c = rng.uniform(-0.6, 0.6, size=3)
        turned = obb_penetration(a, Box(size, c, q))[0]
        swapped = obb_penetration(a, Box(size[[0, 2, 1]], c))[0]
        assert turned == pytest.approx(swapped, abs=1e-9)


def test_simulator_and_decide_report_the_same_depth():
    from prsr.sim import Container
    from prsr.sim._checks import check_configuration

    boxes = [Box((0.6, 0.4, 0.4), (0.0, 1.0, 0.2)), Box((0.6, 0.4, 0.4), (0.45, 1.0, 0.2))]
    with pytest.raises(SceneError, match=r"boxes\[0\] and boxes\[1\] interpenetrate by 15\.0 cm"):
        check_configuration(boxes, Container(), 0.005)
    with pytest.raises(SceneError, match=r"'b0' \(boxes\[0\]\) and box 'b1' .* by 15\.0 cm"):
        checks.check_scene(_scene(*boxes))
    ((i, j, depth, _),) = overlapping_pairs(boxes)
    assert (i, j) == (0, 1) and depth == pytest.approx(0.15)


def test_checks_do_not_import_pybullet():
    code = (
        "import sys, numpy as np; from prsr import _scene_checks as c; from prsr.io import Scene;"
        "from prsr.geometry import Box;"
        "s = Scene(ids=('a',), boxes=(Box((1, 1, 1), (0, 1, 0.5)),));"
        "c.check_scene(s); c.check_cloud(s, np.zeros((3, 3)));"
        "import prsr._commands.decide;"
        "print('pybullet' in sys.modules, 'prsr.sim' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_touching_boxes_are_not_overlaps():
    base = Box((0.6, 0.4, 0.4), (0.0, 1.0, 0.2))
    top = Box((0.6, 0.4, 0.4), (0.0, 1.0, 0.6), yaw_quaternion(0.3))
    overlaps, warnings = checks.check_scene(_scene(base, top))
    assert overlaps == () and warnings == []


def test_frame_bounds_and_tolerance():
    frame = {"width": 2.0, "length": 3.0, "height": 2.0}
    inside = Box((0.4, 0.4, 0.4), (0.79, 2.79, 0.2))  # pokes 4 cm: within 5 cm
    assert checks.check_scene(_scene(inside, frame=frame)) == ((), [])
    for position, face in [
        ((0.0, 2.9, 0.2), "back wall (y = length)"),
        ((-0.9, 1.0, 0.2), "left wall (x = -width/2)"),
        ((0.0, 1.0, 1.9), "roof (z = height)"),
        ((0.0, 0.1, 0.2), "door plane (y = 0)"),
        ((0.0, 1.0, 0.1), "floor (z = 0)"),
    ]:
        box = Box((0.4, 0.4, 0.4), position)
        with pytest.raises(SceneError, match=re_escape(face)):
            checks.check_scene(_scene(box, frame=frame))
        _, warnings = checks.check_scene(_scene(box, frame=frame), allow_outside=True)
        assert face in warnings[0] and "Allowed by --allow-outside" in warnings[0]


def test_a_box_longer_than_any_container_is_refused_as_a_unit_mistake():
    carton = Box((0.6, 0.4, 0.4), (0.0, 3.0, 0.2))
    longest = Box((12.0, 2.3, 2.6), (0.0, 6.1, 1.3))  # a 40-ft container's load: allowed
    assert checks.check_scene(_scene(longest)) == ((), [])
    in_mm = Box((600.0, 400.0, 400.0), (0.0, 3000.0, 200.0))
    with pytest.raises(SceneError, match=r"box 'b1' \(boxes\[1\]\) is 600 m long") as err:
        checks.check_scene(_scene(carton, in_mm))
    assert "millimetres" in str(err.value) and "--allow-outside" in str(err.value)
    _, warnings = checks.check_scene(_scene(carton, in_mm), allow_outside=True)
    assert "600 m long" in warnings[0] and "Allowed by --allow-outside" in warnings[0]


def re_escape(text):
    import re

    return re.escape(text)


def test_wxyz_hint_rules():
    def box(k, q=(0.0, 0.0, 0.0, 1.0)):
        return Box((0.4, 0.3, 0.3), (0.5 * k, 1, 0.2), q)

    flipped = (1.0, 0.0, 0.0, 0.0)  # the (w, x, y, z) identity
    (hint,) = checks.check_scene(_scene(box(0), box(1, flipped)))[1]
    assert "box 'b1' (boxes[1])" in hint and "did you give w, x, y, z?" in hint
    assert "here [0, 0, 0, 1]" in hint
    # A box leaning 32 degrees, written as a 148-degree turn about x (as pybullet may):
    # alone among upright boxes it gets no hint; as most of the boxes it does.
    lean = np.array([0.9611, -0.0238, -0.0068, 0.2752])
    lean = tuple(lean / np.linalg.norm(lean))
    assert checks.check_scene(_scene(box(0), box(1), box(2, lean)))[1] == []
    (hint,) = checks.check_scene(_scene(box(0), box(1, lean), box(2, lean)))[1]
    assert "box 'b1' (boxes[1]) and 1 more" in hint


def test_floating_stack_warns():
    high = Box((0.4, 0.4, 0.4), (0, 2, 1.5))
    (warning,) = checks.check_scene(_scene(high, high.moved(position=(0.5, 2, 1.5))))[1]
    assert "no box is near the floor: the lowest bottom is at z = 1.30 m" in warning


def test_quoted_messages_in_the_docs_are_real(tmp_path):
    from prsr import cli

    text = (ROOT / "docs" / "schema.md").read_text(encoding="utf-8")
    cases = {
        "s.json": [
            {"id": "ok", "size": [0.6, 0.4, 0.4], "position": [0.0, 1.0, 0.2]},
            {"id": "far", "size": [0.6, 0.4, 0.4], "position": [5, 20, -3]},
        ],
        "o.json": [
            {"id": "A", "size": [0.6, 0.4, 0.4], "position": [0.0, 1.0, 0.2]},
            {"id": "B", "size": [0.6, 0.4, 0.4], "position": [0.5, 1.0, 0.2]},
        ],
    }
    for name, boxes in cases.items():
        doc = {"schema": "prsr.scene/1", "boxes": boxes}
        with pytest.raises(SceneError) as err:
            checks.check_scene(scene_from_dict(doc), source="s.json")
        assert str(err.value) in text
        (tmp_path / name).write_text(json.dumps(doc))
        assert cli.main(["decide", str(tmp_path / name), "--quiet"]) == 2


def test_cloud_warning_thresholds():
    box = Box((1.0, 1.0, 1.0), (0.0, 2.0, 0.5))
    scene = _scene(box)
    # 19 of 100 points near the scene: warned; 20: not.
    near = np.tile([[0.0, 2.0, 1.05]], (20, 1))
    far = np.tile([[0.0, 30.0, 0.5]], (80, 1))
    assert checks.check_cloud(scene, np.vstack([near, far])) == []
    (warning,) = checks.check_cloud(scene, np.vstack([near[:19], far, far[:1]]))
    assert warning.startswith("only 19% of the 100 cloud points")
    # A point 15 cm above the box and outside the (default) container height is far.
    assert checks.check_cloud(scene, np.array([[0.0, 2.0, 2.6]]))[0].startswith("only 0%")
    (empty,) = checks.check_cloud(scene, np.zeros((0, 3)), dropped=12)
    assert "has no points (12 were NaN or infinite" in empty and "geometry only" in empty


@pytest.mark.slow
def test_simulated_scan_passes_and_millimetres_do_not():
    from prsr import sim

    s = sim.generate_scene(1)
    (subset,) = sim.incomplete_sets(s, size=5, num_sets=1, random_state=0)
    boxes = tuple(s.boxes[k] for k in subset)
    for frame in (None, {"width": 2.35, "length": 4.0, "height": 2.39}):
        scene = Scene(ids=tuple(map(str, subset)), boxes=boxes, frame=frame)
        assert checks.check_scene(scene)[1] == []
        assert checks.check_cloud(scene, s.points) == []
        (warning,) = checks.check_cloud(scene, 1000 * s.points)
        assert "wrong units or frame?" in warning and "millimetres" in warning
