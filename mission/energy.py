"""Energy of a mission, recomputed from its items: time in the air, item by item.

Energy is time in the air (as in the planner). A leg takes its ground distance at the commanded speed
plus its climb or descent at the profile's vertical rates, added (not overlapped), so the estimate is an
upper bound on what a vehicle flying both at once spends; holds add their time.
"""

from __future__ import annotations

from collections.abc import Sequence

from mission.flight import Leg
from mission.geodesy import distance_m
from mission.items import ChangeSpeed, Land, MissionItem, Takeoff, Waypoint
from mission.plan import UavProfile


def vertical_s(dz_m: float, uav: UavProfile) -> float:
    return dz_m / uav.climb_rate_mps if dz_m > 0 else -dz_m / uav.descent_rate_mps


def mission_legs(
    items: Sequence[MissionItem], start: tuple[float, float, float], uav: UavProfile
) -> list[Leg]:
    """Legs of `items` flown from `start` (lat, lon, altitude AMSL) at cruise speed until told otherwise."""
    lat, lon, alt = start
    speed = uav.cruise_speed_mps
    total = 0.0
    legs: list[Leg] = []
    for k, item in enumerate(items):
        if isinstance(item, ChangeSpeed):
            speed = item.speed_mps if item.speed_mps > 0 else speed
            continue
        if not isinstance(item, Takeoff | Waypoint | Land):
            continue
        ground = distance_m(lat, lon, item.latitude_deg, item.longitude_deg)
        hold = item.hold_s if isinstance(item, Waypoint) else 0.0
        time = ground / speed + vertical_s(item.altitude_amsl_m - alt, uav) + hold
        total += time
        legs.append(Leg(k, time, total))
        lat, lon, alt = item.latitude_deg, item.longitude_deg, item.altitude_amsl_m
    return legs
