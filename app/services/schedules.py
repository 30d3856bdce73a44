"""Nightly planning schedules: create, list, change, delete; the runs made for them."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.models import Hangar, Line, Schedule, ScheduleRun, UavProfile
from app.schemas.schedule import ScheduleCreate, ScheduleUpdate
from app.services import crud


def _check_refs(session: Session, fields: dict[str, object]) -> None:
    for field, model, what in (
        ("line_id", Line, "line"),
        ("uav_profile_id", UavProfile, "UAV profile"),
        ("start_hangar_id", Hangar, "hangar"),
    ):
        value = fields.get(field)
        crud.require_ref(session, model, value if isinstance(value, int) else None, field, what)


def create_schedule(session: Session, data: ScheduleCreate) -> Schedule:
    fields = data.model_dump()
    _check_refs(session, fields)
    schedule = Schedule(**fields)
    session.add(schedule)
    crud.flush(session, "the schedule could not be stored")
    return schedule


def list_schedules(
    session: Session, offset: int, limit: int, line_id: int | None
) -> tuple[Sequence[Schedule], int]:
    stmt = select(Schedule).order_by(Schedule.id)
    if line_id is not None:
        stmt = stmt.where(Schedule.line_id == line_id)
    return crud.page(session, stmt, offset, limit)


def get_schedule(session: Session, schedule_id: int) -> Schedule:
    return crud.get_or_404(session, Schedule, schedule_id, "schedule")


def update_schedule(session: Session, schedule_id: int, data: ScheduleUpdate) -> Schedule:
    schedule = get_schedule(session, schedule_id)
    changes = data.changes()
    _check_refs(session, changes)
    crud.apply(schedule, changes)
    crud.flush(session, "the schedule could not be stored")
    return schedule


def delete_schedule(session: Session, schedule_id: int) -> None:
    crud.delete(session, get_schedule(session, schedule_id), f"schedule {schedule_id}")


def list_runs(
    session: Session, schedule_id: int, offset: int, limit: int
) -> tuple[Sequence[ScheduleRun], int]:
    get_schedule(session, schedule_id)
    stmt = (
        select(ScheduleRun)
        .where(ScheduleRun.schedule_id == schedule_id)
        .order_by(ScheduleRun.slot_time.desc())
    )
    return crud.page(session, stmt, offset, limit)
