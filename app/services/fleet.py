"""UAV profiles and vehicles: create, list with filters, change, delete."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.models import Hangar, UavProfile, Vehicle
from app.schemas.fleet import UavProfileCreate, UavProfileUpdate, VehicleCreate, VehicleUpdate
from app.services import crud, vehicle_state


def create_profile(session: Session, data: UavProfileCreate) -> UavProfile:
    profile = UavProfile(**data.model_dump())
    session.add(profile)
    crud.flush(session, f"a UAV profile named '{data.name}' exists")
    return profile


def list_profiles(
    session: Session, offset: int, limit: int, name: str | None
) -> tuple[Sequence[UavProfile], int]:
    stmt = select(UavProfile).order_by(UavProfile.id)
    if name:
        stmt = stmt.where(UavProfile.name.contains(name, autoescape=True))
    return crud.page(session, stmt, offset, limit)


def get_profile(session: Session, profile_id: int) -> UavProfile:
    return crud.get_or_404(session, UavProfile, profile_id, "UAV profile")


def update_profile(session: Session, profile_id: int, data: UavProfileUpdate) -> UavProfile:
    profile = get_profile(session, profile_id)
    crud.apply(profile, data.changes())
    crud.flush(session, f"a UAV profile named '{profile.name}' exists")
    return profile


def delete_profile(session: Session, profile_id: int) -> None:
    crud.delete(session, get_profile(session, profile_id), f"UAV profile {profile_id}")


def create_vehicle(session: Session, data: VehicleCreate) -> Vehicle:
    crud.require_ref(session, UavProfile, data.uav_profile_id, "uav_profile_id", "UAV profile")
    crud.require_ref(session, Hangar, data.home_hangar_id, "home_hangar_id", "hangar")
    vehicle = Vehicle(**data.model_dump())
    vehicle_state.initial(vehicle)
    session.add(vehicle)
    crud.flush(session, f"a vehicle named '{data.name}' exists")
    vehicle_state.hold_pad(session, vehicle)
    return vehicle


def list_vehicles(
    session: Session, offset: int, limit: int, uav_profile_id: int | None, home_hangar_id: int | None
) -> tuple[Sequence[Vehicle], int]:
    stmt = select(Vehicle).order_by(Vehicle.id)
    if uav_profile_id is not None:
        stmt = stmt.where(Vehicle.uav_profile_id == uav_profile_id)
    if home_hangar_id is not None:
        stmt = stmt.where(Vehicle.home_hangar_id == home_hangar_id)
    return crud.page(session, stmt, offset, limit)


def get_vehicle(session: Session, vehicle_id: int) -> Vehicle:
    return crud.get_or_404(session, Vehicle, vehicle_id, "vehicle")


def update_vehicle(session: Session, vehicle_id: int, data: VehicleUpdate) -> Vehicle:
    vehicle = get_vehicle(session, vehicle_id)
    changes = data.changes()
    crud.require_ref(session, UavProfile, changes.get("uav_profile_id"), "uav_profile_id", "UAV profile")
    crud.require_ref(session, Hangar, changes.get("home_hangar_id"), "home_hangar_id", "hangar")
    crud.require_ref(session, Hangar, changes.get("hangar_id"), "hangar_id", "hangar")
    vehicle_state.place(session, vehicle, changes)
    crud.apply(vehicle, {k: v for k, v in changes.items() if k not in ("hangar_id", "state")})
    crud.flush(session, f"a vehicle named '{vehicle.name}' exists")
    return vehicle


def delete_vehicle(session: Session, vehicle_id: int) -> None:
    crud.delete(session, get_vehicle(session, vehicle_id), f"vehicle {vehicle_id}")
