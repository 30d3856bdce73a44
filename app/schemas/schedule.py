"""Nightly planning schedules per line."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from croniter import croniter
from pydantic import AfterValidator, Field

from app.schemas.common import Id, Input, NotBool, Output, Page, Patch, Storable
from app.schemas.plan import RiskTerm, Solver, Weight


def _valid_cron(expr: str) -> str:
    if not croniter.is_valid(expr) or len(expr.split()) != 5:
        raise ValueError(f"'{expr}' is not a five-field cron expression (minute hour day month weekday)")
    return expr


Cron = Annotated[str, Field(min_length=1, max_length=100), Storable, AfterValidator(_valid_cron)]
TimeLimit = Annotated[float, Field(gt=0, le=3600), NotBool]


class ScheduleCreate(Input):
    line_id: Id
    uav_profile_id: Id
    start_hangar_id: Id | None = None
    cron: Cron = "0 2 * * *"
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
    alpha: Weight | None = None
    beta: Weight | None = None
    risk_term: RiskTerm | None = None
    solver: Solver | None = None
    time_limit_s: TimeLimit | None = None
    enabled: bool | None = None


class SchedulePublic(Output):
    id: int
    line_id: int
    uav_profile_id: int
    start_hangar_id: int | None
    cron: str
    alpha: float
    beta: float
    risk_term: str
    solver: str
    time_limit_s: float
    enabled: bool
    created_at: datetime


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
