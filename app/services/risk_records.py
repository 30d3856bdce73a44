"""Risk records (create, list, delete, import a line's decision table from CSV), assessments and
trained models (list, show)."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime

from pydantic import ValidationError
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.errors import InvalidInput
from app.models import RiskAssessment, RiskModel, RiskRecord, Tower
from app.schemas.risk import RiskRecordCreate
from app.services import crud, tower_import
from app.services import lines as line_service

MAX_RECORDS = 1_000_000


def create_record(session: Session, data: RiskRecordCreate) -> RiskRecord:
    crud.require_ref(session, Tower, data.tower_id, "tower_id", "tower")
    record = RiskRecord(**data.model_dump())
    session.add(record)
    crud.flush(session, "the risk record could not be stored")
    return record


def list_records(
    session: Session, offset: int, limit: int, tower_id: int | None, line_id: int | None, state: str | None
) -> tuple[Sequence[RiskRecord], int]:
    stmt = select(RiskRecord).order_by(RiskRecord.id)
    if tower_id is not None:
        stmt = stmt.where(RiskRecord.tower_id == tower_id)
    if line_id is not None:
        stmt = stmt.join(Tower, Tower.id == RiskRecord.tower_id).where(Tower.line_id == line_id)
    if state is not None:
        stmt = stmt.where(RiskRecord.state == state)
    return crud.page(session, stmt, offset, limit)


def get_record(session: Session, record_id: int) -> RiskRecord:
    return crud.get_or_404(session, RiskRecord, record_id, "risk record")


def delete_record(session: Session, record_id: int) -> None:
    crud.delete(session, get_record(session, record_id), f"risk record {record_id}")


def _tower_number(text: str) -> int:
    """A tower-number cell as a number, -1 (no tower) when it is none: `²` is a digit that int() refuses,
    and int() refuses strings of over 4,300 digits."""
    return int(text) if text.isdecimal() and len(text) <= 9 else -1


def import_records(session: Session, line_id: int, raw: bytes) -> int:
    """A CSV decision table for a line: a `tower` (or `tower_id`, as `planner.risk.io` writes it) column,
    the tower's number on the line; the factor
    columns, `state`, and `observed_on` (default: today, UTC). All rows are checked, then written in one
    transaction."""
    line_service.get_line(session, line_id)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InvalidInput(f"file: not UTF-8 text ({exc.reason} at byte {exc.start})", "file") from None
    header, rows = tower_import.csv_rows(text)
    column = next((c for c in ("tower", "tower_id") if c in header), None)
    if column is None:
        raise InvalidInput(f"file: CSV header lacks tower (its number on the line), got {header}", "file")
    if len(rows) > MAX_RECORDS:
        raise InvalidInput(f"file: {len(rows)} rows, at most {MAX_RECORDS} in one import", "file")
    towers = {t.number: t.id for t in line_service.line_towers(session, line_id)}
    today = datetime.now(UTC).date().isoformat()
    problems: list[str] = []
    records: list[RiskRecordCreate] = []
    for k, fields in rows:
        number = fields.pop(column)
        tower_id = towers.get(_tower_number(number))
        if tower_id is None:
            problems.append(f"line {k}: tower: line {line_id} has no tower number {number!r}")
            continue
        values = {key: v for key, v in fields.items() if v != ""}
        values.setdefault("observed_on", today)
        try:
            records.append(RiskRecordCreate.model_validate({**values, "tower_id": tower_id}))
        except ValidationError as exc:
            problems += [f"line {k}: {'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors()]
    if problems:
        raise InvalidInput(
            f"file: {len(problems)} problem(s): " + "; ".join(problems[:5]), "file", problems[:50]
        )
    if not records:
        raise InvalidInput("file: no records in it", "file")
    session.add_all([RiskRecord(**r.model_dump()) for r in records])
    crud.flush(session, "the risk records could not be stored")
    return len(records)


def list_assessments(
    session: Session, offset: int, limit: int, tower_id: int | None, line_id: int | None, version: str | None
) -> tuple[Sequence[RiskAssessment], int]:
    stmt = select(RiskAssessment).order_by(RiskAssessment.id.desc())
    if tower_id is not None:
        stmt = stmt.where(RiskAssessment.tower_id == tower_id)
    if line_id is not None:
        stmt = stmt.join(Tower, Tower.id == RiskAssessment.tower_id).where(Tower.line_id == line_id)
    if version is not None:
        stmt = stmt.where(RiskAssessment.model_version == version)
    return crud.page(session, stmt, offset, limit)


def list_models(session: Session, offset: int, limit: int) -> tuple[Sequence[RiskModel], int]:
    return crud.page(session, select(RiskModel).order_by(RiskModel.id.desc()), offset, limit)


def get_model(session: Session, model_id: int) -> RiskModel:
    return crud.get_or_404(session, RiskModel, model_id, "risk model")
