"""Historical risk records (the paper's decision table), trained risk models and the runs that train them,
and tower assessments."""

from __future__ import annotations

from datetime import date, datetime
from typing import Any

from sqlalchemy import JSON, Date, Float, ForeignKey, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base, UTCDateTime, utcnow
from app.models.status import RunStatus


class RiskRecord(Base):
    """One observation of a tower: the six influence factors of the paper (named as in
    `planner.risk.FACTORS`; any may be missing) and, for a decision-table row, the state seen
    ("abnormal" = high-risk operation, "normal"); a record without a state is one to be scored."""

    __tablename__ = "risk_records"

    id: Mapped[int] = mapped_column(primary_key=True)
    tower_id: Mapped[int] = mapped_column(ForeignKey("towers.id", ondelete="CASCADE"), index=True)
    observed_on: Mapped[date] = mapped_column(Date)
    abnormal_freq_per_year: Mapped[float | None] = mapped_column(Float)
    slope_deg: Mapped[float | None] = mapped_column(Float)
    residential_km: Mapped[float | None] = mapped_column(Float)
    river_km: Mapped[float | None] = mapped_column(Float)
    footing_tilt_permille: Mapped[float | None] = mapped_column(Float)
    hazard_level: Mapped[str | None] = mapped_column(String(4))
    state: Mapped[str | None] = mapped_column(String(10))


class RiskModel(Base):
    __tablename__ = "risk_models"

    id: Mapped[int] = mapped_column(primary_key=True)
    version: Mapped[str] = mapped_column(String(100), unique=True)
    parameters: Mapped[dict[str, Any]] = mapped_column(JSON)
    metrics: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class TrainingRun(Base):
    """A training job: its request (a `TrainRequest`) and status; once done the model, and whether this
    run stored it (`created`) or found an equal one stored (same data and settings)."""

    __tablename__ = "training_runs"

    id: Mapped[int] = mapped_column(primary_key=True)
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    status: Mapped[str] = mapped_column(String(20), default=RunStatus.QUEUED, index=True)
    status_reason: Mapped[str | None] = mapped_column(Text)
    model_id: Mapped[int | None] = mapped_column(
        ForeignKey("risk_models.id", ondelete="SET NULL"), index=True
    )
    created: Mapped[bool | None] = mapped_column()
    replica: Mapped[str] = mapped_column(String(200))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)


class RiskAssessment(Base):
    """`p_high` is the tower's probability of the high-risk state (`P_H`) under one model version."""

    __tablename__ = "risk_assessments"

    id: Mapped[int] = mapped_column(primary_key=True)
    tower_id: Mapped[int] = mapped_column(ForeignKey("towers.id", ondelete="CASCADE"), index=True)
    p_high: Mapped[float] = mapped_column(Float)
    model_version: Mapped[str] = mapped_column(String(100))
    assessed_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, index=True)
