"""UAV profiles (performance figures the planner needs) and the vehicles that fly them, with where each
stands and what it does (written only by `app.services.vehicle_state`)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, Float, ForeignKey, Integer, String
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base, UTCDateTime
from app.models.status import VehicleState


class UavProfile(Base):
    __tablename__ = "uav_profiles"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    cruise_speed_mps: Mapped[float] = mapped_column(Float)
    endurance_s: Mapped[float] = mapped_column(Float)
    reserve_fraction: Mapped[float] = mapped_column(Float)
    takeoff_s: Mapped[float] = mapped_column(Float, default=0.0)
    landing_s: Mapped[float] = mapped_column(Float, default=0.0)
    max_towers_per_sortie: Mapped[int | None] = mapped_column(Integer)
    inspect_s: Mapped[float] = mapped_column(Float, default=360.0)
    climb_rate_mps: Mapped[float] = mapped_column(Float, default=3.0)
    descent_rate_mps: Mapped[float] = mapped_column(Float, default=1.5)
    """Climb and descent rates flown between altitudes (PX4's defaults; a mountain line wants more)."""


class Vehicle(Base):
    __tablename__ = "vehicles"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    connection_url: Mapped[str] = mapped_column(String(500))
    uav_profile_id: Mapped[int] = mapped_column(
        ForeignKey("uav_profiles.id", ondelete="RESTRICT"), index=True
    )
    home_hangar_id: Mapped[int | None] = mapped_column(
        ForeignKey("hangars.id", ondelete="SET NULL"), index=True
    )
    flight_params: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    """The PX4 parameters the vehicle last reported (`mission.flight.VehicleParams`, and `read_at`):
    a plan for this vehicle is priced at them."""
    hangar_id: Mapped[int | None] = mapped_column(ForeignKey("hangars.id", ondelete="SET NULL"), index=True)
    """The hangar it stands in now (None: in the air, or outside any hangar); a plan for it starts there."""
    state: Mapped[str] = mapped_column(String(20), default=VehicleState.UNAVAILABLE)
    battery_pct: Mapped[float | None] = mapped_column(Float)
    last_seen_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    position: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    """Its latest reported position: `lat_deg`, `lon_deg`, `alt_amsl_m` (null when unknown)."""
