"""The sampler's bit-mask kernels against definitions written out in numpy, edge by edge."""

from __future__ import annotations

import numpy as np
import pytest
from _brute import inserted_worlds

from prsr._synthetic import hard_container_matrix
from prsr.inference import _mcmc_kernels as K
from prsr.inference.mcmc import sample_worlds


def _is_transitive(W: np.ndarray) -> bool:
    """Every path i -> k -> j over distinct objects has its edge i -> j (diagonal empty)."""
    A = W.astype(np.int64)
    np.fill_diagonal(A, 0)
    paths = (A @ A) > 0
    np.fill_diagonal(paths, False)
    return not np.any(paths & ~W.astype(bool))


def _brute_codes(W: np.ndarray) -> np.ndarray:
    """Rao-Blackwell code of every edge by toggling it: 0 forced off, 1 free, 2 forced on."""
    n = W.shape[0]
    codes = np.zeros((n, n), dtype=np.int8)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            on, off = W.copy(), W.copy()
            on[i, j], off[i, j] = True, False
            can_on, can_off = _is_transitive(on), _is_transitive(off)
            assert can_on or can_off  # W itself is transitive
            codes[i, j] = 1 if can_on and can_off else (2 if can_on else 0)
    return codes


def _kernel_codes(W: np.ndarray) -> np.ndarray:
    succ, pred = K.masks_from_world(W)
    codes = np.full(W.shape, -1, dtype=np.int8)
    K.record_codes(succ, pred, W.shape[0], codes)
    return codes


def test_recorded_codes_equal_toggling_every_edge_on_all_worlds_n4():
    worlds = inserted_worlds(4)
    assert len(worlds) == 355
    for W in worlds:
        np.testing.assert_array_equal(_kernel_codes(W), _brute_codes(W))


@pytest.mark.parametrize("n", [12, 64])
def test_recorded_codes_equal_toggling_every_edge_on_sampled_worlds(n):
    # Worlds the chains visit (n = 64 uses the top bit of the masks), and their classes.
    P = hard_container_matrix(n, 3 * n, random_state=n) if n < 64 else np.full((n, n), 0.5)
    worlds = sample_worlds(P, num_samples=2, num_warmup=20, num_chains=2, random_state=1)
    worlds = worlds.reshape(-1, n, n)
    for W in worlds:
        codes = _kernel_codes(W)
        np.testing.assert_array_equal(codes, _brute_codes(W))
    assert {0, 1, 2} <= set(np.unique(codes)) or n == 64
