"""Hangars (drone-in-a-box docks): where sorties start and end and batteries are swapped."""

from __future__ import annotations

from sqlalchemy import Boolean, Float, ForeignKey, Integer, String, false
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base


class Hangar(Base):
    """`battery_sets` bounds how often a plan may leave the hangar (the paper's max departures) unless
    the hangar charges packs: with `recharge_s` (seconds to charge one) a drained pack is charged again
    that long after it landed, and a fleet's departures are limited by charged packs instead; `pads` is
    how many vehicles it can hold on the ground at once;
    `landing_target` says it has a marker or beacon for precision landing (missions ask for precision
    landing only there: without a target PX4 searches for one before touching down); `elevation_source` says
    where `elevation_m` came from (`app.models.terrain`)."""

    __tablename__ = "hangars"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    line_id: Mapped[int | None] = mapped_column(ForeignKey("lines.id", ondelete="SET NULL"), index=True)
    lat: Mapped[float] = mapped_column(Float)
    lon: Mapped[float] = mapped_column(Float)
    elevation_m: Mapped[float] = mapped_column(Float, default=0.0)
    elevation_source: Mapped[str | None] = mapped_column(String(20))
    battery_sets: Mapped[int] = mapped_column(Integer, default=4)
    recharge_s: Mapped[float | None] = mapped_column(Float)
    pads: Mapped[int] = mapped_column(Integer, default=1, server_default="1")
    landing_target: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false())
    status: Mapped[str] = mapped_column(String(20), default="active")
