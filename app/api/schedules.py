"""/schedules: nightly planning per line, and the runs the scheduler made."""

from __future__ import annotations

from fastapi import APIRouter, status

from app.api.deps import IdFilter, IdPath, PageDep, Planner, SessionDep, Viewer
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.schemas.schedule import (
    ScheduleCreate,
    SchedulePublic,
    ScheduleRunPublic,
    ScheduleRunsPublic,
    SchedulesPublic,
    ScheduleUpdate,
)
from app.services import schedules as service

router = APIRouter(prefix="/schedules", tags=["schedules"])


@router.get("", response_model=SchedulesPublic, responses=READ_ERRORS)
def list_schedules(
    session: SessionDep, _key: Viewer, page: PageDep, line_id: IdFilter = None
) -> SchedulesPublic:
    rows, count = service.list_schedules(session, page.offset, page.limit, line_id)
    return SchedulesPublic(data=service.public(session, rows), count=count)


@router.post("", response_model=SchedulePublic, status_code=status.HTTP_201_CREATED, responses=WRITE_ERRORS)
def create_schedule(session: SessionDep, _key: Planner, body: ScheduleCreate) -> SchedulePublic:
    """Plan a line on a cron schedule (five fields, read in `time_zone`, UTC unless said); the first run
    is the first slot after now."""
    [made] = service.public(session, [service.create_schedule(session, body)])
    return made


@router.get("/{schedule_id}", response_model=SchedulePublic, responses=READ_ERRORS)
def get_schedule(session: SessionDep, _key: Viewer, schedule_id: IdPath) -> SchedulePublic:
    [schedule] = service.public(session, [service.get_schedule(session, schedule_id)])
    return schedule


@router.patch("/{schedule_id}", response_model=SchedulePublic, responses=WRITE_ERRORS)
def update_schedule(
    session: SessionDep, _key: Planner, schedule_id: IdPath, body: ScheduleUpdate
) -> SchedulePublic:
    [schedule] = service.public(session, [service.update_schedule(session, schedule_id, body)])
    return schedule


@router.delete("/{schedule_id}", status_code=status.HTTP_204_NO_CONTENT, responses=WRITE_ERRORS)
def delete_schedule(session: SessionDep, _key: Planner, schedule_id: IdPath) -> None:
    service.delete_schedule(session, schedule_id)


@router.get("/{schedule_id}/runs", response_model=ScheduleRunsPublic, responses=READ_ERRORS)
def list_runs(session: SessionDep, _key: Viewer, schedule_id: IdPath, page: PageDep) -> ScheduleRunsPublic:
    rows, count = service.list_runs(session, schedule_id, page.offset, page.limit)
    return ScheduleRunsPublic(data=[ScheduleRunPublic.model_validate(r) for r in rows], count=count)
