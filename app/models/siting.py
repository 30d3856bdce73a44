"""Siting runs: a siting job's request, the planner input it was made of, status and layouts."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base, UTCDateTime, utcnow
from app.models.status import RunStatus


class SitingRun(Base):
    __tablename__ = "siting_runs"

    id: Mapped[int] = mapped_column(primary_key=True)
    line_id: Mapped[int] = mapped_column(ForeignKey("lines.id", ondelete="CASCADE"), index=True)
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    spec: Mapped[dict[str, Any]] = mapped_column(JSON)
    status: Mapped[str] = mapped_column(String(20), default=RunStatus.QUEUED, index=True)
    status_reason: Mapped[str | None] = mapped_column(Text)
    replica: Mapped[str] = mapped_column(String(200))
    layouts: Mapped[list[dict[str, Any]] | None] = mapped_column(JSON)
    chosen: Mapped[int | None] = mapped_column()
    created_hangar_ids: Mapped[list[int] | None] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
