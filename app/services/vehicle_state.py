"""Where each vehicle stands and what it does: the one writer of `vehicles.hangar_id`, `state`,
`battery_pct`, `last_seen_at` and `position`.

A new vehicle stands docked in its home hangar (unavailable without one: nobody said where it is). While
a dispatch flies, its runner (`app.jobs.dispatching`) reports the vehicle's telemetry (`observe`: battery,
position, last seen) and the dispatch's events (`after_event`: flying once airborne, docked where it
landed, charging while its hangar swaps the battery, unavailable when the link is lost or the dispatch
failed outside any hangar). An operator may say where it stands or take it out of service (`place`)."""

from __future__ import annotations

from collections.abc import Iterable
from datetime import datetime
from typing import Any

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from app.errors import Conflict, InvalidInput
from app.models import Dispatch, Hangar, Vehicle
from app.models.status import DISPATCH_ACTIVE, VehicleState
from app.services import pads
from mission.geodesy import distance_m

AT_HANGAR_M = 25.0
"""A landed vehicle this close to a hangar stands in it."""

PLACEABLE = (VehicleState.DOCKED, VehicleState.UNAVAILABLE)
"""The states an operator may set: the others only a flying dispatch knows."""


def initial(vehicle: Vehicle) -> None:
    """A vehicle never flown stands in its home hangar, docked; without one it is unavailable."""
    vehicle.hangar_id = vehicle.home_hangar_id
    vehicle.state = VehicleState.DOCKED if vehicle.home_hangar_id is not None else VehicleState.UNAVAILABLE


def set_state(session: Session, vehicle_id: int, state: VehicleState, hangar_id: int | None) -> None:
    """Write what the vehicle does and the hangar it stands in, and the pad it holds with it (flushed;
    the caller commits): in the air it keeps only the pad it was cleared onto (`app.services.pads`)."""
    session.execute(update(Vehicle).where(Vehicle.id == vehicle_id).values(state=state, hangar_id=hangar_id))
    if state == VehicleState.FLYING:
        pads.took_off(session, vehicle_id)
    else:
        pads.stand(session, vehicle_id, hangar_id)


def hold_pad(session: Session, vehicle: Vehicle) -> None:
    """A vehicle just stored holds a pad where it stands."""
    pads.stand(session, vehicle.id, vehicle.hangar_id)


def observe(
    session: Session, vehicle_id: int, at: datetime, battery_fraction: float | None, position: dict[str, Any]
) -> None:
    """Write the vehicle's latest report: when it was heard, its battery (None: unknown) and position."""
    battery = None if battery_fraction is None else round(100.0 * battery_fraction, 1)
    session.execute(
        update(Vehicle)
        .where(Vehicle.id == vehicle_id)
        .values(last_seen_at=at, battery_pct=battery, position=position)
    )


def _hangar_id(session: Session, name: object) -> int | None:
    return session.scalar(select(Hangar.id).where(Hangar.name == str(name)))


def standing_in(telemetry: dict[str, Any] | None, hangars: Iterable[tuple[str, float, float]]) -> str | None:
    """The hangar (of `hangars`: name, lat, lon) a vehicle whose latest report is `telemetry` stands in:
    the nearest, on the ground within `AT_HANGAR_M`; None when it is elsewhere or never reported."""
    if telemetry is None or telemetry.get("landed_state") != "ON_GROUND":
        return None
    lat, lon = telemetry["latitude_deg"], telemetry["longitude_deg"]
    d, name = min(((distance_m(lat, lon, h_lat, h_lon), h) for h, h_lat, h_lon in hangars), default=(0, None))
    return name if name is not None and d <= AT_HANGAR_M else None


def after_event(
    session: Session,
    vehicle_id: int,
    kind: str,
    detail: dict[str, Any],
    telemetry: dict[str, Any] | None,
    hangars: Iterable[tuple[str, float, float]],
) -> None:
    """Follow a dispatch event of `kind` (its `detail`; `telemetry` the dispatch's latest report, and
    `hangars` its plan's, to tell where a failed dispatch left the vehicle). Other events change
    nothing."""
    if kind == "airborne" or (kind == "link regained" and detail.get("in_air")):
        set_state(session, vehicle_id, VehicleState.FLYING, None)
    elif kind in ("landed", "done", "abort: landed", "diverted: landed") and "hangar" in detail:
        set_state(session, vehicle_id, VehicleState.DOCKED, _hangar_id(session, detail["hangar"]))
    elif kind == "battery swap":
        set_state(session, vehicle_id, VehicleState.CHARGING, _hangar_id(session, detail["hangar"]))
    elif kind == "link lost":
        set_state(session, vehicle_id, VehicleState.UNAVAILABLE, None)
    elif kind == "dispatch failed":
        if telemetry is None:  # it never took off in this dispatch: it stands where it stood
            hangar_id = session.scalar(select(Vehicle.hangar_id).where(Vehicle.id == vehicle_id))
        else:
            name = standing_in(telemetry, hangars)
            hangar_id = None if name is None else _hangar_id(session, name)
        state = VehicleState.DOCKED if hangar_id is not None else VehicleState.UNAVAILABLE
        set_state(session, vehicle_id, state, hangar_id)


def place(session: Session, vehicle: Vehicle, changes: dict[str, Any]) -> None:
    """An operator's word on where the vehicle stands (`hangar_id`, e.g. it was carried to another dock;
    null: in none) and what it does (`state`: docked or unavailable, e.g. taken out of service); a hangar
    alone means docked there. Refused while a dispatch has the vehicle: its runner writes them then."""
    if "hangar_id" not in changes and "state" not in changes:
        return
    field = "state" if "state" in changes else "hangar_id"
    busy = session.scalar(
        select(Dispatch.id).where(Dispatch.vehicle_id == vehicle.id, Dispatch.status.in_(DISPATCH_ACTIVE))
    )
    if busy is not None:
        raise Conflict(f"{field}: vehicle {vehicle.id} is flying dispatch {busy}, which says where it is")
    state = changes.get("state", VehicleState.DOCKED)
    if state not in PLACEABLE:
        raise InvalidInput(
            f"state: an operator may set {' or '.join(PLACEABLE)}, not {state} (a dispatch sets it)", "state"
        )
    where = changes.get("hangar_id", vehicle.hangar_id)
    if state == VehicleState.DOCKED and where is None:
        raise InvalidInput(
            f"{field}: a docked vehicle stands in a hangar; vehicle {vehicle.id} stands in none: name "
            "hangar_id, or set state unavailable",
            field,
        )
    vehicle.hangar_id, vehicle.state = where, VehicleState(state)
    session.flush()
    pads.stand(session, vehicle.id, where)
