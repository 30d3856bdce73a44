"""Cross-validation metrics, CSV/JSON edges and the synthetic generator of the risk model."""

from __future__ import annotations

import pytest

from planner.risk import RiskInputError, RiskModel, assess, cross_validate
from planner.risk.factors import Record
from planner.risk.io import format_model, format_table, parse_model, parse_table
from planner.risk.synthetic import PAPER_ABNORMAL, PAPER_RECORDS, synthetic_records


def test_synthetic_table_has_the_papers_shape(synthetic_table: list[Record]) -> None:
    """372 records, 189 abnormal, ids labelled synthetic, reproducible from the seed."""
    assert len(synthetic_table) == PAPER_RECORDS == 372
    assert sum(r.abnormal is True for r in synthetic_table) == PAPER_ABNORMAL == 189
    assert all(r.tower_id and r.tower_id.startswith("SYN-") for r in synthetic_table)
    assert synthetic_records(seed=0) == synthetic_table != synthetic_records(seed=1)


def test_cross_validation_metrics(synthetic_model: RiskModel) -> None:
    """Stratified CV gives sensible metrics on the synthetic table and a reliability table of all records."""
    m = synthetic_model.metrics["cross_validation"]
    assert m["folds"] == 5 and m["records"] == 372
    assert m["roc_auc"] > 0.8 and m["accuracy"] > 0.7
    assert 0 < m["brier"] < 0.25 and 0 < m["log_loss"] < 0.69
    assert sum(row["count"] for row in m["reliability"]) == 372
    for row in m["reliability"]:
        assert row["p_from"] <= row["mean_predicted"] <= row["p_to"]


def test_too_many_folds_is_a_clear_error(synthetic_table: list[Record]) -> None:
    """More folds than records of the rarer state is refused with the limit in the message."""
    small = synthetic_table[:6]
    with pytest.raises(RiskInputError, match="folds"):
        cross_validate(small, folds=5)


def test_assess_on_a_new_table(synthetic_model: RiskModel) -> None:
    """A saved model can be assessed on another season's table; counts and metrics come back."""
    m = assess(synthetic_model, synthetic_records(200, 100, seed=9))
    assert m["class_counts"] == {"normal": 100, "abnormal": 100}
    assert m["roc_auc"] > 0.8


def test_csv_round_trip_keeps_records_and_blanks() -> None:
    """format_table then parse_table gives back the records (4 decimals), blanks staying missing."""
    recs = synthetic_records(30, 12, seed=2, missing_fraction=0.3)
    again = parse_table(format_table(recs))
    assert [r.tower_id for r in again] == [r.tower_id for r in recs]
    assert [r.abnormal for r in again] == [r.abnormal for r in recs]
    for a, b in zip(again, recs, strict=True):
        assert a.values == pytest.approx(b.values, abs=1e-4, nan_ok=True)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("", "empty file"),
        ("tower_id,slope_deg,state\nA,3,normal\n", "missing column 'abnormal_freq_per_year'"),
        (
            "tower_id,abnormal_freq_per_year,slope_deg,residential_km,river_km,footing_tilt_permille,"
            "hazard_level,state,colour\n",
            "unknown column 'colour'",
        ),
        (
            "abnormal_freq_per_year,slope_deg,residential_km,river_km,footing_tilt_permille,hazard_level,state\n"
            "1,2,3,4,5,I,normal\n1,x,3,4,5,I,normal\n",
            "row 3: slope_deg must be a number",
        ),
    ],
)
def test_bad_csv_is_named(text: str, needle: str) -> None:
    """Header problems and bad cells name the file, column or row."""
    with pytest.raises(RiskInputError) as err:
        parse_table(text, name="t.csv")
    assert needle in str(err.value) and "t.csv" in str(err.value)


def test_model_file_round_trip_and_rejection(synthetic_model: RiskModel) -> None:
    """The JSON file form reloads to the same model; other JSON is refused naming the file."""
    assert parse_model(format_model(synthetic_model)).to_dict() == synthetic_model.to_dict()
    with pytest.raises(RiskInputError, match=r"m\.json: not a risk model"):
        parse_model('{"format": "pickle"}', "m.json")
    with pytest.raises(RiskInputError, match="not valid JSON"):
        parse_model("{", "m.json")
