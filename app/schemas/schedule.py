"""Nightly planning schedules per line."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from croniter import CroniterBadDateError, croniter
from pydantic import AfterValidator, Field

from app.schemas.common import Id, Input, NotBool, Output, Page, Patch, Storable, TimeZone
from app.schemas.plan import RiskTerm, Solver, Weight

CRON_FIELDS = (
    ("minute", "0-59"),
    ("hour", "0-23"),
    ("day of the month", "1-31"),
    ("month", "1-12 or jan-dec"),
    ("weekday", "0-6 or sun-sat"),
)


def _valid_cron(expr: str) -> str:
    """Five cron fields, each in its range, naming each field that is not; and a date that comes."""
    fields = expr.split()
    if len(fields) != len(CRON_FIELDS):
        raise ValueError(f"'{expr}' is not a five-field cron expression (minute hour day month weekday)")
    alone = [" ".join(f if j == k else "*" for j, f in enumerate(fields)) for k in range(len(fields))]
    bad = [
        f"the {name} '{fields[k]}' is not in {values}"
        for k, (name, values) in enumerate(CRON_FIELDS)
        if not croniter.is_valid(alone[k])
    ]
    if bad or not croniter.is_valid(expr):
        raise ValueError(f"'{expr}': " + ("; ".join(bad) or "not a cron expression"))
    try:
        croniter(expr).get_next()
    except CroniterBadDateError:
        raise ValueError(f"'{expr}' names a day that never comes (such as 31 February)") from None
    return expr


Cron = Annotated[str, Field(min_length=1, max_length=100), Storable, AfterValidator(_valid_cron)]
TimeLimit = Annotated[float, Field(gt=0, le=3600), NotBool]


class ScheduleCreate(Input):
    line_id: Id
    uav_profile_id: Id
    start_hangar_id: Id | None = None
    cron: Cron = "0 2 * * *"
    time_zone: TimeZone = "UTC"
    """The IANA zone the cron is read in (a line's night is local)."""
    alpha: Weight = 0.5
    beta: Weight = 0.5
    risk_term: RiskTerm = "ratio"
    solver: Solver = "hgs"
    time_limit_s: TimeLimit = 60.0
    enabled: bool = True


class ScheduleUpdate(Patch):
    nullable = frozenset({"start_hangar_id"})

    uav_profile_id: Id | None = None
    start_hangar_id: Id | None = None
    cron: Cron | None = None
    time_zone: TimeZone | None = None
    alpha: Weight | None = None
    beta: Weight | None = None
    risk_term: RiskTerm | None = None
    solver: Solver | None = None
    time_limit_s: TimeLimit | None = None
    enabled: bool | None = None


class ScheduleLastRun(Output):
    """The newest run of a schedule: its slot, the plan it made and how that plan stands, or why none."""

    slot_time: datetime
    plan_id: int | None
    plan_status: str | None
    error: str | None


class SchedulePublic(Output):
    id: int
    line_id: int
    uav_profile_id: int
    start_hangar_id: int | None
    cron: str
    time_zone: str
    alpha: float
    beta: float
    risk_term: str
    solver: str
    time_limit_s: float
    enabled: bool
    created_at: datetime
    next_run_at: datetime | None
    """The next slot the scheduler plans (UTC); null while the schedule is disabled."""
    last_run: ScheduleLastRun | None


class SchedulesPublic(Page[SchedulePublic]):
    pass


class ScheduleRunPublic(Output):
    id: int
    schedule_id: int
    slot_time: datetime
    replica: str
    plan_id: int | None
    error: str | None
    created_at: datetime


class ScheduleRunsPublic(Page[ScheduleRunPublic]):
    pass
