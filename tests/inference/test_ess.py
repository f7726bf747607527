"""The numpy ESS and diagnostics of the sampler (prsr.inference._ess, summarize_codes,
mcse_columns) against the numba kernels of the float draws, case by case to 1e-12."""

from __future__ import annotations

import numpy as np
import pytest

from prsr.inference._cost_draws import mcse_columns
from prsr.inference._diagnostic_kernels import chain_ess
from prsr.inference._ess import _segments, lag_block, split_ess, split_halves
from prsr.inference.diagnostics import summarize_codes, summary


def _ar1(rng, rho, chains, draws):
    x = np.empty((chains, draws))
    x[:, 0] = rng.normal(size=chains)
    for t in range(1, draws):
        x[:, t] = rho * x[:, t - 1] + rng.normal(size=chains) * np.sqrt(1 - rho**2)
    return x


def _split_cases():
    rng = np.random.default_rng(12)
    for draws in (2, 3, 4, 5, 6, 7, 9, 40):  # Geyer's index limits on short chains
        yield f"iid-{draws}", rng.normal(size=(4, draws))
    yield "ar1-0.9", _ar1(rng, 0.9, 8, 2000)
    yield "ar1-0.999", _ar1(rng, 0.999, 8, 2000)  # far beyond the direct lags: the FFT
    yield "negative", _ar1(rng, -0.7, 4, 500)
    yield "one-chain", _ar1(rng, 0.5, 1, 300)
    sticky = (np.cumsum(rng.random((8, 1500)) < 0.01, axis=1) % 2).astype(float)
    yield "sticky-binary", sticky
    stuck = np.zeros((4, 100))
    stuck[2:] = 1.0
    yield "stuck-apart", stuck  # constant chains that differ: M / 2
    yield "constant", np.full((4, 100), 0.3)
    part = rng.normal(size=(4, 200))
    part[1] = 2.0  # one chain never moves
    yield "one-stuck", part


@pytest.mark.parametrize(("name", "x"), list(_split_cases()))
def test_split_ess_equals_the_numba_kernel(name, x):
    got = split_ess(x[None])[0]
    assert got == pytest.approx(chain_ess(np.ascontiguousarray(x)), rel=1e-12, abs=0)


def test_split_ess_of_many_quantities_is_each_ones():
    rng = np.random.default_rng(3)
    x = np.stack([_ar1(rng, rho, 4, 800) for rho in (0.0, 0.5, 0.95, 0.995, -0.3)] * 30)
    got = split_ess(x)
    want = np.array([chain_ess(np.ascontiguousarray(q)) for q in x])
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert got.min() < 100 < 2000 < got.max()  # slow and fast quantities both present


def test_split_halves_matches_the_kernel_split():
    x = np.arange(2 * 3 * 9, dtype=float).reshape(2, 3, 9)
    out = split_halves(x)
    assert out.shape == (2, 6, 4)
    np.testing.assert_array_equal(out[1, 2], x[1, 1, :4])
    np.testing.assert_array_equal(out[1, 3], x[1, 1, 5:])


def _sticky_codes(rng, c, d, v, lo=0.002, hi=0.6):
    codes = np.zeros((c, d, v), dtype=np.int8)
    codes[:, 0] = rng.integers(0, 3, size=(c, v))
    move = np.geomspace(lo, hi, v)
    for t in range(1, d):
        jump = rng.random((c, v)) < move
        codes[:, t] = np.where(jump, rng.integers(0, 3, size=(c, v)), codes[:, t - 1])
    return codes


def test_codes_diagnostics_equal_the_float_kernels_to_1e12():
    # Sticky three-valued codes like a sampler run's, from edges that flip every few
    # draws to edges that hardly flip; two-valued, constant and tied-value edges.
    rng = np.random.default_rng(7)
    C, D, V = 4, 1200, 40
    codes = _sticky_codes(rng, C, D, V)
    codes[:, :, 5] = np.minimum(codes[:, :, 5], 1)  # two values
    codes[:, :, 6] = 2  # constant
    codes[1, :, 7] = 0  # one chain stuck
    table = np.stack([np.zeros(V), rng.uniform(0.05, 0.95, V), np.ones(V)], axis=1)
    table[8, 1] = 1.0  # codes 1 and 2 the same value
    values = np.take_along_axis(np.broadcast_to(table, (C, D, V, 3)), codes[..., None], -1)[..., 0]
    got = summarize_codes(codes, table)
    ref = summary(values)
    for k, key in enumerate(("rhat", "ess", "mcse")):
        np.testing.assert_allclose(got[:, k], ref[key], rtol=1e-12, atol=0)
    assert got[6].tolist() == [1.0, C * D, 0.0]
    assert np.isnan(summarize_codes(codes, table, rhat_only=True)[:, 1:][~np.isin(
        np.arange(V), [6])]).all()  # fmt: skip
    np.testing.assert_array_equal(summarize_codes(codes, table, rhat_only=True)[:, 0], got[:, 0])


