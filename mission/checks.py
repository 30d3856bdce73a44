"""Checks run on every mission before anything is sent: altitude limits, energy with reserve, geofence.

The energy check prices the mission's own items with the plan's flight model (`mission.flight.legs`,
the functions the planner priced the sortie with), not the planner's sortie figures, so a mission that
climbs higher or detours further than planned is caught.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from shapely.geometry import LineString, Point, Polygon

from mission.build import SortieMission
from mission.flight import Leg, legs
from mission.geodesy import distance_m
from mission.items import Land, MissionItem, PointGimbalAt, Takeoff, Waypoint
from mission.plan import MissionPlan
from mission.terrain import GroundProfile, straight_gap

PROJECTION_TOLERANCE = 1e-4
"""The planner measures legs on a local plane (azimuthal equidistant), the check on the ellipsoid: over
a line of a few hundred kilometres they differ by less than 1e-5 of a sortie's time."""


class MissionCheckError(ValueError):
    """A mission that must not be sent; `problems` names each broken rule."""

    def __init__(self, problems: list[str]):
        super().__init__("mission check failed:\n  " + "\n  ".join(problems))
        self.problems = problems


@dataclass(frozen=True)
class Limits:
    """`max_height_m` above the ground below each waypoint (the DEM's, or without one the nearest
    hangar's pad or tower's ground: lines climb mountains, so a ceiling over the sortie's lowest ground
    would ground them);
    `min_clearance_m` over each tower top; `geofence` a polygon of (lat, lon) vertices the whole flight
    path must stay inside; with `terrain` (a DEM), every leg at least `terrain_clearance_m` over the
    ground along it."""

    max_height_m: float = 120.0
    min_clearance_m: float = 5.0
    geofence: tuple[tuple[float, float], ...] | None = None
    terrain: GroundProfile | None = None
    terrain_clearance_m: float = 20.0

    def __post_init__(self) -> None:
        if not self.max_height_m > 0 or not self.min_clearance_m >= 0 or not self.terrain_clearance_m >= 0:
            raise ValueError("limits: max_height_m must be > 0, min_clearance_m and terrain_clearance_m >= 0")
        if self.geofence is not None and len(self.geofence) < 3:
            raise ValueError(f"limits: a geofence needs at least 3 vertices, got {len(self.geofence)}")


def _describe(mission: SortieMission, index: int) -> str:
    for ins in mission.inspections:
        if ins.item_index == index:
            return f"item {index} (inspection of tower '{ins.tower.id}')"
    return f"item {index} ({type(mission.items[index]).__name__})"


def _ground_below(mission: SortieMission, lat: float, lon: float, terrain: GroundProfile | None) -> float:
    """The ground under a point of the sortie: the DEM's where there is one, else that of the nearest of
    its hangars and towers."""
    if terrain is not None:
        try:
            return float(terrain.profile(lat, lon, lat, lon)[0])
        except ValueError:
            pass  # off the DEM: `check_terrain` says so
    s = mission.sortie
    points = [
        (s.from_hangar.lat_deg, s.from_hangar.lon_deg, s.from_hangar.elevation_m),
        (s.to_hangar.lat_deg, s.to_hangar.lon_deg, s.to_hangar.elevation_m),
        *((t.lat_deg, t.lon_deg, t.ground_elevation_m) for t in s.towers),
    ]
    return min(points, key=lambda p: distance_m(lat, lon, p[0], p[1]))[2]


def check_altitudes(mission: SortieMission, limits: Limits) -> list[str]:
    """Every flown item below the ceiling over its ground; every inspection at least `min_clearance_m`
    over its tower."""
    problems = []
    for k, item in enumerate(mission.items):
        if not isinstance(item, Takeoff | Waypoint):
            continue
        ground = _ground_below(mission, item.latitude_deg, item.longitude_deg, limits.terrain)
        ceiling = ground + limits.max_height_m
        if item.altitude_amsl_m > ceiling + 1e-6:
            problems.append(
                f"sortie {mission.number} {_describe(mission, k)}: altitude "
                f"{item.altitude_amsl_m:.1f} m AMSL is above the ceiling {ceiling:.1f} m "
                f"({limits.max_height_m:.0f} m over the ground below)"
            )
    for ins in mission.inspections:
        item = mission.items[ins.item_index]
        assert isinstance(item, Waypoint)
        floor = ins.tower.top_amsl_m + limits.min_clearance_m
        if item.altitude_amsl_m < floor - 1e-6:
            problems.append(
                f"sortie {mission.number} tower '{ins.tower.id}': inspection altitude "
                f"{item.altitude_amsl_m:.1f} m AMSL is below tower top + clearance ({floor:.1f} m)"
            )
    return problems


