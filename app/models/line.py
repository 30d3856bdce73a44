"""Transmission lines and their towers, in order along the line."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import Float, ForeignKey, Integer, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base, UTCDateTime, utcnow


class Line(Base):
    __tablename__ = "lines"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    voltage_kv: Mapped[float | None] = mapped_column(Float)
    source: Mapped[str | None] = mapped_column(String(500))
    attribution: Mapped[str | None] = mapped_column(String(500))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class Tower(Base):
    """A steel tower; `number` is its order on the line, `inspect_s` overrides the UAV profile's time;
    `ground_elevation_source` says where `ground_elevation_m` came from (`app.models.terrain`)."""

    __tablename__ = "towers"
    __table_args__ = (UniqueConstraint("line_id", "number"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    line_id: Mapped[int] = mapped_column(ForeignKey("lines.id", ondelete="CASCADE"), index=True)
    number: Mapped[int] = mapped_column(Integer)
    name: Mapped[str] = mapped_column(String(200))
    external_id: Mapped[str | None] = mapped_column(String(100))
    lat: Mapped[float] = mapped_column(Float)
    lon: Mapped[float] = mapped_column(Float)
    ground_elevation_m: Mapped[float] = mapped_column(Float, default=0.0)
    ground_elevation_source: Mapped[str | None] = mapped_column(String(20))
    height_m: Mapped[float] = mapped_column(Float, default=40.0)
    inspect_s: Mapped[float | None] = mapped_column(Float)
