"""prsr.learning.calibration: the reliability curve is scikit-learn's, the ECE follows it."""

import numpy as np
import pytest
from sklearn.calibration import calibration_curve

from prsr.learning.calibration import expected_calibration_error, reliability_curve


def _by_hand(y, p, n_bins):
    """Per-bin means by brute force: bin b holds b/n < p <= (b+1)/n (bin 0 from 0)."""
    mean_p, freq, count = [], [], []
    for b in range(n_bins):
        lo, hi = b / n_bins, (b + 1) / n_bins
        inside = (p > lo) & (p <= hi) if b else (p >= lo) & (p <= hi)
        count.append(int(inside.sum()))
        mean_p.append(p[inside].mean() if inside.any() else np.nan)
        freq.append(y[inside].mean() if inside.any() else np.nan)
    return np.array(mean_p), np.array(freq), np.array(count)


@pytest.mark.parametrize("n_bins", [5, 10])
def test_reliability_curve_matches_brute_force_and_sklearn(n_bins):
    rng = np.random.default_rng(0)
    p = np.r_[rng.uniform(size=300), 0.0, 1.0, 0.2, 0.5]  # edges included
    y = rng.uniform(size=p.size) < p
    curve = reliability_curve(y, p, n_bins)
    mean_p, freq, count = _by_hand(y.astype(float), p, n_bins)
    assert curve["count"].tolist() == count.tolist()
    np.testing.assert_allclose(curve["mean_predicted"], mean_p, rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(curve["frequency"], freq, rtol=1e-12, equal_nan=True)
    prob_true, prob_pred = calibration_curve(y, p, n_bins=n_bins)
    seen = curve["count"] > 0
    np.testing.assert_array_equal(curve["frequency"][seen], prob_true)
    np.testing.assert_array_equal(curve["mean_predicted"][seen], prob_pred)


def test_ece_is_the_count_weighted_gap_of_the_curve():
    rng = np.random.default_rng(1)
    p = rng.uniform(size=200)
    y = rng.uniform(size=200) < p**2  # over-confident
    mean_p, freq, count = _by_hand(y.astype(float), p, 10)
    seen = count > 0
    expected = np.sum(count[seen] / count.sum() * np.abs(freq[seen] - mean_p[seen]))
    assert expected_calibration_error(y, p) == pytest.approx(expected, rel=1e-12)
    assert expected_calibration_error(y, p) > 0.05
    assert np.isnan(expected_calibration_error([], []))
