"""Helpers every resource service uses: fetch-or-404, one page of a filtered query, a flush with
constraint violations turned into domain errors (the request or job commits: `app.db`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypeVar

from sqlalchemy import Select, func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.errors import Conflict, InvalidInput, NotFound
from app.models import Base

M = TypeVar("M", bound=Base)


def get_or_404(session: Session, model: type[M], ident: int, what: str) -> M:
    obj = session.get(model, ident)
    if obj is None:
        raise NotFound(f"{what} {ident} does not exist")
    return obj


def require_ref(session: Session, model: type[Base], ident: int | None, field: str, what: str) -> None:
    """Reject a reference to a row that does not exist, naming the field."""
    if ident is not None and session.get(model, ident) is None:
        raise InvalidInput(f"{field}: {what} {ident} does not exist", field=field)


def page(session: Session, stmt: Select[M], offset: int, limit: int) -> tuple[Sequence[M], int]:
    """The rows of `stmt` from `offset`, at most `limit`, and how many rows match in all."""
    count = session.scalar(select(func.count()).select_from(stmt.order_by(None).subquery())) or 0
    rows = session.scalars(stmt.offset(offset).limit(limit)).all()
    return rows, count


def apply(obj: Base, changes: dict[str, Any]) -> None:
    for key, value in changes.items():
        setattr(obj, key, value)


def flush(session: Session, conflict: str) -> None:
    """Flush; a unique or foreign-key violation becomes `Conflict(conflict)` and the transaction is rolled
    back, so nothing of it is written."""
    try:
        session.flush()
    except IntegrityError as exc:
        session.rollback()
        raise Conflict(conflict) from exc


def delete(session: Session, obj: Base, what: str) -> None:
    session.delete(obj)
    flush(session, f"{what} is still referenced by other records")
