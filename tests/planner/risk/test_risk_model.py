"""The naive Bayes risk model: eq. 1 with the corrected denominator, missing factors, ordering, bounds."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import spearmanr

from planner.risk import FACTORS, RiskInputError, RiskModel, TrainConfig, fit, score
from planner.risk.factors import matrix
from planner.risk.synthetic import RISK_DIRECTION, synthetic_records, true_p_high

# one threshold per continuous factor: two intervals each, low and high
THRESHOLDS = {
    "abnormal_freq_per_year": [1.0],
    "slope_deg": [10.0],
    "residential_km": [1.0],
    "river_km": [1.0],
    "footing_tilt_permille": [2.0],
}
COLS = (
    "abnormal_freq_per_year",
    "slope_deg",
    "residential_km",
    "river_km",
    "footing_tilt_permille",
    "hazard_level",
    "state",
)
HAND_TABLE = [
    dict(zip(COLS, row, strict=True))
    for row in [
        (2.0, 20.0, 0.5, 0.5, 3.0, "IV", "abnormal"),
        (2.0, 5.0, 0.5, 2.0, 3.0, "III", "abnormal"),
        (0.5, 20.0, 2.0, 0.5, 1.0, "IV", "abnormal"),
        (0.5, 5.0, 2.0, 2.0, 1.0, "I", "normal"),
        (2.0, 5.0, 2.0, 0.5, None, "II", "normal"),  # footing inclination not recorded
    ]
]
# residential distance missing for this tower
HAND_TOWER = {
    "tower_id": "T",
    "abnormal_freq_per_year": 1.5,
    "slope_deg": 12.0,
    "residential_km": "",
    "river_km": 0.8,
    "footing_tilt_permille": 2.5,
    "hazard_level": "IV",
}


def hand_p_high() -> Fraction:
    """Eq. 1 by hand, Laplace alpha = 1, the missing factor left out of both products."""
    f = Fraction
    # P(B1) = 3/5; freq high 2/3 -> 3/5; slope high 2/3 -> 3/5; river low 2/3 -> 3/5; tilt high 2/3 -> 3/5;
    # hazard IV 2/3 of 4 levels -> 3/7
    b1 = f(3, 5) * f(3, 5) * f(3, 5) * f(3, 5) * f(3, 5) * f(3, 7)
    # P(B2) = 2/5; freq high 1/2 -> 2/4; slope high 0/2 -> 1/4; river low 1/2 -> 2/4;
    # tilt high 0 of the 1 normal record that has it -> 1/3; hazard IV 0/2 of 4 levels -> 1/6
    b2 = f(2, 5) * f(2, 4) * f(1, 4) * f(2, 4) * f(1, 3) * f(1, 6)
    return b1 / (b1 + b2)


def test_corrected_formula_matches_hand_computation() -> None:
    """P_H of one tower equals eq. 1 computed by hand with P(IF_i|B2) in the second denominator term."""
    model = fit(HAND_TABLE, TrainConfig(thresholds=THRESHOLDS, alpha=1.0))
    [s] = score(model, [HAND_TOWER])
    assert s.tower_id == "T"
    assert s.p_high == pytest.approx(float(hand_p_high()), rel=1e-12)


def test_printed_formula_would_collapse_to_the_prior() -> None:
    """The paper's printed denominator (P(IF_i|B1) twice) gives P(B1) for every tower; ours does not."""
    model = fit(HAND_TABLE, TrainConfig(thresholds=THRESHOLDS))
    [s] = score(model, [HAND_TOWER])
    prior = math.exp(model.log_prior[1])
    assert prior == pytest.approx(3 / 5)
    assert abs(s.p_high - prior) > 0.3


def test_missing_factor_is_left_out_not_zero() -> None:
    """A blank factor drops out of the product; reading it as 0 gives a different P_H."""
    model = fit(HAND_TABLE, TrainConfig(thresholds=THRESHOLDS))
    as_zero = {**HAND_TOWER, "residential_km": 0.0}
    [missing], [zero] = score(model, [HAND_TOWER]), score(model, [as_zero])
    ll = model.log_likelihood[2]  # residential_km, interval "< 1" holds 0.0
    ratio = math.exp(ll[1, 0] - ll[0, 0])
    odds_missing = missing.p_high / (1 - missing.p_high)
    assert zero.p_high / (1 - zero.p_high) == pytest.approx(odds_missing * ratio)
    assert zero.p_high != pytest.approx(missing.p_high)


def test_all_factors_missing_gives_the_prior() -> None:
    """With no factor known, P_H is the historical abnormal rate P(B1)."""
    model = fit(HAND_TABLE, TrainConfig(thresholds=THRESHOLDS))
    [s] = score(model, [{"tower_id": "blank"}])
    assert s.p_high == pytest.approx(3 / 5)


def test_recovers_generating_ordering(synthetic_model: RiskModel) -> None:
    """Trained on the synthetic table, P_H ranks fresh towers like the generating model's true P(B1|A)."""
    fresh = synthetic_records(2000, 1000, seed=11)
    x = matrix(fresh)
    rho = spearmanr(synthetic_model.p_high(x), true_p_high(x)).statistic
    assert rho > 0.9


