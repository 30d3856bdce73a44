"""Plans: a planning job's request, the planner input it was built from, its status, and its result.

The result (the plan-result JSON of DESIGN.md, `app.schemas.plan.PlanResult`, checked when the job writes
it) is stored once, in two parts: its headline figures in their own columns (a list of plans reads them
without a route), the rest (route, sorties, violations, the search) in `result`;
`app.services.plan_views.result_of` puts them together. The flyable plan is built from it once, by the
same job."""

from __future__ import annotations

from datetime import date, datetime
from typing import Any

from sqlalchemy import JSON, Boolean, Date, Float, ForeignKey, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base, UTCDateTime, utcnow
from app.models.status import PlanStatus


class Plan(Base):
    __tablename__ = "plans"

    id: Mapped[int] = mapped_column(primary_key=True)
    line_id: Mapped[int] = mapped_column(ForeignKey("lines.id", ondelete="CASCADE"), index=True)
    uav_profile_id: Mapped[int] = mapped_column(ForeignKey("uav_profiles.id", ondelete="RESTRICT"))
    start_hangar_id: Mapped[int] = mapped_column(ForeignKey("hangars.id", ondelete="RESTRICT"))
    alpha: Mapped[float] = mapped_column(Float)
    beta: Mapped[float] = mapped_column(Float)
    risk_term: Mapped[str] = mapped_column(String(20))
    solver: Mapped[str] = mapped_column(String(50))
    time_limit_s: Mapped[float] = mapped_column(Float)
    max_iterations: Mapped[int | None] = mapped_column(Integer)
    seed: Mapped[int] = mapped_column(Integer)
    # what the job builds the planner instance of (hangar ids, the towers left by a dispatch and that
    # dispatch's id, the wind, the vehicle), then the instance it built and planned (null until its job
    # starts) and how many of its towers had no risk assessment (their risk taken as 0)
    request: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    instance: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    unassessed_towers: Mapped[int | None] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(20), default=PlanStatus.QUEUED, index=True)
    status_reason: Mapped[str | None] = mapped_column(Text)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    best_objective: Mapped[float | None] = mapped_column(Float)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    replica: Mapped[str] = mapped_column(String(200))
    """The replica (`TOWERPATROL_REPLICA_NAME`) that accepted the plan and runs its job."""
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    distance_m: Mapped[float | None] = mapped_column(Float)
    risk_ratio_sum: Mapped[float | None] = mapped_column(Float)
    risk_latency: Mapped[float | None] = mapped_column(Float)
    objective: Mapped[float | None] = mapped_column(Float)
    feasible: Mapped[bool | None] = mapped_column(Boolean)
    proven_infeasible: Mapped[bool | None] = mapped_column(Boolean)
    lower_bound_m: Mapped[float | None] = mapped_column(Float)
    gap: Mapped[float | None] = mapped_column(Float)
    runtime_s: Mapped[float | None] = mapped_column(Float)
    search_s: Mapped[float | None] = mapped_column(Float)
    sortie_count: Mapped[int | None] = mapped_column(Integer)
    tower_count: Mapped[int | None] = mapped_column(Integer)
    fleet_plan_id: Mapped[int | None] = mapped_column(ForeignKey("plans.id", ondelete="CASCADE"), index=True)
    """The fleet plan this plan is one vehicle's part of (`app.services.fleet_plans`): made by that
    plan's job, never queued itself."""
    campaign_id: Mapped[int | None] = mapped_column(
        ForeignKey("campaigns.id", ondelete="SET NULL"), index=True
    )
    campaign_day: Mapped[date | None] = mapped_column(Date)
    """A campaign's fleet plan: the day (the line's local date) it was planned for, and its vehicles'
    plans that day's sorties."""
    mission: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    """The flyable plan (`mission.plan.MissionPlan` as JSON), built once with a feasible result: every
    dispatch and mission file of the plan flies it."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
