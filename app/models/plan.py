"""Plans (a planning job: its request, the planner input it was built from, status and result) and
their sorties."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, Boolean, Float, ForeignKey, Integer, String, Text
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
    # what the job builds the planner instance of (hangar ids, the towers left by a dispatch, the wind,
    # the vehicle), then the instance it built and planned (null until its job starts)
    request: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    instance: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    status: Mapped[str] = mapped_column(String(20), default=PlanStatus.QUEUED, index=True)
    status_reason: Mapped[str | None] = mapped_column(Text)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    best_objective: Mapped[float | None] = mapped_column(Float)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    replica: Mapped[str] = mapped_column(String(200))
    """The replica (`TOWERPATROL_REPLICA_NAME`) that accepted the plan and runs its job."""
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    metrics: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)


class PlanSortie(Base):
    """One sortie of a finished plan: take off at `from_hangar`, inspect `towers`, land at `to_hangar`."""

    __tablename__ = "sorties"

    id: Mapped[int] = mapped_column(primary_key=True)
    plan_id: Mapped[int] = mapped_column(ForeignKey("plans.id", ondelete="CASCADE"), index=True)
    seq: Mapped[int] = mapped_column(Integer)
    from_hangar: Mapped[str] = mapped_column(String(200))
    to_hangar: Mapped[str] = mapped_column(String(200))
    towers: Mapped[list[str]] = mapped_column(JSON)
    distance_m: Mapped[float] = mapped_column(Float)
    energy_s: Mapped[float] = mapped_column(Float)
    reserve_left_s: Mapped[float] = mapped_column(Float)