def test_recovers_each_factor_direction(synthetic_model: RiskModel) -> None:
    """Per factor, the learned likelihood ratio rises across intervals in the generating model's direction."""
    for factor, lik in zip(FACTORS, synthetic_model.log_likelihood, strict=True):
        ratio = (lik[1] - lik[0]) * RISK_DIRECTION[factor.name]
        assert np.all(np.diff(ratio) > 0), factor.name


def test_missing_values_in_training_still_recover_ordering() -> None:
    """With 20 % of factor values blank in the table and the towers, the ranking still follows the truth."""
    model = fit(synthetic_records(seed=3, missing_fraction=0.2))
    fresh = synthetic_records(2000, 1000, seed=12, missing_fraction=0.2)
    x = matrix(fresh)
    assert spearmanr(model.p_high(x), true_p_high(x)).statistic > 0.85


def test_quantile_intervals_hold_similar_counts(synthetic_table: list, synthetic_model: RiskModel) -> None:
    """Learned intervals are quantiles: each of the 4 intervals holds about a quarter of the records."""
    from planner.risk.quantise import encode

    codes = encode(matrix(synthetic_table), synthetic_model.bins)
    for i, factor in enumerate(FACTORS):
        if not factor.ordinal:
            counts = np.bincount(codes[:, i], minlength=4)
            assert len(synthetic_model.bins[i]) == 3
            assert counts.min() >= 0.2 * len(synthetic_table)


def test_utility_thresholds_are_used() -> None:
    """Thresholds a utility sets become the model's intervals unchanged."""
    model = fit(HAND_TABLE, TrainConfig(thresholds={"slope_deg": [5.0, 15.0, 30.0]}))
    assert model.bins[1] == (5.0, 15.0, 30.0)
    assert model.log_likelihood[1].shape == (2, 4)


_value = {
    f.name: (
        st.sampled_from([*f.levels, None])
        if f.ordinal
        else st.one_of(st.none(), st.floats(f.low, min(f.high, 1e4), allow_nan=False))
    )
    for f in FACTORS
}


@settings(max_examples=60, deadline=None)
@given(st.fixed_dictionaries(_value))
def test_probabilities_strictly_between_zero_and_one(synthetic_model: RiskModel, row: dict) -> None:
    """Any in-domain tower, with any factors missing, gets 0 < P_H < 1 from the synthetic model."""
    [s] = score(synthetic_model, [row])
    assert 0.0 < s.p_high < 1.0


def test_model_json_round_trip(synthetic_model: RiskModel) -> None:
    """to_dict/from_dict keeps the version, metrics and every score."""
    again = RiskModel.from_dict(synthetic_model.to_dict())
    assert again.version == synthetic_model.version
    assert again.metrics == synthetic_model.metrics
    x = matrix(synthetic_records(50, 25, seed=4))
    np.testing.assert_array_equal(again.p_high(x), synthetic_model.p_high(x))


def test_version_follows_parameters() -> None:
    """Equal training gives equal versions; different data gives a different version."""
    a, b = fit(HAND_TABLE), fit(HAND_TABLE)
    c = fit([*HAND_TABLE, HAND_TABLE[0]])
    assert a.version == b.version != c.version


@pytest.mark.parametrize(
    ("rows", "needle"),
    [
        ([], "empty"),
        ([r for r in HAND_TABLE if r["state"] == "abnormal"], "only 'abnormal'"),
        ([{**HAND_TABLE[0], "slope_deg": 120}, *HAND_TABLE[1:]], "slope_deg must be in [0, 90]"),
        ([{**HAND_TABLE[0], "hazard_level": "V"}, *HAND_TABLE[1:]], "hazard_level must be one of"),
        ([{**HAND_TABLE[0], "river_km": -1}, *HAND_TABLE[1:]], "river_km must be in [0, inf]"),
        ([{**HAND_TABLE[0], "state": "broken"}, *HAND_TABLE[1:]], "state must be 'abnormal' or 'normal'"),
        ([{**r, "slope_deg": None} for r in HAND_TABLE], "factor 'slope_deg' has no value"),
    ],
)
def test_bad_tables_are_rejected_with_a_clear_message(rows: list, needle: str) -> None:
    """Empty tables, one class only, out-of-domain factors and bad states are named in the error."""
    with pytest.raises(RiskInputError) as err:
        fit(rows)
    assert needle in str(err.value)


def test_bad_thresholds_are_rejected() -> None:
    """Non-increasing thresholds and thresholds for the ordinal factor are refused, naming the factor."""
    with pytest.raises(RiskInputError, match="slope_deg"):
        fit(HAND_TABLE, TrainConfig(thresholds={"slope_deg": [10.0, 5.0]}))
    with pytest.raises(RiskInputError, match="hazard_level"):
        fit(HAND_TABLE, TrainConfig(thresholds={"hazard_level": [1.0]}))


def test_score_rejects_out_of_domain_tower() -> None:
    """Scoring a tower whose factor is outside its domain names the tower and the factor."""
    model = fit(HAND_TABLE)
    with pytest.raises(RiskInputError, match=r"tower 'T'.*footing_tilt_permille"):
        score(model, [{**HAND_TOWER, "footing_tilt_permille": "steep"}])
