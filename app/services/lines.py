"""Lines and towers: create, list with filters, change, delete; latest risk per tower."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.errors import InvalidInput
from app.models import Line, RiskAssessment, Tower
from app.schemas.line import LineCreate, LineUpdate, TowerCreate, TowerUpdate
from app.services import crud


def create_line(session: Session, data: LineCreate) -> Line:
    line = Line(**data.model_dump())
    session.add(line)
    crud.flush(session, f"a line named '{data.name}' exists")
    return line


def list_lines(session: Session, offset: int, limit: int, name: str | None) -> tuple[Sequence[Line], int]:
    stmt = select(Line).order_by(Line.id)
    if name:
        stmt = stmt.where(Line.name.contains(name, autoescape=True))
    return crud.page(session, stmt, offset, limit)


def tower_counts(session: Session, line_ids: Sequence[int]) -> dict[int, int]:
    rows = session.execute(
        select(Tower.line_id, func.count()).where(Tower.line_id.in_(line_ids)).group_by(Tower.line_id)
    )
    return {line_id: n for line_id, n in rows}


def get_line(session: Session, line_id: int) -> Line:
    return crud.get_or_404(session, Line, line_id, "line")


def update_line(session: Session, line_id: int, data: LineUpdate) -> Line:
    line = get_line(session, line_id)
    crud.apply(line, data.changes())
    crud.flush(session, f"a line named '{line.name}' exists")
    return line


def delete_line(session: Session, line_id: int) -> None:
    crud.delete(session, get_line(session, line_id), f"line {line_id}")


def line_towers(session: Session, line_id: int) -> Sequence[Tower]:
    return session.scalars(select(Tower).where(Tower.line_id == line_id).order_by(Tower.number)).all()


def latest_risk(session: Session, tower_ids: Sequence[int]) -> dict[int, RiskAssessment]:
    """Each tower's most recent assessment (the highest id, as assessments are only appended)."""
    if not tower_ids:
        return {}
    newest = (
        select(func.max(RiskAssessment.id))
        .where(RiskAssessment.tower_id.in_(tower_ids))
        .group_by(RiskAssessment.tower_id)
    )
    rows = session.scalars(select(RiskAssessment).where(RiskAssessment.id.in_(newest)))
    return {a.tower_id: a for a in rows}


def create_tower(session: Session, data: TowerCreate) -> Tower:
    crud.require_ref(session, Line, data.line_id, "line_id", "line")
    fields = data.model_dump()
    fields["name"] = data.name or str(data.number)
    tower = Tower(**fields)
    session.add(tower)
    crud.flush(session, f"line {data.line_id} already has a tower number {data.number}")
    return tower


def list_towers(
    session: Session, offset: int, limit: int, line_id: int | None, name: str | None
) -> tuple[Sequence[Tower], int]:
    stmt = select(Tower).order_by(Tower.line_id, Tower.number)
    if line_id is not None:
        stmt = stmt.where(Tower.line_id == line_id)
    if name:
        stmt = stmt.where(Tower.name.contains(name, autoescape=True))
    return crud.page(session, stmt, offset, limit)


def get_tower(session: Session, tower_id: int) -> Tower:
    return crud.get_or_404(session, Tower, tower_id, "tower")


def update_tower(session: Session, tower_id: int, data: TowerUpdate) -> Tower:
    tower = get_tower(session, tower_id)
    crud.apply(tower, data.changes())
    crud.flush(session, f"line {tower.line_id} already has a tower number {tower.number}")
    return tower


def delete_tower(session: Session, tower_id: int) -> None:
    crud.delete(session, get_tower(session, tower_id), f"tower {tower_id}")


def add_towers(session: Session, line_id: int, towers: Sequence[TowerCreate]) -> int:
    """Insert validated towers into a line in one transaction; numbers must be new on the line."""
    get_line(session, line_id)
    taken = set(session.scalars(select(Tower.number).where(Tower.line_id == line_id)))
    clashes = sorted({t.number for t in towers} & taken)
    if clashes:
        shown = ", ".join(map(str, clashes[:10])) + (" …" if len(clashes) > 10 else "")
        raise InvalidInput(f"line {line_id} already has towers numbered {shown}", field="number")
    for t in towers:
        fields = t.model_dump()
        fields["name"] = t.name or str(t.number)
        session.add(Tower(**fields))
    crud.flush(session, f"towers could not be added to line {line_id}")
    return len(towers)
