"""Hangars: create, list with filters, change, delete."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.models import Hangar, Line
from app.schemas.hangar import HangarCreate, HangarUpdate
from app.services import crud


def create_hangar(session: Session, data: HangarCreate) -> Hangar:
    crud.require_ref(session, Line, data.line_id, "line_id", "line")
    hangar = Hangar(**data.model_dump())
    session.add(hangar)
    crud.flush(session, f"a hangar named '{data.name}' exists")
    return hangar


def list_hangars(
    session: Session, offset: int, limit: int, line_id: int | None, status: str | None
) -> tuple[Sequence[Hangar], int]:
    stmt = select(Hangar).order_by(Hangar.id)
    if line_id is not None:
        stmt = stmt.where(Hangar.line_id == line_id)
    if status is not None:
        stmt = stmt.where(Hangar.status == status)
    return crud.page(session, stmt, offset, limit)


def get_hangar(session: Session, hangar_id: int) -> Hangar:
    return crud.get_or_404(session, Hangar, hangar_id, "hangar")


def update_hangar(session: Session, hangar_id: int, data: HangarUpdate) -> Hangar:
    hangar = get_hangar(session, hangar_id)
    changes = data.changes()
    crud.require_ref(session, Line, changes.get("line_id"), "line_id", "line")
    crud.apply(hangar, changes)
    crud.flush(session, f"a hangar named '{hangar.name}' exists")
    return hangar


def delete_hangar(session: Session, hangar_id: int) -> None:
    crud.delete(session, get_hangar(session, hangar_id), f"hangar {hangar_id}")
