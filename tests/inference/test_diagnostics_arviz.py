"""R-hat, bulk ESS and MCSE of prsr.inference.diagnostics against ArviZ (the reference
implementation of Vehtari et al. 2021), on chains that mix well, slowly and not at all."""

from __future__ import annotations

import numpy as np
import pytest

from prsr.inference.diagnostics import summarize_codes, summary

az = pytest.importorskip("arviz")  # a dev dependency (pyproject [dev], constraints.txt)


def _arviz(x):
    ds = az.convert_to_dataset(np.asarray(x, dtype=np.float64))
    return {
        "rhat": az.rhat(ds, method="rank")["x"].values,
        "ess": az.ess(ds, method="bulk")["x"].values,
        "mcse": az.mcse(ds, method="mean")["x"].values,
    }


def _ar1(rng, chains, draws, phi, shift=0.0):
    x = np.zeros((chains, draws, len(phi)))
    x[:, 0] = rng.normal(size=(chains, len(phi)))
    for t in range(1, draws):
        x[:, t] = phi * x[:, t - 1] + rng.normal(size=(chains, len(phi)))
    x[0] += shift  # one chain elsewhere: R-hat well above 1
    return x


def _assert_matches(ours, ref):
    np.testing.assert_allclose(ours["rhat"], ref["rhat"], rtol=1e-12)
    np.testing.assert_allclose(ours["ess"], ref["ess"], rtol=1e-10)
    np.testing.assert_allclose(ours["mcse"], ref["mcse"], rtol=1e-10)


@pytest.mark.parametrize(
    ("chains", "draws", "shift"),
    [(4, 1000, 0.0), (4, 1001, 0.0), (2, 300, 0.0), (4, 500, 1.5), (8, 64, 0.0)],
)
def test_float_draws_match_arviz(rng, chains, draws, shift):
    x = _ar1(rng, chains, draws, np.array([0.0, 0.5, 0.9, 0.99, -0.3]), shift)
    ref = _arviz(x)
    assert np.all(np.isfinite(ref["rhat"]))
    _assert_matches(summary(x), ref)
    if shift:
        assert ref["rhat"].max() > 1.1  # the case the diagnostics exist for


@pytest.mark.parametrize("p", [0.02, 0.3, 0.5, 0.9])
def test_binary_draws_with_ties_match_arviz(rng, p):
    # Edge indicators: two values, every draw tied with thousands of others.
    x = (rng.random((4, 800, 3)) < [p, p / 2, 1 - p]).astype(np.float64)
    _assert_matches(summary(x), _arviz(x))


def test_sampler_codes_match_arviz_of_their_values(rng):
    # The sampler's Rao-Blackwell codes (0 forced off, 1 free, 2 forced on) of 6 edges,
    # sticky like a slowly mixing chain; their values are table[q, code].
    C, D, V = 4, 600, 6
    codes = np.zeros((C, D, V), dtype=np.int8)
    codes[:, 0] = rng.integers(0, 3, size=(C, V))
    for t in range(1, D):
        move = rng.random((C, V)) < np.linspace(0.02, 0.6, V)
        codes[:, t] = np.where(move, rng.integers(0, 3, size=(C, V)), codes[:, t - 1])
    table = np.stack([np.zeros(V), rng.uniform(0.1, 0.9, V), np.ones(V)], axis=1)
    values = np.take_along_axis(np.broadcast_to(table, (C, D, V, 3)), codes[..., None], -1)[..., 0]
    got = summarize_codes(codes, table)
    ours = {"rhat": got[:, 0], "ess": got[:, 1], "mcse": got[:, 2]}
    _assert_matches(ours, _arviz(values))
