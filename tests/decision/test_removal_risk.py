"""The learned removal risk (prsr.learning.removal_risk) and its use in the recommended maker."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from prsr import Box
from prsr.decision.recommended import RecommendedDecisionMaker
from prsr.exceptions import InvalidInputError, ModelFileError
from prsr.learning.removal_risk import (
    RISK_FEATURES,
    fit_removal_risk,
    load_default_removal_risk,
    load_removal_risk,
    removal_features,
    save_removal_risk,
)
from prsr.policies import recommended
from prsr.scene.geometry import yaw_quaternion

CARTON = (0.4, 0.4, 0.4)
NO_POINTS = np.zeros((0, 3))


def col(name):
    return RISK_FEATURES.index(name)


def test_a_tower_and_a_neighbour_give_the_contacts_and_heights_by_hand():
    bottom, top = Box(CARTON, (0.0, 2.0, 0.2)), Box(CARTON, (0.0, 2.0, 0.6))
    beside = Box(CARTON, (0.41, 2.0, 0.2))  # 1 cm from the bottom box, lower than the top one
    far = Box(CARTON, (-0.9, 2.0, 0.2))
    X = removal_features([bottom, top, beside, far], NO_POINTS)
    assert X[:, col("resting_on_top")].tolist() == [1, 0, 0, 0]
    # the top box's centre lies above its neighbours': higher for the beside box only
    # (the bottom box carries it: resting, not beside)
    assert X[:, col("higher_neighbours")].tolist() == [0, 0, 1, 0]
    np.testing.assert_allclose(X[:, col("top_gap")], [0.4, 0.0, 0.4, 0.4], atol=1e-9)
    assert X[:, col("tops_above")].tolist() == [1, 0, 1, 1]
    np.testing.assert_allclose(X[:, col("height")], 0.4, atol=1e-9)
    np.testing.assert_allclose(X[:, col("bottom")], [0, 0.4, 0, 0], atol=1e-9)
    # the decision maker's numbers are columns as given, NaN when absent
    assert np.isnan(X[:, col("check_movers")]).all()
    X = removal_features([bottom, top], NO_POINTS, movers=[1.0, np.nan], expected_costs=[2, 0])
    assert X[0, col("check_movers")] == 1 and np.isnan(X[1, col("check_movers")])
    assert X[:, col("expected_cost")].tolist() == [2, 0]


def test_tilt_is_the_angle_from_upright_of_the_nearest_axis():
    flat = Box(CARTON, (0, 2, 0.2))
    yawed = Box(CARTON, (1, 2, 0.2), yaw_quaternion(0.7))  # yaw keeps it upright
    s = np.sin(np.radians(20) / 2)
    tilted = Box(CARTON, (-1, 2, 0.3), (s, 0.0, 0.0, np.cos(np.radians(20) / 2)))
    X = removal_features([flat, yawed, tilted], NO_POINTS)
    np.testing.assert_allclose(X[:, col("tilt_deg")], [0, 0, 20], atol=1e-6)


def test_unexplained_points_count_above_behind_and_beside_and_explained_ones_do_not():
    box = Box(CARTON, (0.0, 2.0, 0.2))
    other = Box(CARTON, (0.0, 2.45, 0.2))  # a detected box right behind it
    rng = np.random.default_rng(0)
    above = np.column_stack([rng.uniform(-0.1, 0.1, 30), rng.uniform(1.9, 2.1, 30),
                             np.full(30, 0.55)])  # fmt: skip
    beside = np.column_stack([np.full(20, 0.25), rng.uniform(1.9, 2.1, 20),
                              rng.uniform(0.2, 0.4, 20)])  # fmt: skip
    inside_other = np.column_stack([rng.uniform(-0.1, 0.1, 50), np.full(50, 2.26),
                                    rng.uniform(0.1, 0.3, 50)])  # fmt: skip
    X = removal_features([box], np.vstack([above, beside]))
    np.testing.assert_allclose(X[0, col("log_points_above")], np.log1p(30))
    np.testing.assert_allclose(X[0, col("log_points_beside")], np.log1p(20))
    assert X[0, col("log_points_behind")] == 0
    # the same points behind count as unexplained without the other box, not with it
    alone = removal_features([box], inside_other)
    assert alone[0, col("log_points_behind")] == pytest.approx(np.log1p(50))
    both = removal_features([box, other], inside_other)
    assert both[0, col("log_points_behind")] == 0


def test_bad_inputs_name_the_argument():
    box = Box(CARTON, (0.0, 2.0, 0.2))
    with pytest.raises(InvalidInputError, match=r"movers must hold one number per box \(1\)"):
        removal_features([box], NO_POINTS, movers=[1, 2])
    with pytest.raises(InvalidInputError, match="X must be"):
        fit_removal_risk(np.zeros((5, 3)), np.zeros(5))
    with pytest.raises(InvalidInputError, match="non-negative moved counts"):
        fit_removal_risk(np.zeros((5, len(RISK_FEATURES))), -np.ones(5))


def _synthetic(n=2000, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(0, 1, (n, len(RISK_FEATURES)))
    rate = np.exp(3 * X[:, col("resting_on_top")] - 2)
    return X, rng.poisson(rate).astype(float), rate


def test_the_fit_recovers_a_known_poisson_rate_and_is_reproducible(tmp_path):
    X, y, _ = _synthetic()
    model = fit_removal_risk(X, y, random_state=0)
    Xt, _, true = _synthetic(500, seed=1)
    pred = model.predict(Xt)
    # a Poisson rate from one feature among 16: the fit follows it, a fit to the same
    # counts shuffled (no relation left) does not
    shuffled = fit_removal_risk(X, np.random.default_rng(2).permutation(y), random_state=0)
    assert np.corrcoef(pred, true)[0, 1] > 0.85
    assert abs(np.corrcoef(shuffled.predict(Xt), true)[0, 1]) < 0.3
    assert abs(pred.mean() - true.mean()) < 0.1 * true.mean()
    np.testing.assert_array_equal(fit_removal_risk(X, y, random_state=0).predict(Xt), pred)
    path = tmp_path / "risk.skops"
    save_removal_risk(model, path, metadata={"rows": len(y)})
    np.testing.assert_array_equal(load_removal_risk(str(path)).predict(Xt), pred)


def test_a_file_that_is_not_a_removal_risk_is_refused(tmp_path):
    import skops.io as sio

    wrong = tmp_path / "wrong.skops"
    sio.dump({"format": "something else"}, wrong)
    with pytest.raises(ModelFileError, match="not a prsr removal risk file"):
        load_removal_risk(str(wrong))
    other = tmp_path / "other.skops"
    sio.dump({"format": "prsr.RemovalRisk", "features": ["a"], "model": None}, other)
    with pytest.raises(ModelFileError, match="fitted on other features"):
        load_removal_risk(str(other))
    junk = tmp_path / "junk.skops"
    with zipfile.ZipFile(junk, "w") as z:
        z.writestr("x", "y")
    with pytest.raises(ModelFileError, match="not a readable removal risk file"):
        load_removal_risk(str(junk))
    with pytest.raises(ModelFileError, match=r"No removal risk file at .* Fit one with"):
        load_removal_risk(str(tmp_path / "missing.skops"))


class _Check:
    def __init__(self, movers):
        self.movers = dict(movers)

    def __call__(self, boxes, candidates, *, random_state=None):
        return [self.movers.get(int(c), 0) for c in candidates]


class _RiskOf:
    """A risk model that reads one feature column (what the maker must then minimise)."""

    def __init__(self, name, sign=1.0):
        self.k, self.sign, self.seen = col(name), sign, []

    def predict(self, X):
        self.seen.append(np.array(X))
        return self.sign * X[:, self.k]


def test_the_maker_chooses_the_tested_candidate_of_least_risk():
    row = [Box(CARTON, (-0.9 + 0.45 * k, 2.0, 0.2)) for k in range(4)]
    P = np.zeros((4, 4))
    check = _Check({0: 3, 1: 0, 2: 1, 3: 0})
    # a risk that is the check's movers: 1 and 3 tie at 0, the check itself decides
    maker = RecommendedDecisionMaker(
        removal_check=check, risk_model=_RiskOf("check_movers"), physics_candidates=4
    )
    d = maker.decide(P, row)
    assert d.action in (1, 3) and d.removal_risk.tolist() == [3, 0, 1, 0]
    # a risk that prefers the box furthest from the side walls (only what it says counts)
    far = RecommendedDecisionMaker(
        removal_check=check,
        risk_model=_RiskOf("wall_distance", -1.0),
        physics_candidates=2,
        tie_tolerance=0.0,
    )
    d = far.decide(P, row)
    tested = np.flatnonzero(np.isfinite(d.removal_risk))
    assert len(tested) == 2 and d.action == tested[np.argmin(d.removal_risk[tested])]
    assert np.isnan(d.removal_risk).sum() == 2
    # without a risk model, no risk
    assert RecommendedDecisionMaker(removal_check=check).decide(P, row).removal_risk is None


def test_a_risk_model_needs_the_check_and_a_predict():
    with pytest.raises(InvalidInputError, match="Pass both, or neither"):
        RecommendedDecisionMaker(risk_model=_RiskOf("top_gap"))
    with pytest.raises(InvalidInputError, match="risk_model must be a fitted removal risk"):
        RecommendedDecisionMaker(removal_check=_Check({}), risk_model="model.skops")
    with pytest.raises(InvalidInputError, match="risk=True reads the physics check"):
        recommended(risk=True, physics=False)
    with pytest.raises(InvalidInputError, match="risk must be True or False"):
        recommended(risk="yes")


def test_the_shipped_risk_loads_and_rates_a_loaded_box_above_a_free_one():
    model = load_default_removal_risk()
    maker = recommended(risk=True)
    assert maker.risk_model is model and maker.height_candidates == 5
    # a box carrying another against the free top box of the tower
    bottom, top = Box(CARTON, (0.0, 2.0, 0.2)), Box(CARTON, (0.0, 2.0, 0.6))
    X = removal_features([bottom, top], NO_POINTS, expected_costs=[1, 0], unseen=[0, 0],
                         movers=[1, 0])  # fmt: skip
    risk = model.predict(X)
    assert np.all(np.isfinite(risk)) and np.all(risk >= 0)
    assert risk[0] > risk[1]
    d = maker.decide([[0, 0.9], [0, 0]], [bottom, top], random_state=0)
    assert d.action == 1


def test_a_risk_threshold_takes_the_highest_safe_candidate_else_the_least_risk():
    heights = [0.3, 0.5, 0.7, 0.4]
    boxes = [Box((0.4, 0.4, h), (-0.9 + 0.45 * k, 2.0, h / 2)) for k, h in enumerate(heights)]
    P = np.zeros((4, 4))
    check = _Check({0: 0.0, 1: 0.02, 2: 0.5, 3: 0.01})

    def choice(threshold):
        maker = RecommendedDecisionMaker(
            removal_check=check,
            risk_model=_RiskOf("check_movers"),
            physics_candidates=4,
            tie_tolerance=0.0,
            risk_threshold=threshold,
        )
        return maker.decide(P, boxes).action

    assert choice(0.0) == 0  # the least risk
    assert choice(0.015) == 3  # 0 and 3 are safe: 3 is higher
    assert choice(0.03) == 1  # 0, 1 and 3: 1 is the highest of them (2 is higher, unsafe)
    assert choice(1.0) == 2  # all safe: the highest
    with pytest.raises(InvalidInputError, match="risk_threshold must be a finite number >= 0"):
        RecommendedDecisionMaker(removal_check=check, risk_model=_RiskOf("top_gap"),
                                 risk_threshold=-1)  # fmt: skip


def test_the_candidates_are_the_lowest_costs_ties_to_the_highest_then_the_highest_boxes():
    from prsr.decision.recommended import removal_candidates

    heights = [1.0, 0.2, 0.6, 1.4]
    boxes = [Box((0.4, 0.4, 0.4), (-0.9 + 0.45 * k, 2.0, z)) for k, z in enumerate(heights)]
    costs = np.array([0.5, 0.0, 0.0, 2.0])
    # boxes 1 and 2 tie at cost 0: the higher (2) first; then the highest box (3)
    assert removal_candidates(costs, boxes, 2).tolist() == [2, 1]
    assert removal_candidates(costs, boxes, 2, 1).tolist() == [2, 1, 3]
    # a highest box already among the lowest costs is not tested twice
    assert removal_candidates(costs, boxes, 3, 2).tolist() == [2, 1, 0, 3]
