"""UAV profiles and vehicles as the API shows and takes them."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from pydantic import Field

from app.models.status import VehicleState
from app.schemas.common import Id, Input, Name, NotBool, Output, Page, Patch, Storable
from planner.flight import Flight

Speed = Annotated[float, Field(gt=0, le=200), NotBool]
Rate = Annotated[float, Field(gt=0, le=20), NotBool]
"""A climb or descent rate, m/s (PX4's MPC_Z_V_AUTO_UP / _DN)."""
Endurance = Annotated[float, Field(gt=0, le=86_400), NotBool]
Reserve = Annotated[float, Field(ge=0, lt=1), NotBool]
Seconds = Annotated[float, Field(ge=0, le=3600), NotBool]
Inspect = Annotated[float, Field(ge=0, le=86_400), NotBool]
MaxTowers = Annotated[int, Field(ge=1, le=10_000), NotBool]
Url = Annotated[str, Field(min_length=1, max_length=500, pattern=r"^[a-z][a-z0-9+.-]*://\S+$"), Storable]


class UavProfileCreate(Input):
    name: Name
    cruise_speed_mps: Speed
    endurance_s: Endurance
    reserve_fraction: Reserve
    takeoff_s: Seconds = 0.0
    landing_s: Seconds = 0.0
    max_towers_per_sortie: MaxTowers | None = None
    inspect_s: Inspect = 360.0
    climb_rate_mps: Rate = Flight.climb_mps
    descent_rate_mps: Rate = Flight.descent_mps


class UavProfileUpdate(Patch):
    nullable = frozenset({"max_towers_per_sortie"})

    name: Name | None = None
    cruise_speed_mps: Speed | None = None
    endurance_s: Endurance | None = None
    reserve_fraction: Reserve | None = None
    takeoff_s: Seconds | None = None
    landing_s: Seconds | None = None
    max_towers_per_sortie: MaxTowers | None = None
    inspect_s: Inspect | None = None
    climb_rate_mps: Rate | None = None
    descent_rate_mps: Rate | None = None


class UavProfilePublic(Output):
    id: int
    name: str
    cruise_speed_mps: float
    endurance_s: float
    reserve_fraction: float
    takeoff_s: float
    landing_s: float
    max_towers_per_sortie: int | None
    inspect_s: float
    climb_rate_mps: float
    descent_rate_mps: float


class UavProfilesPublic(Page[UavProfilePublic]):
    pass


class VehicleCreate(Input):
    name: Name
    connection_url: Url
    uav_profile_id: Id
    home_hangar_id: Id | None = None


class VehicleUpdate(Patch):
    """`hangar_id` and `state` are an operator's word on where the vehicle stands now (carried to another
    dock; null: in none) and whether it may fly (`unavailable`: out of service, `docked`: back in it)."""

    nullable = frozenset({"home_hangar_id", "hangar_id"})

    name: Name | None = None
    connection_url: Url | None = None
    uav_profile_id: Id | None = None
    home_hangar_id: Id | None = None
    hangar_id: Id | None = None
    state: VehicleState | None = None


class VehiclePublic(Output):
    id: int
    name: str
    connection_url: str
    uav_profile_id: int
    home_hangar_id: int | None
    hangar_id: int | None
    """The hangar it stands in now (null: in the air or outside any hangar): its plans start there."""
    state: VehicleState
    battery_pct: float | None
    last_seen_at: datetime | None
    position: dict[str, Any] | None
    """Its latest reported position (`lat_deg`, `lon_deg`, `alt_amsl_m`), while a dispatch flew it."""
    flight_params: dict[str, Any] | None
    """The PX4 parameters the vehicle reported when a dispatch last connected (and `read_at`): plans
    made for it (`POST /plans` with `vehicle_id`) are priced at them."""


class VehiclesPublic(Page[VehiclePublic]):
    pass
