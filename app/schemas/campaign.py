"""Campaigns: a line flown by a fleet over days, within a daily flight window of the line's local time."""

from __future__ import annotations

from datetime import date, datetime
from typing import Annotated
from zoneinfo import ZoneInfo

from pydantic import AfterValidator, Field, model_validator

from app.schemas.common import Id, Input, Name, NotBool, Output, Page, TimeZone
from app.schemas.fleet_plan import VehicleIds
from app.schemas.plan import RiskTerm, Weight
from app.schemas.schedule import Cron, TimeLimit
from planner.fleet.campaign import REVISIT


def _clock(text: str) -> str:
    hours, _, minutes = text.partition(":")
    if not (
        len(text) == 5 and hours.isdigit() and minutes.isdigit() and int(hours) < 24 and int(minutes) < 60
    ):
        raise ValueError(f"'{text}' is not a time of day as HH:MM (00:00 to 23:59)")
    return text


ClockTime = Annotated[str, Field(max_length=20), AfterValidator(_clock)]
RevisitStep = tuple[
    Annotated[float, Field(ge=0, le=1), NotBool], Annotated[int, Field(ge=1, le=3650), NotBool]
]


class CampaignCreate(Input):
    """Inspect a line with a fleet from `start_date` for `days` days, each day's sorties within the window
    (the line's local time); the towers due each day (revisit rule) are planned first. The campaign's
    first day is planned at once, and `nightly_cron` (UTC; default midnight) plans the next day from
    what was flown."""

    name: Name
    line_id: Id
    uav_profile_id: Id
    vehicle_ids: VehicleIds
    time_zone: TimeZone
    window_start: ClockTime = "08:00"
    window_end: ClockTime = "17:00"
    start_date: date
    days: Annotated[int, Field(ge=1, le=366), NotBool] = 7
    revisit: Annotated[
        list[RevisitStep], Field(min_length=1, max_length=10, default_factory=lambda: list(REVISIT))
    ]
    """[least P, days between inspections], riskiest first; the last step's P should be 0."""
    sorties_per_day: Annotated[int, Field(ge=1, le=1000), NotBool] | None = None
    alpha: Weight = 0.5
    beta: Weight = 0.5
    risk_term: RiskTerm = "latency"
    time_limit_s: TimeLimit = 60.0
    max_iterations: Annotated[int, Field(ge=1, le=10_000_000), NotBool] | None = None
    nightly_cron: Cron = "0 0 * * *"

    @model_validator(mode="after")
    def _window_and_rule(self) -> CampaignCreate:
        if self.window_end <= self.window_start:
            raise ValueError(f"window_end {self.window_end} must be after window_start {self.window_start}")
        least = [p for p, _ in self.revisit]
        if least != sorted(least, reverse=True) or least[-1] != 0:
            raise ValueError(
                "revisit: the steps' P must fall from the riskiest to 0 (e.g. [[0.7, 7], [0, 30]])"
            )
        ZoneInfo(self.time_zone)
        return self


class CampaignDay(Output):
    """One day of a campaign: what its newest plan flies that day, what dispatches of that day flew,
    and how many towers are due on it (as of now)."""

    date: date
    window_opens: datetime
    window_closes: datetime
    plan_id: int | None
    """The campaign's fleet plan made for this day (its first day), if one was made."""
    planned_sorties: int
    planned_towers: int
    vehicle_plan_ids: list[int]
    dispatch_ids: list[int]
    flown_towers: int
    due_towers: int | None
    """Towers due on this day by the revisit rule, counting what has flown so far (null for past days)."""


class CampaignPublic(Output):
    id: int
    name: str
    line_id: int
    uav_profile_id: int
    vehicle_ids: list[int]
    time_zone: str
    window_start: str
    window_end: str
    start_date: date
    days: int
    revisit: list[list[float]]
    sorties_per_day: int | None
    alpha: float
    beta: float
    risk_term: str
    time_limit_s: float
    max_iterations: int | None
    enabled: bool
    schedule_id: int | None
    created_at: datetime


class CampaignDetail(CampaignPublic):
    calendar: list[CampaignDay]


class CampaignsPublic(Page[CampaignPublic]):
    pass


class CampaignPlanCreate(Input):
    """Plan the campaign from `day` (default: the line's tomorrow), now."""

    day: date | None = None
