"""One mission per sortie: take off at the departure hangar, inspect each tower, transit, land.

The geometry is the plan's flight model (`MissionPlan.flight`, `planner.flight.Flight`), the one the
planner priced the sorties with: the take-off climbs over the departure hangar's pad to its working
altitude (pad + `transit_height_m`); for each tower: point the gimbal at its mid-height, fly to its
approach point (`standoff_m` from the tower on `standoff_bearing_deg`, at its top + `clearance_m`),
start photos, hold for its inspection time, stop photos; then fly to over the arrival hangar at its
working altitude and land. Each leg climbs or descends as it goes (PX4 flies both at once); over
terrain, a leg the plan's survey raised (`mission.terrain`) flies through its via points. (No orbit:
a PX4 multicopter hovers at a NAV_LOITER_TIME's centre, over the tower top, whatever its radius.) The
landing asks for precision landing only where the arrival hangar has a landing target: without one PX4
searches for it before touching down. Altitudes are AMSL (see `mission.items`), from each tower's own
ground elevation and each hangar's pad, so hangars and towers may stand at different heights.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from mission.items import (
    ChangeSpeed,
    GimbalNeutral,
    Land,
    MissionItem,
    PointGimbalAt,
    RawItem,
    StartPhotos,
    StopPhotos,
    Takeoff,
    Waypoint,
    to_raw,
)
from mission.plan import GeoHangar, GeoSortie, GeoTower, GeoVia, MissionPlan, UavProfile
from mission.terrain import approach, leg_via
from planner.flight import Flight


@dataclass(frozen=True)
class MissionOptions:
    """How sorties become missions beyond their flight geometry (which is the plan's `Flight`)."""

    photo_interval_s: float = 2.0
    precision_landing: bool = True
    """Precision landing at hangars that have a landing target (off: never)."""

    def __post_init__(self) -> None:
        if not self.photo_interval_s > 0:
            raise ValueError(f"mission option photo_interval_s must be > 0, got {self.photo_interval_s}")


@dataclass(frozen=True)
class Inspection:
    """Which item of a mission holds at which tower."""

    tower: GeoTower
    item_index: int


@dataclass(frozen=True)
class SortieMission:
    """The mission of one sortie, with the index of each tower's inspection item."""

    number: int
    sortie: GeoSortie
    items: tuple[MissionItem, ...]
    inspections: tuple[Inspection, ...]
    takeoff_altitude_amsl_m: float

    def raw(self) -> list[RawItem]:
        return to_raw(self.items)


def working_altitude(hangar: GeoHangar, flight: Flight) -> float:
    """A hangar's working altitude AMSL: where the take-off climbs to and the landing descends from."""
    return hangar.elevation_m + flight.transit_height_m


def approach_point(tower: GeoTower, flight: Flight) -> tuple[float, float]:
    """Where the UAV holds to inspect `tower`: `standoff_m` from it on `standoff_bearing_deg`."""
    return approach(tower.lat_deg, tower.lon_deg, flight)


def build_sortie(
    sortie: GeoSortie,
    uav: UavProfile,
    flight: Flight,
    options: MissionOptions,
    number: int = 1,
    terrain: Mapping[tuple[str, str], GeoVia] | None = None,
) -> SortieMission:
    """The mission of `sortie` (typed items), ending in a landing at its arrival hangar; over `terrain`
    (the plan's surveyed legs, `MissionPlan.terrain`) a leg raised over the ground flies its via points
    as waypoints."""
    start, end = sortie.from_hangar, sortie.to_hangar
    takeoff = working_altitude(start, flight)
    items: list[MissionItem] = [
        Takeoff(start.lat_deg, start.lon_deg, takeoff),
        ChangeSpeed(uav.cruise_speed_mps),
    ]
    here = start.id

    def lift(to: str) -> None:
        nonlocal here
        if terrain is not None:
            items.extend(Waypoint(*via) for via in leg_via(terrain, here, to))
        here = to

    inspections: list[Inspection] = []
    for tower in sortie.towers:
        approach = approach_point(tower, flight)
        altitude = tower.top_amsl_m + flight.clearance_m
        lift(tower.id)
        items.append(
            PointGimbalAt(tower.lat_deg, tower.lon_deg, tower.ground_elevation_m + tower.height_m / 2)
        )
        items.append(Waypoint(*approach, altitude))
        items.append(StartPhotos(options.photo_interval_s))
        inspections.append(Inspection(tower, len(items)))
        items.append(Waypoint(*approach, altitude, hold_s=tower.inspect_s))
        items.append(StopPhotos())
    if sortie.towers:
        items.append(GimbalNeutral())
    lift(end.id)
    items.append(Waypoint(end.lat_deg, end.lon_deg, working_altitude(end, flight)))
    items.append(
        Land(end.lat_deg, end.lon_deg, end.elevation_m, options.precision_landing and end.landing_target)
    )
    return SortieMission(number, sortie, tuple(items), tuple(inspections), takeoff)


def build_plan(plan: MissionPlan, options: MissionOptions | None = None) -> list[SortieMission]:
    """One mission per sortie of `plan`, numbered from 1."""
    opts = options or MissionOptions()
    return [
        build_sortie(s, plan.uav, plan.flight, opts, k, plan.terrain) for k, s in enumerate(plan.sorties, 1)
    ]


def land_at(
    hangar: GeoHangar, altitude_amsl_m: float, via: Sequence[tuple[float, float, float]] = ()
) -> list[MissionItem]:
    """A mission that flies over the `via` points (lat, lon, altitude AMSL: a path over the terrain) to
    `altitude_amsl_m` over a hangar and lands in it (abort, divert)."""
    return [
        *(Waypoint(lat, lon, alt) for lat, lon, alt in via),
        Waypoint(hangar.lat_deg, hangar.lon_deg, max(altitude_amsl_m, hangar.elevation_m + 2.0)),
        Land(hangar.lat_deg, hangar.lon_deg, hangar.elevation_m, hangar.landing_target),
    ]