def mission_time_s(mission: SortieMission, plan: MissionPlan) -> list[Leg]:
    """The mission's legs priced with the plan's flight model, speed and wind."""
    h = mission.sortie.from_hangar
    start = (h.lat_deg, h.lon_deg, h.elevation_m)
    return legs(mission.items, start, plan.flight, plan.uav.cruise_speed_mps, wind=plan.wind)


def check_energy(mission: SortieMission, plan: MissionPlan) -> list[str]:
    """The whole mission, leg by leg, within the battery with the reserve left on landing."""
    uav = plan.uav
    for leg in mission_time_s(mission, plan):
        if leg.cumulative_s > uav.usable_s * (1 + PROJECTION_TOLERANCE):
            return [
                f"sortie {mission.number} {_describe(mission, leg.item_index)}: {leg.cumulative_s:.1f} s in "
                f"the air by its end, more than the {uav.usable_s:.1f} s usable before the "
                f"{uav.reserve_fraction:.0%} reserve ({uav.endurance_s:.0f} s endurance)"
            ]
    return []


def flight_path(items: Sequence[MissionItem], start: tuple[float, float]) -> list[tuple[float, float]]:
    """The (lat, lon) vertices the vehicle flies through."""
    path = [start]
    for item in items:
        if isinstance(item, Takeoff | Waypoint | Land):
            path.append((item.latitude_deg, item.longitude_deg))
    return path


def check_geofence(mission: SortieMission, limits: Limits) -> list[str]:
    """The flight path and every region of interest inside the geofence polygon."""
    if limits.geofence is None:
        return []
    fence = Polygon([(lon, lat) for lat, lon in limits.geofence])
    if not fence.is_valid:
        return [f"sortie {mission.number}: the geofence polygon is not valid (self-intersecting?)"]
    h = mission.sortie.from_hangar
    problems = []
    for k, item in enumerate(mission.items):
        if not isinstance(item, Takeoff | Waypoint | Land | PointGimbalAt):
            continue
        if not fence.covers(Point(item.longitude_deg, item.latitude_deg)):
            problems.append(f"sortie {mission.number} {_describe(mission, k)}: outside the geofence")
    path = flight_path(mission.items, (h.lat_deg, h.lon_deg))
    if not problems and not fence.covers(LineString([(lon, lat) for lat, lon in path])):
        problems.append(f"sortie {mission.number}: a leg of the flight path leaves the geofence")
    return problems


def check_terrain(mission: SortieMission, limits: Limits) -> list[str]:
    """Each leg between two waypoints (a straight line in 3-D, as PX4 flies it) at least
    `terrain_clearance_m` over the DEM's ground along it (sampled finer than its cells); the take-off and the
    landing, vertical over their pads, are not legs."""
    if limits.terrain is None:
        return []
    h = mission.sortie.from_hangar
    here = (h.lat_deg, h.lon_deg, h.elevation_m)
    problems = []
    for k, item in enumerate(mission.items):
        if not isinstance(item, Takeoff | Waypoint | Land):
            continue
        there = (item.latitude_deg, item.longitude_deg, item.altitude_amsl_m)
        length = distance_m(here[0], here[1], there[0], there[1])
        if length > 1.0 and not isinstance(item, Takeoff | Land):
            try:
                ground = limits.terrain.profile(here[0], here[1], there[0], there[1])
            except ValueError as exc:  # off the DEM, or a void in it
                problems.append(f"sortie {mission.number} leg to {_describe(mission, k)}: no terrain: {exc}")
                here = there
                continue
            gap, worst = straight_gap(ground, here[2], there[2])
            if gap < limits.terrain_clearance_m - 1e-6:
                along = length * worst / max(len(ground) - 1, 1)
                flown = ground[worst] + gap
                problems.append(
                    f"sortie {mission.number} leg to {_describe(mission, k)}: {flown:.0f} m AMSL "
                    f"{along:.0f} m along it, {gap:.0f} m over the ground ({ground[worst]:.0f} m), "
                    f"less than the {limits.terrain_clearance_m:.0f} m terrain clearance"
                )
        here = there
    return problems


def check_mission(mission: SortieMission, plan: MissionPlan, limits: Limits | None = None) -> list[str]:
    """Every problem of one mission of `plan` (empty when it may be sent)."""
    lim = limits or Limits()
    return (
        check_altitudes(mission, lim)
        + check_energy(mission, plan)
        + check_geofence(mission, lim)
        + check_terrain(mission, lim)
    )


def check_missions(
    missions: Sequence[SortieMission], plan: MissionPlan, limits: Limits | None = None
) -> None:
    """Raise `MissionCheckError` listing every problem of every mission, or return when all may fly."""
    problems = [p for m in missions for p in check_mission(m, plan, limits)]
    if problems:
        raise MissionCheckError(problems)
