"""Nightly planning schedules, and one row per (schedule, slot) that a replica claimed and ran.

The UNIQUE (schedule_id, slot_time) constraint is what stops two replicas planning the same slot."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import Boolean, Float, ForeignKey, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base, UTCDateTime, utcnow


class Schedule(Base):
    __tablename__ = "schedules"

    id: Mapped[int] = mapped_column(primary_key=True)
    line_id: Mapped[int] = mapped_column(ForeignKey("lines.id", ondelete="CASCADE"), index=True)
    uav_profile_id: Mapped[int] = mapped_column(ForeignKey("uav_profiles.id", ondelete="RESTRICT"))
    start_hangar_id: Mapped[int | None] = mapped_column(ForeignKey("hangars.id", ondelete="SET NULL"))
    cron: Mapped[str] = mapped_column(String(100))
    time_zone: Mapped[str] = mapped_column(String(64), default="UTC", server_default="UTC")
    """The IANA zone `cron` is read in: "0 2 * * *" in Europe/Madrid is 02:00 there, summer or winter."""
    alpha: Mapped[float] = mapped_column(Float)
    beta: Mapped[float] = mapped_column(Float)
    risk_term: Mapped[str] = mapped_column(String(20))
    solver: Mapped[str] = mapped_column(String(50))
    time_limit_s: Mapped[float] = mapped_column(Float)
    enabled: Mapped[bool] = mapped_column(Boolean, default=True)
    campaign_id: Mapped[int | None] = mapped_column(
        ForeignKey("campaigns.id", ondelete="CASCADE"), index=True
    )
    """A campaign's nightly schedule: each slot plans the campaign's next day (`app.services.campaigns`)
    instead of the line."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class ScheduleRun(Base):
    __tablename__ = "schedule_runs"
    __table_args__ = (UniqueConstraint("schedule_id", "slot_time"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    schedule_id: Mapped[int] = mapped_column(ForeignKey("schedules.id", ondelete="CASCADE"), index=True)
    slot_time: Mapped[datetime] = mapped_column(UTCDateTime)
    replica: Mapped[str] = mapped_column(String(200))
    plan_id: Mapped[int | None] = mapped_column(ForeignKey("plans.id", ondelete="SET NULL"))
    error: Mapped[str | None] = mapped_column(String(2000))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
