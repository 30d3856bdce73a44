"""Nightly planning schedules: create, list, change, delete; the runs made for them."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.jobs.scheduler import next_slot
from app.models import Hangar, Line, Plan, Schedule, ScheduleRun, UavProfile
from app.schemas.schedule import ScheduleCreate, ScheduleLastRun, SchedulePublic, ScheduleUpdate
from app.services import crud

COLUMNS = [name for name in SchedulePublic.model_fields if name not in ("next_run_at", "last_run")]
"""The fields of a schedule's view that are its own columns."""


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


def public(
    session: Session, schedules: Sequence[Schedule], now: datetime | None = None
) -> list[SchedulePublic]:
    """Each schedule as the API shows it: with its next slot after `now` (none while disabled) and
    its newest run, the plan that run made and that plan's status."""
    now = now or datetime.now(UTC)
    ids = [s.id for s in schedules]
    newest = (
        select(ScheduleRun.schedule_id, func.max(ScheduleRun.slot_time).label("slot"))
        .where(ScheduleRun.schedule_id.in_(ids))
        .group_by(ScheduleRun.schedule_id)
        .subquery()
    )
    rows = session.execute(
        select(ScheduleRun, Plan.status)
        .join(
            newest,
            (ScheduleRun.schedule_id == newest.c.schedule_id) & (ScheduleRun.slot_time == newest.c.slot),
        )
        .outerjoin(Plan, Plan.id == ScheduleRun.plan_id)
    ).all()
    last = {run.schedule_id: (run, status) for run, status in rows}
    out = []
    for s in schedules:
        run, status = last.get(s.id, (None, None))
        out.append(
            SchedulePublic(
                **{name: getattr(s, name) for name in COLUMNS},
                next_run_at=next_slot(s.cron, max(now, s.created_at), s.time_zone) if s.enabled else None,
                last_run=None
                if run is None
                else ScheduleLastRun(
                    slot_time=run.slot_time, plan_id=run.plan_id, plan_status=status, error=run.error
                ),
            )
        )
    return out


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
