"""R-hat, ESS and MCSE against a plain numpy/scipy transcription of Vehtari et al. (2021)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import ndtri
from scipy.stats import rankdata

from prsr.exceptions import InvalidInputError
from prsr.inference._diagnostic_kernels import normal_quantile
from prsr.inference.diagnostics import (
    ess_bulk,
    mcse_mean,
    split_rhat,
    summarize_codes,
    summary,
)

# ------------------------------------------------------------------ the reference


def _ref_split(x):
    half = x.shape[1] // 2
    return np.concatenate([x[:, :half], x[:, x.shape[1] - half :]], axis=0)


def _ref_z(x):
    r = rankdata(x, method="average").reshape(x.shape)
    return ndtri((r - 0.375) / (x.size + 0.25))


def _ref_rhat(z):
    n = z.shape[1]
    b = n * np.var(z.mean(axis=1), ddof=1)
    w = np.mean(np.var(z, axis=1, ddof=1))
    return np.sqrt((b / w + n - 1) / n)


def _ref_autocov(x):
    n = x.shape[1]
    size = 2 ** int(np.ceil(np.log2(2 * n)))
    f = np.fft.fft(x - x.mean(axis=1, keepdims=True), n=size, axis=1)
    return np.fft.ifft(f * np.conj(f), axis=1)[:, :n].real / n


def _ref_ess(z):
    m, n = z.shape
    acov = _ref_autocov(z)
    mean_var = acov[:, 0].mean() * n / (n - 1)
    var_plus = mean_var * (n - 1) / n + np.var(z.mean(axis=1), ddof=1)
    rho = np.zeros(n)
    rho[0] = 1.0
    even, odd = 1.0, 1.0 - (mean_var - acov[:, 1].mean()) / var_plus
    rho[1] = odd
    t = 1
    while t < n - 3 and even + odd > 0:
        even = 1.0 - (mean_var - acov[:, t + 1].mean()) / var_plus
        odd = 1.0 - (mean_var - acov[:, t + 2].mean()) / var_plus
        if even + odd >= 0:
            rho[t + 1], rho[t + 2] = even, odd
        t += 2
    max_t = t - 2
    if even > 0:
        rho[max_t + 1] = even
    t = 1
    while t <= max_t - 2:
        if rho[t + 1] + rho[t + 2] > rho[t - 1] + rho[t]:
            rho[t + 1] = rho[t + 2] = (rho[t - 1] + rho[t]) / 2
        t += 2
    tau = -1 + 2 * rho[: max_t + 1].sum() + rho[max_t + 1 : max_t + 2].sum()
    return m * n / max(tau, 1 / np.log10(m * n))


def _reference(x):
    split = _ref_split(x)
    folded = np.abs(split - np.median(split))
    rhat = max(_ref_rhat(_ref_z(split)), _ref_rhat(_ref_z(folded)))
    ess = _ref_ess(_ref_z(split))
    mcse = np.std(x, ddof=1) / np.sqrt(_ref_ess(split))
    return rhat, ess, mcse


def _ar1(rng, rho, chains, draws):
    x = np.empty((chains, draws))
    x[:, 0] = rng.normal(size=chains)
    noise = rng.normal(size=(chains, draws)) * np.sqrt(1 - rho**2)
    for t in range(1, draws):
        x[:, t] = rho * x[:, t - 1] + noise[:, t]
    return x


def _cases():
    rng = np.random.default_rng(2021)
    yield "iid", rng.normal(size=(4, 1000))
    yield "ar1-odd", _ar1(rng, 0.9, 4, 1001)
    yield "ar1-slow", _ar1(rng, 0.995, 3, 2000)  # beyond the lazy lags: the FFT path
    yield "shifted", rng.normal(size=(4, 500)) + np.arange(4)[:, None] * 0.3
    yield "binary", (rng.random((4, 800)) < 0.3).astype(float)
    flips = np.cumsum(rng.random((4, 1200)) < 0.02, axis=1) % 2
    yield "sticky-binary", flips.astype(float)
    codes = rng.integers(0, 3, size=(4, 600))
    yield "three-values", np.array([0.0, 0.37, 1.0])[codes]


@pytest.mark.parametrize(("name", "x"), list(_cases()))
def test_matches_the_reference_transcription(name, x):
    s = summary(x)
    rhat, ess, mcse = _reference(x)
    assert float(s["rhat"]) == pytest.approx(rhat, rel=1e-9)
    assert float(s["ess"]) == pytest.approx(ess, rel=1e-7)
    assert float(s["mcse"]) == pytest.approx(mcse, rel=1e-7)


# ------------------------------------------------------------------ known behaviour


def test_independent_draws():
    x = np.random.default_rng(0).normal(size=(4, 2000))
    assert abs(float(split_rhat(x)) - 1) < 0.01
    assert 0.85 * 8000 < float(ess_bulk(x)) < 1.15 * 8000
    assert float(mcse_mean(x)) == pytest.approx(1 / np.sqrt(8000), rel=0.1)


@pytest.mark.parametrize("rho", [0.5, 0.9])
def test_autoregressive_ess(rho):
    x = _ar1(np.random.default_rng(1), rho, 4, 5000)
    expected = 20000 * (1 - rho) / (1 + rho)
    assert 0.8 * expected < float(ess_bulk(x)) < 1.2 * expected


def test_detects_chains_that_disagree():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(4, 1000))
    x[2] += 1.0  # one chain one sd off: well above the 1.01 alarm
    assert float(split_rhat(x)) > 1.05
    trend = rng.normal(size=(4, 1000)) + np.linspace(0, 2, 1000)  # within-chain drift
    assert float(split_rhat(trend)) > 1.1


def test_constant_draws():
    s = summary(np.full((4, 100), 0.25))
    assert (float(s["rhat"]), float(s["ess"]), float(s["mcse"])) == (1.0, 400.0, 0.0)


def test_chains_that_never_flip():
    stuck = np.zeros((4, 200))
    stuck[1:] = 1.0  # every chain constant, not all the same
    s = summary(stuck)
    assert float(s["rhat"]) == np.inf
    assert np.isfinite(s["ess"]) and s["ess"] > 0
    mixed = (np.random.default_rng(4).random((4, 400)) < 0.5).astype(float)
    mixed[0] = 0.0  # one chain never flips, the others do
    s = summary(mixed)
    assert np.isfinite(s["rhat"]) and s["rhat"] > 1.01
    assert np.isfinite(s["ess"]) and np.isfinite(s["mcse"])


def test_too_few_draws():
    s = summary(np.arange(12.0).reshape(4, 3))
    assert np.isnan(s["rhat"]) and np.isnan(s["ess"]) and np.isnan(s["mcse"])
    assert float(split_rhat(np.ones((2, 3)))) == 1.0


def test_shapes_follow_the_trailing_axes():
    x = np.random.default_rng(5).normal(size=(2, 100, 3, 4))
    s = summary(x)
    assert s["rhat"].shape == (3, 4) and s["ess"].shape == (3, 4)
    single = summary(x[:, :, 1, 2])
    assert float(s["ess"][1, 2]) == float(single["ess"])


def test_codes_path_equals_values_path():
    rng = np.random.default_rng(6)
    codes = rng.integers(0, 3, size=(3, 300, 5)).astype(np.int8)
    table = np.column_stack([np.zeros(5), rng.uniform(0, 1, 5), np.ones(5)])
    table[4, 1] = 1.0  # a hard edge: codes 1 and 2 are the same value
    values = np.take_along_axis(table[None, None], codes[..., None].astype(np.int64), -1)[..., 0]
    got = summarize_codes(codes, table)
    ref = summary(values)
    np.testing.assert_allclose(got[:, 0], ref["rhat"])
    np.testing.assert_allclose(got[:, 1], ref["ess"])
    np.testing.assert_allclose(got[:, 2], ref["mcse"])


def test_inverse_normal_cdf():
    p = np.concatenate([np.logspace(-12, -1, 200), np.linspace(0.05, 0.95, 301)])
    p = np.concatenate([p, 1 - p])
    got = np.array([normal_quantile(v) for v in p])
    np.testing.assert_array_equal(got, ndtri(p))  # scipy.special.ndtri itself, from numba


@pytest.mark.parametrize(
    ("draws", "match"),
    [
        (np.zeros(10), "shape"),
        (np.zeros((0, 5)), "at least one chain"),
        (np.array([[1.0, np.nan, 2.0, 3.0]]), "finite"),
        (np.array([["a", "b"]]), "numeric"),
    ],
)
def test_bad_draws(draws, match):
    with pytest.raises(InvalidInputError, match=match):
        summary(draws)
