"""prsr.scene.check_points: the one check of a point cloud (features, io and policies use it)."""

import numpy as np
import pytest

from prsr.exceptions import InvalidInputError
from prsr.scene import check_points


def test_returns_float64_copy_of_valid_cloud():
    pts = [[0, 0, 1], [1.5, 2, 3]]
    arr = check_points(pts)
    assert arr.dtype == np.float64
    np.testing.assert_array_equal(arr, np.array(pts, dtype=float))


@pytest.mark.parametrize("empty", [[], np.zeros((0, 3)), np.zeros((0,))])
def test_empty_cloud_is_shape_0_3(empty):
    assert check_points(empty).shape == (0, 3)


def test_wrong_shape_names_argument_and_shape():
    with pytest.raises(InvalidInputError, match=r"^cloud must be an \(N, 3\) array.*got shape"):
        check_points(np.zeros((4, 2)), name="cloud")


def test_non_finite_row_is_reported_with_its_index():
    pts = np.zeros((5, 3))
    pts[3, 1] = np.nan
    pts[4, 0] = np.inf
    message = r"points\[3\] = \[0.0, nan, 0.0\] \(2 of 5 rows bad"
    with pytest.raises(InvalidInputError, match=message):
        check_points(pts)


def test_unconvertible_input_names_its_type():
    with pytest.raises(InvalidInputError, match="could not convert a dict"):
        check_points({"x": 1})


def test_no_cloud_as_none_names_the_empty_cloud_to_pass():
    from prsr import Box
    from prsr.policies import recommended

    with pytest.raises(
        InvalidInputError, match=r"got None\. With no cloud, pass .*zeros\(\(0, 3\)\)"
    ):
        check_points(None)
    boxes = [Box((0.6, 0.4, 0.4), (0.0, 2.0, 0.2))]
    with pytest.raises(InvalidInputError, match="got None"):  # what a user of choose() sees
        recommended().choose(boxes, None)
    assert recommended().choose(boxes, np.zeros((0, 3))).action == 0
