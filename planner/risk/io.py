"""The file edge of the risk model: decision tables and tower factor tables as CSV, models as JSON.

CSV header (a row per record; column order free; blank cell = factor missing):

    tower_id,abnormal_freq_per_year,slope_deg,residential_km,river_km,footing_tilt_permille,hazard_level,state

`tower_id` is optional, `state` ("abnormal"/"normal", also "high-risk"/"low-risk") is required in a
decision table and ignored in a towers table, `hazard_level` is I, II, III or IV. `parse_*` take text,
`read_*` a path.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from planner.risk.factors import FACTOR_NAMES, FACTORS, Record, RiskInputError, parse_records
from planner.risk.model import RiskModel

COLUMNS = ("tower_id", *FACTOR_NAMES, "state")


def parse_table(text: str, *, with_state: bool = True, name: str = "table") -> list[Record]:
    """Records of a CSV decision table (or towers table when `with_state` is False)."""
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in (reader.fieldnames or [])]
    if not header:
        raise RiskInputError([f"{name}: empty file: expected a header line {','.join(COLUMNS)}"])
    reader.fieldnames = header
    unknown = [h for h in header if h not in COLUMNS]
    missing = [c for c in FACTOR_NAMES if c not in header]
    if with_state and "state" not in header:
        missing.append("state")
    problems = [f"{name}: unknown column '{h}' (expected {', '.join(COLUMNS)})" for h in unknown]
    problems += [f"{name}: missing column '{c}'" for c in missing]
    if problems:
        raise RiskInputError(problems)
    try:
        return parse_records(list(reader), with_state=with_state, first_row=2)
    except RiskInputError as exc:
        raise RiskInputError([f"{name}: {p}" for p in exc.problems]) from None


def read_table(path: str | Path, *, with_state: bool = True) -> list[Record]:
    return parse_table(Path(path).read_text(encoding="utf-8"), with_state=with_state, name=str(path))


def format_table(records: Sequence[Record]) -> str:
    """CSV text of records, the header above; floats to 4 decimals, blank where missing."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    with_state = any(r.abnormal is not None for r in records)
    writer.writerow(COLUMNS if with_state else COLUMNS[:-1])
    for r in records:
        cells: list[Any] = [r.tower_id or ""]
        for factor, v in zip(FACTORS, r.values, strict=True):
            cells.append("" if math.isnan(v) else factor.levels[int(v)] if factor.ordinal else f"{v:.4f}")
        if with_state:
            cells.append("" if r.abnormal is None else "abnormal" if r.abnormal else "normal")
        writer.writerow(cells)
    return out.getvalue()


def parse_model(text: str, name: str = "model") -> RiskModel:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise RiskInputError([f"{name}: not valid JSON: {exc}"]) from None
    try:
        return RiskModel.from_dict(data)
    except RiskInputError as exc:
        raise RiskInputError([f"{name}: {p}" for p in exc.problems]) from None


def read_model(path: str | Path) -> RiskModel:
    return parse_model(Path(path).read_text(encoding="utf-8"), str(path))


def format_model(model: RiskModel) -> str:
    return json.dumps(model.to_dict(), indent=2) + "\n"
