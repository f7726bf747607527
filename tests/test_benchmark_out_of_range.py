"""The pure parts of ``benchmarks/out_of_range.py`` and the ``--detections`` option of
``benchmarks/study_recommended.py`` (issue 16)."""

import math
from types import SimpleNamespace

import pytest
from scipy.spatial.transform import Rotation

from prsr import Box


@pytest.fixture(scope="module")
def scripts(benchmark_scripts):
    return benchmark_scripts(oor="out_of_range", study="study_recommended")


def test_the_default_detections_keep_the_tables_labels(scripts):
    assert scripts.study._detections(scripts.study.DEFAULT_DETECTIONS) == {
        "perfect": "perfect",
        "incomplete (rate 0.5)": "incomplete",
    }
    got = scripts.study._detections("noisy, incomplete+noisy")
    assert list(got.values()) == ["noisy", "incomplete+noisy"]
    assert next(iter(got)).startswith("noisy (pos 0.02 m, yaw 3 deg")


def test_a_bad_detection_name_exits_2_naming_it(scripts, capsys):
    with pytest.raises(SystemExit) as exc:
        scripts.study._detections("noisy,bogus")
    assert exc.value.code == 2
    assert "'noisy,bogus'" in capsys.readouterr().err


def test_tilt_and_yaw_offset_of_known_poses(scripts):
    level = Rotation.from_euler("z", 20, degrees=True).as_quat()
    pitched = Rotation.from_euler("x", 30, degrees=True).as_quat()
    on_end = Rotation.from_euler("ZY", (10, 90), degrees=True).as_quat()  # tipped, then yawed
    boxes = [Box((0.4, 0.3, 0.3), (0, 2, 0.5), q) for q in (level, pitched, on_end)]
    t = scripts.oor._tilts(SimpleNamespace(boxes=boxes))
    assert t["tilted_10"] == pytest.approx(1 / 3)
    assert t["yaw_offset"][0] == pytest.approx(20.0)
    assert t["yaw_offset"][2] == pytest.approx(10.0, abs=1e-6)


@pytest.mark.parametrize(("k", "n"), [(0, 20), (17, 20), (86, 92), (20, 20)])
def test_the_wilson_interval_is_the_textbook_formula(scripts, k, n):
    z = 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low, high = scripts.oor._wilson(k, n)
    assert low == pytest.approx(max(0.0, centre - half), abs=1e-9)
    assert high == pytest.approx(min(1.0, centre + half), abs=1e-9)


def test_the_report_counts_and_pairs_by_decision(scripts):
    # three decisions; recommended free-topped in all, height in the first only
    rows = []
    for k, height_free in enumerate((True, False, False)):
        for maker in scripts.oor.MAKERS:
            free = height_free if maker == "height" else True
            rows.append(
                {
                    "condition": "larger",
                    "detection": "perfect",
                    "maker": maker,
                    "free_top": free,
                    "moves": 0 if free else 2,
                    "base_rate": 0.5,
                    "any_free": True,
                    "scene": k,
                }
            )
    text = scripts.oor.report(rows, {}, "note")
    assert "| larger | perfect | 3 / 3 = 100 %" in text
    assert "| 1 / 3 = 33 % [" in text and "| 3 / 3 |" in text
    line = next(s for s in text.splitlines() if "recommended - height" in s)
    assert "| +66.7 [" in line and "| 2 / 1 / 0 |" in line
