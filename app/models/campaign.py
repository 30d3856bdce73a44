"""Campaigns: a line inspected by a fleet over days, each day within a flight window of the line's local
time; the nightly schedule plans the next day from what was flown (`app.services.campaigns`)."""

from __future__ import annotations

from datetime import date, datetime

from sqlalchemy import JSON, Boolean, Date, Float, ForeignKey, Integer, String
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base, UTCDateTime, utcnow


class Campaign(Base):
    __tablename__ = "campaigns"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    line_id: Mapped[int] = mapped_column(ForeignKey("lines.id", ondelete="CASCADE"), index=True)
    uav_profile_id: Mapped[int] = mapped_column(ForeignKey("uav_profiles.id", ondelete="RESTRICT"))
    vehicle_ids: Mapped[list[int]] = mapped_column(JSON)
    time_zone: Mapped[str] = mapped_column(String(64))
    """IANA name (e.g. America/La_Paz): the flight window and the days are the line's local time."""
    window_start: Mapped[str] = mapped_column(String(5))
    window_end: Mapped[str] = mapped_column(String(5))
    """"HH:MM" local: every sortie of a day departs and lands within it."""
    start_date: Mapped[date] = mapped_column(Date)
    days: Mapped[int] = mapped_column(Integer)
    revisit: Mapped[list[list[float]]] = mapped_column(JSON)
    """The revisit rule: [least P, days between inspections] pairs, riskiest first."""
    sorties_per_day: Mapped[int | None] = mapped_column(Integer)
    """A vehicle's limit of sorties a day (None: as many as the window holds)."""
    alpha: Mapped[float] = mapped_column(Float)
    beta: Mapped[float] = mapped_column(Float)
    risk_term: Mapped[str] = mapped_column(String(20))
    time_limit_s: Mapped[float] = mapped_column(Float)
    max_iterations: Mapped[int | None] = mapped_column(Integer)
    enabled: Mapped[bool] = mapped_column(Boolean, default=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