def test_mcse_columns_equal_the_float_kernels_to_1e12():
    rng = np.random.default_rng(8)
    x = np.stack([_ar1(rng, rho, 4, 1000) for rho in (0.0, 0.8, 0.99)], axis=2)
    x = np.concatenate([x, np.full((4, 1000, 1), 2.0)], axis=2)
    np.testing.assert_allclose(mcse_columns(x), summary(x)["mcse"], rtol=1e-12, atol=0)
    assert mcse_columns(x)[3] == 0.0
    assert np.isnan(mcse_columns(x[:, :3, :3])).all()


@pytest.mark.parametrize(("chains", "draws", "lags"), [(4, 2000, 20), (3, 1003, 20), (1, 97, 40),
                                                       (2, 40, 40), (5, 7, 3)])  # fmt: skip
def test_the_first_lag_block_equals_the_direct_sums(chains, draws, lags):
    rng = np.random.default_rng(draws)
    x = rng.normal(size=(6, chains, draws))
    x[2] = 0.0  # a quantity that never moved
    got = lag_block(_segments(x, lags), 0)[0]
    want = np.array([[np.sum(q[:, : draws - t] * q[:, t:]) for t in range(lags)] for q in x])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
    assert (got[2] == 0.0).all()


@pytest.mark.parametrize(("chains", "draws", "lags"), [(4, 2000, 16), (3, 1003, 20), (2, 50, 16),
                                                       (1, 7, 3)])  # fmt: skip
def test_lag_blocks_equal_the_direct_sums(chains, draws, lags):
    # block d: lags d L .. d L + L - 1, from the diagonal sums of the block before
    rng = np.random.default_rng(draws + 1)
    x = rng.normal(size=(5, chains, draws))
    x[1] = 0.0
    seg = _segments(x, lags)
    after = None
    for d in range(-(-draws // lags) + 1):
        got, after = lag_block(seg, d, None if d == 0 else after)
        want = np.array([[np.sum(q[:, : draws - t] * q[:, t:]) if t < draws else 0.0
                          for t in range(d * lags, (d + 1) * lags)] for q in x])  # fmt: skip
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(x).max() ** 2 * draws)
        np.testing.assert_array_equal(got, lag_block(seg, d)[0])  # the same without the reuse
        assert (got[1] == 0.0).all()


@pytest.mark.parametrize("draws", [1201, 9, 5, 3])
def test_codes_diagnostics_of_odd_and_short_chains_equal_the_float_kernels(draws):
    # An odd number of draws drops the middle one from the split halves but not from
    # the mean and sd; fewer than 4 draws give NaN but for constant edges.
    rng = np.random.default_rng(draws)
    C, V = 3, 12
    codes = _sticky_codes(rng, C, draws, V, lo=0.05)
    codes[:, :, 3] = 1  # constant
    codes[:, : draws // 2 + 1, 4] = 0  # moves only in its middle draw and after
    codes[:, draws // 2 + 1 :, 4] = 2
    table = np.stack([np.zeros(V), rng.uniform(0.05, 0.95, V), np.ones(V)], axis=1)
    table[5, 1] = 1.0  # codes 1 and 2 the same value
    values = np.take_along_axis(np.broadcast_to(table, (C, draws, V, 3)), codes[..., None], -1)[
        ..., 0
    ]
    got = summarize_codes(codes, table)
    ref = summary(values)
    for k, key in enumerate(("rhat", "ess", "mcse")):
        np.testing.assert_allclose(got[:, k], ref[key], rtol=1e-12, atol=0)
    assert got[3].tolist() == [1.0, C * draws, 0.0]
    assert np.isnan(got[:, 1]).any() == (draws < 4)
    # the R-hat pass reads the codes as they lie (no edge-major copy): the same R-hat
    np.testing.assert_array_equal(summarize_codes(codes, table, rhat_only=True)[:, 0], got[:, 0])
