"""One mission per sortie: take off at the departure hangar, inspect each tower, transit, land.

For each tower: point the gimbal at the tower's mid-height, fly to an approach point `standoff_m` from the
tower (on the side the UAV arrives from) at tower top + `clearance_m`, start photos, hold for its
inspection time, stop photos. (No orbit: a PX4 multicopter hovers at a NAV_LOITER_TIME's centre, over the
tower top, whatever its radius.) The landing asks for precision landing only where the arrival hangar has
a landing target: without one PX4 searches for it before touching down. Altitudes are AMSL (see
`mission.items`), from each tower's own ground elevation, so hangars and towers may stand at different
heights.
"""

from __future__ import annotations

from dataclasses import dataclass

from mission.geodesy import bearing_deg, distance_m, offset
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
from mission.plan import GeoHangar, GeoSortie, GeoTower, MissionPlan, UavProfile


@dataclass(frozen=True)
class MissionOptions:
    """How sorties become missions; heights in metres."""

    transit_height_m: float = 60.0
    """Transit altitude above the higher of the two hangars (raised to clear every tower top)."""
    clearance_m: float = 10.0
    """Approach altitude above the tower top."""
    standoff_m: float = 15.0
    """Horizontal distance of the approach point from the tower."""
    photo_interval_s: float = 2.0
    precision_landing: bool = True
    """Precision landing at hangars that have a landing target (off: never)."""

    def __post_init__(self) -> None:
        for name in ("transit_height_m", "clearance_m", "photo_interval_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"mission option {name} must be > 0, got {getattr(self, name)}")
        if not self.standoff_m >= 0:
            raise ValueError(f"mission option standoff_m must be >= 0, got {self.standoff_m}")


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
    transit_altitude_amsl_m: float

    def raw(self) -> list[RawItem]:
        return to_raw(self.items)


def transit_altitude(sortie: GeoSortie, options: MissionOptions) -> float:
    """Transit altitude AMSL: above both hangars by `transit_height_m`, and above every tower top."""
    hangars = max(sortie.from_hangar.elevation_m, sortie.to_hangar.elevation_m) + options.transit_height_m
    tops = [t.top_amsl_m + options.clearance_m for t in sortie.towers]
    return max([hangars, *tops])


def build_sortie(
    sortie: GeoSortie, uav: UavProfile, options: MissionOptions, number: int = 1
) -> SortieMission:
    """The mission of `sortie` (typed items), ending in a landing at its arrival hangar."""
    start, end = sortie.from_hangar, sortie.to_hangar
    transit = transit_altitude(sortie, options)
    items: list[MissionItem] = [
        Takeoff(start.lat_deg, start.lon_deg, transit),
        ChangeSpeed(uav.cruise_speed_mps),
    ]
    inspections: list[Inspection] = []
    prev = (start.lat_deg, start.lon_deg)
    for tower in sortie.towers:
        here = (tower.lat_deg, tower.lon_deg)
        toward_prev = bearing_deg(*here, *prev) if distance_m(*here, *prev) > 0.5 else 0.0
        approach = offset(*here, toward_prev, options.standoff_m) if options.standoff_m > 0 else here
        altitude = tower.top_amsl_m + options.clearance_m
        items.append(PointGimbalAt(*here, tower.ground_elevation_m + tower.height_m / 2))
        items.append(Waypoint(*approach, altitude))
        items.append(StartPhotos(options.photo_interval_s))
        inspections.append(Inspection(tower, len(items)))
        items.append(Waypoint(*approach, altitude, hold_s=tower.inspect_s))
        items.append(StopPhotos())
        prev = approach
    if sortie.towers:
        items.append(GimbalNeutral())
    items.append(Waypoint(end.lat_deg, end.lon_deg, transit))
    items.append(
        Land(end.lat_deg, end.lon_deg, end.elevation_m, options.precision_landing and end.landing_target)
    )
    return SortieMission(number, sortie, tuple(items), tuple(inspections), transit)


def build_plan(plan: MissionPlan, options: MissionOptions | None = None) -> list[SortieMission]:
    """One mission per sortie of `plan`, numbered from 1."""
    opts = options or MissionOptions()
    return [build_sortie(s, plan.uav, opts, k) for k, s in enumerate(plan.sorties, 1)]


def land_at(hangar: GeoHangar, altitude_amsl_m: float) -> list[MissionItem]:
    """A two-item mission that flies at `altitude_amsl_m` over a hangar and lands in it (abort)."""
    return [
        Waypoint(hangar.lat_deg, hangar.lon_deg, max(altitude_amsl_m, hangar.elevation_m + 2.0)),
        Land(hangar.lat_deg, hangar.lon_deg, hangar.elevation_m, hangar.landing_target),
    ]
