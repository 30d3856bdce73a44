"""The six influence factors of paper section III, their domains, and validated decision records.

A record is one tower observation: the factor values (any may be missing) and, in a decision table, its
state D: "abnormal" (B1, high-risk operation) or "normal" (B2, low-risk operation). Records come in as
plain mappings (CSV rows, database rows) and are validated here with messages that name the row and factor.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np


class RiskInputError(ValueError):
    """Records or a model that cannot be used; `problems` holds one message per offending item."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("; ".join(problems))


@dataclass(frozen=True)
class Factor:
    """One influence factor: continuous within [low, high], or ordinal with named levels."""

    name: str
    description: str
    low: float = 0.0
    high: float = math.inf
    levels: tuple[str, ...] = ()

    @property
    def ordinal(self) -> bool:
        return bool(self.levels)


HAZARD_LEVELS = ("I", "II", "III", "IV")

FACTORS: tuple[Factor, ...] = (
    Factor("abnormal_freq_per_year", "IF1 abnormal-operation frequency, events per year"),
    Factor("slope_deg", "IF2 slope of the tower site, degrees", high=90.0),
    Factor("residential_km", "IF3 distance to the nearest residential area, km"),
    Factor("river_km", "IF4 distance to the nearest river, km"),
    Factor("footing_tilt_permille", "IF5 footing inclination, per mille (mm per m)", high=1000.0),
    Factor("hazard_level", "IF6 external-damage hazard level, I (lowest) to IV", levels=HAZARD_LEVELS),
)
FACTOR_NAMES: tuple[str, ...] = tuple(f.name for f in FACTORS)

ABNORMAL, NORMAL = "abnormal", "normal"
_STATES = {
    "abnormal": True,
    "high-risk": True,
    "high": True,
    "1": True,
    "normal": False,
    "low-risk": False,
    "low": False,
    "0": False,
}
_ROMAN = {"I": 0, "II": 1, "III": 2, "IV": 3, "1": 0, "2": 1, "3": 2, "4": 3}


@dataclass(frozen=True)
class Record:
    """One validated observation: factor values in FACTORS order (NaN = missing; the hazard level is its
    index 0..3), the tower id if given, and the state (True = abnormal) for decision-table rows."""

    values: tuple[float, ...]
    tower_id: str | None = None
    abnormal: bool | None = None


def _blank(value: Any) -> bool:
    return (
        value is None
        or (isinstance(value, str) and not value.strip())
        or (isinstance(value, float) and math.isnan(value))
    )


def _hazard(value: Any) -> int:
    text = str(value).strip().upper().replace("LEVEL", "").strip()
    if text not in _ROMAN:
        raise ValueError(f"must be one of {', '.join(HAZARD_LEVELS)} (or 1-4), got {value!r}")
    return _ROMAN[text]


def _continuous(factor: Factor, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"must be finite, got {value!r}")
    if not factor.low <= x <= factor.high:
        raise ValueError(f"must be in [{factor.low:g}, {factor.high:g}], got {x:g}")
    return x


def parse_state(value: Any) -> bool:
    """Decision attribute D: abnormal / high-risk (True) or normal / low-risk (False)."""
    text = str(value).strip().lower()
    if text not in _STATES:
        raise ValueError(f"must be 'abnormal' or 'normal', got {value!r}")
    return _STATES[text]


def parse_records(rows: Iterable[Mapping[str, Any]], *, with_state: bool, first_row: int = 1) -> list[Record]:
    """Validate rows keyed by factor name (plus `tower_id`, and `state` when `with_state`).

    A blank or None factor value is missing; every problem found is reported, each naming its row (counted
    from `first_row`, e.g. 2 for the first data line of a CSV file) and factor."""
    problems: list[str] = []
    records: list[Record] = []
    for r, row in enumerate(rows, first_row):
        where = f"row {r}" + (f" (tower '{row['tower_id']}')" if not _blank(row.get("tower_id")) else "")
        values: list[float] = []
        for factor in FACTORS:
            raw = row.get(factor.name)
            if _blank(raw):
                values.append(math.nan)
                continue
            try:
                values.append(float(_hazard(raw)) if factor.ordinal else _continuous(factor, raw))
            except ValueError as exc:
                problems.append(f"{where}: {factor.name} {exc}")
                values.append(math.nan)
        state = None
        if with_state:
            try:
                state = parse_state(row.get("state"))
            except ValueError as exc:
                problems.append(f"{where}: state {exc}")
        tid = None if _blank(row.get("tower_id")) else str(row["tower_id"]).strip()
        records.append(Record(tuple(values), tid, state))
    if problems:
        raise RiskInputError(problems)
    return records


def as_records(rows: Iterable[Mapping[str, Any] | Record], *, with_state: bool) -> list[Record]:
    """Validate rows given as mappings or `Record`s (a `Record` is re-checked through its mapping form)."""
    return parse_records(
        [record_to_row(r) if isinstance(r, Record) else r for r in rows], with_state=with_state
    )


def matrix(records: Iterable[Record]) -> np.ndarray:
    """Factor values as an (N, 6) float array, NaN where missing."""
    rows = [r.values for r in records]
    return np.array(rows, dtype=float).reshape(len(rows), len(FACTORS))


def record_to_row(record: Record) -> dict[str, Any]:
    """The mapping form of a record (hazard level as its roman numeral, missing as None)."""
    row: dict[str, Any] = {"tower_id": record.tower_id}
    for factor, v in zip(FACTORS, record.values, strict=True):
        if math.isnan(v):
            row[factor.name] = None
        else:
            row[factor.name] = factor.levels[int(v)] if factor.ordinal else v
    if record.abnormal is not None:
        row["state"] = ABNORMAL if record.abnormal else NORMAL
    return row
