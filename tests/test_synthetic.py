"""The synthetic matrices of the benchmarks and tests (prsr._synthetic)."""

from __future__ import annotations

import numpy as np
import pytest

from prsr._synthetic import hard_container_matrix


def test_hard_container_matrix_takes_its_seed_by_keyword_only():
    # hard_container_matrix(40, 0) once read as "seed 0" but set num_pairs = 0.
    with pytest.raises(TypeError, match="positional"):
        hard_container_matrix(40, 120, 0)
    a = hard_container_matrix(40, random_state=0)
    np.testing.assert_array_equal(a, hard_container_matrix(40, 120, random_state=0))
    assert not np.array_equal(a, hard_container_matrix(40, random_state=1))
    doubtful_or_strong = np.count_nonzero(a > 0.03)
    assert doubtful_or_strong == 120  # the num_pairs pairs, the rest U(0.001, 0.03)
