"""Mission items priced by the one flight model (`planner.flight`), and the PX4 parameters it reads.

The plan's missions are priced with the plan's own `Flight` (what the planner assumed, so the pre-upload
check and the planner agree); once the vehicle's parameters are read (`VehicleParams.read`, MAVSDK's
param plugin) the same functions price them as that vehicle flies them: `VehicleParams.flight` maps
PX4's climb and descent rates, acceleration, acceptance radius and landing profile onto a `Flight`, and
the commanded speed (DO_CHANGE_SPEED, else `MPC_XY_CRUISE`) is capped at `MPC_XY_VEL_MAX`. The
constants below are measured on PX4 SITL: spool-up and take-off ramp, and touch-down detection.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

from mission.geodesy import bearing_deg, distance_m
from mission.items import ChangeSpeed, Land, MissionItem, Takeoff, Waypoint
from planner.flight import Flight, descent_s, leg_s, level_s

TAKEOFF_OVERHEAD_S = 12.0
"""Arming to the take-off climb at full rate (spool-up, PX4's take-off ramp); PX4 SITL: 11-14 s."""
LAND_DETECT_S = 8.0
"""Touch-down to disarmed beyond `COM_DISARM_LAND` (PX4's land detector), PX4 SITL: 7-10 s."""


@dataclass(frozen=True)
class VehicleParams:
    """The PX4 parameters a mission's timing depends on, and its link-loss and low-battery failsafes
    (PX4 v1.17 defaults; names are PX4's)."""

    MPC_XY_CRUISE: float = 5.0
    MPC_XY_VEL_MAX: float = 12.0
    MPC_Z_V_AUTO_UP: float = 3.0
    MPC_Z_V_AUTO_DN: float = 1.5
    MPC_Z_VEL_MAX_UP: float = 3.0
    MPC_Z_VEL_MAX_DN: float = 1.5
    MPC_TKO_SPEED: float = 1.5
    MPC_LAND_SPEED: float = 0.7
    MPC_LAND_ALT1: float = 10.0
    MPC_LAND_ALT2: float = 5.0
    MPC_ACC_HOR: float = 3.0
    NAV_ACC_RAD: float = 2.0
    COM_DISARM_LAND: float = 2.0
    PLD_SRCH_TOUT: float = 10.0
    NAV_DLL_ACT: float = 0.0
    """What PX4 does on a lost data link: 0 nothing (the mission flies on), 1 hold, 2 return, 3 land,
    5 terminate, 6 disarm."""
    COM_DL_LOSS_T: float = 10.0
    """Seconds without the ground station before PX4 calls the data link lost."""
    BAT_LOW_THR: float = 0.15
    """PX4 warns of a low battery below this fraction ..."""
    BAT_CRIT_THR: float = 0.07
    """... and acts below this one as `COM_LOW_BAT_ACT` says: 0 warns only, 2 lands, 3 returns (and
    lands below BAT_EMERGEN_THR)."""
    COM_LOW_BAT_ACT: float = 3.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"vehicle parameter {f.name} must be finite and >= 0, got {value}")

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @property
    def climb_mps(self) -> float:
        return max(min(self.MPC_Z_V_AUTO_UP, self.MPC_Z_VEL_MAX_UP), 0.1)

    @property
    def descent_mps(self) -> float:
        return max(min(self.MPC_Z_V_AUTO_DN, self.MPC_Z_VEL_MAX_DN), 0.1)

    def speed_mps(self, commanded: float | None) -> float:
        """The horizontal speed flown for a commanded one (None: the vehicle's default cruise)."""
        want = self.MPC_XY_CRUISE if commanded is None or commanded <= 0 else commanded
        return max(min(want, self.MPC_XY_VEL_MAX), 0.1)

    def flight(self, base: Flight) -> Flight:
        """`base` (the plan's mission geometry) flown with this vehicle's rates and landing profile."""
        return replace(
            base,
            climb_mps=self.climb_mps,
            descent_mps=self.descent_mps,
            acceleration_mps2=self.MPC_ACC_HOR,
            accept_radius_m=self.NAV_ACC_RAD,
            takeoff_overhead_s=TAKEOFF_OVERHEAD_S,
            land_alt1_m=self.MPC_LAND_ALT1,
            land_alt2_m=self.MPC_LAND_ALT2,
            land_speed_mps=max(self.MPC_LAND_SPEED, 0.05),
            land_detect_s=LAND_DETECT_S + self.COM_DISARM_LAND,
            precision_search_s=self.PLD_SRCH_TOUT,
        )


@dataclass(frozen=True)
class Leg:
    """The flight to (and hold at) one item: `time_s` for it, `cumulative_s` since take-off."""

    item_index: int
    time_s: float
    cumulative_s: float


def legs(
    items: Sequence[MissionItem],
    start: tuple[float, float, float],
    flight: Flight,
    cruise_mps: float,
    *,
    max_speed_mps: float = math.inf,
    wind: tuple[float, float] = (0.0, 0.0),
) -> list[Leg]:
    """Legs of `items` flown from `start` (lat, lon, altitude AMSL of the pad) with `flight`, arming to
    disarmed: at `cruise_mps` until a DO_CHANGE_SPEED, capped at `max_speed_mps`, in `wind` (east,
    north, m/s). Each leg is `planner.flight.leg_s` on its geodesic length and bearing; the take-off adds
    its overhead to the climb, the landing its descent profile, detection and any precision search."""
    lat, lon, alt = start
    speed = min(cruise_mps, max_speed_mps)
    total = 0.0
    out: list[Leg] = []
    for k, item in enumerate(items):
        if isinstance(item, ChangeSpeed):
            if item.speed_mps > 0:
                speed = min(item.speed_mps, max_speed_mps)
            continue
        if not isinstance(item, Takeoff | Waypoint | Land):
            continue
        fm = flight.vector(speed, wind)
        ground = distance_m(lat, lon, item.latitude_deg, item.longitude_deg)
        b = math.radians(bearing_deg(lat, lon, item.latitude_deg, item.longitude_deg)) if ground > 0 else 0.0
        dx, dy, dz = ground * math.sin(b), ground * math.cos(b), item.altitude_amsl_m - alt
        if isinstance(item, Takeoff):
            time = flight.takeoff_overhead_s + float(leg_s(fm, dx, dy, dz))
        elif isinstance(item, Land):
            search = flight.precision_search_s if item.precision else 0.0
            level = float(level_s(fm, ground, speed)) if ground > 0 else 0.0
            time = level + search + descent_s(flight, -dz) + flight.land_detect_s
        else:
            time = float(leg_s(fm, dx, dy, dz)) + item.hold_s
        total += time
        out.append(Leg(k, time, total))
        lat, lon, alt = item.latitude_deg, item.longitude_deg, item.altitude_amsl_m
    return out
