"""How a PX4 multicopter flies a mission, from its own parameters: the time of each leg as it flies it.

The planner's profile (`UavProfile`: one cruise speed, climb and descent rates added) is what a plan
assumes; the vehicle flies what its parameters allow. `VehicleParams.read` takes them from the vehicle
(MAVSDK's param plugin); `legs` prices a mission with them, the way PX4 flies it:

- horizontally at the commanded speed (DO_CHANGE_SPEED, else `MPC_XY_CRUISE`) capped at `MPC_XY_VEL_MAX`,
  stopping at every positional item; each stop costs `v / a` with `a` half `MPC_ACC_HOR` (PX4's
  jerk-limited S-curve and its slow-down into the acceptance radius, measured on PX4 SITL: 6 s at 8 m/s,
  7 s at 10.4 m/s);
- a climbing or descending leg takes the longer of its horizontal and vertical times, vertically at
  `MPC_Z_V_AUTO_UP` / `MPC_Z_V_AUTO_DN`;
- take-off: spool-up and PX4's take-off ramp (`TAKEOFF_OVERHEAD_S`), then the climb at `MPC_Z_V_AUTO_UP`;
- landing: a precision landing without a landing target searches `PLD_SRCH_TOUT` s; the descent runs at
  `MPC_Z_V_AUTO_DN` to `MPC_LAND_ALT1` above the ground, slows linearly to `MPC_LAND_SPEED` at
  `MPC_LAND_ALT2` and lands at that speed; touch-down detection and `COM_DISARM_LAND` follow
  (`LAND_DETECT_S`, measured);
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

from mission.geodesy import distance_m
from mission.items import ChangeSpeed, Land, MissionItem, Takeoff, Waypoint

TAKEOFF_OVERHEAD_S = 12.0
"""Arming to the take-off climb at full rate (spool-up, PX4's take-off ramp); PX4 SITL: 11-14 s."""
LAND_DETECT_S = 8.0
"""Touch-down to disarmed beyond `COM_DISARM_LAND` (PX4's land detector), PX4 SITL: 7-10 s."""


@dataclass(frozen=True)
class VehicleParams:
    """The PX4 parameters a mission's timing depends on (PX4 v1.17 defaults; names are PX4's)."""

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

    def level_s(self, ground_m: float, speed: float) -> float:
        """A stop-to-stop leg of `ground_m` at `speed`: cruise plus the cost of stopping and starting."""
        if ground_m <= self.NAV_ACC_RAD:
            return ground_m / speed
        a = max(self.MPC_ACC_HOR / 2, 0.1)
        ramp_m = speed * speed / a  # accelerating and braking, together
        if ground_m >= ramp_m:
            return ground_m / speed + speed / a
        return 2 * math.sqrt(ground_m / a)  # never reaches `speed`: a triangle

    def descent_s(self, height_m: float) -> float:
        """Descending `height_m` to the ground: the auto rate, slowing between LAND_ALT1 and LAND_ALT2."""
        v_auto, v_land = self.descent_mps, max(self.MPC_LAND_SPEED, 0.05)
        alt1 = max(self.MPC_LAND_ALT1, self.MPC_LAND_ALT2)
        alt2 = min(self.MPC_LAND_ALT2, alt1)
        h = max(height_m, 0.0)
        t = max(h - alt1, 0.0) / v_auto
        band = min(h, alt1) - min(h, alt2)  # the part of [alt2, alt1] flown
        if band > 0:  # speed linear in height between alt1 (v_auto) and alt2 (v_land)
            top = min(h, alt1)
            v_top = v_land + (v_auto - v_land) * (top - alt2) / max(alt1 - alt2, 1e-9)
            t += band * math.log(v_top / v_land) / (v_top - v_land) if v_top != v_land else band / v_land
        return t + min(h, alt2) / v_land


@dataclass(frozen=True)
class Leg:
    """The flight to (and hold at) one item: `time_s` for it, `cumulative_s` since take-off."""

    item_index: int
    time_s: float
    cumulative_s: float


def legs(
    items: Sequence[MissionItem], start: tuple[float, float, float], vehicle: VehicleParams
) -> list[Leg]:
    """Legs of `items` flown by a PX4 multicopter with `vehicle`'s parameters from `start` (lat, lon,
    altitude AMSL of the pad), from arming to disarmed after the landing."""
    lat, lon, alt = start
    commanded: float | None = None
    total = 0.0
    out: list[Leg] = []
    for k, item in enumerate(items):
        if isinstance(item, ChangeSpeed):
            commanded = item.speed_mps if item.speed_mps > 0 else commanded
            continue
        if not isinstance(item, Takeoff | Waypoint | Land):
            continue
        speed = vehicle.speed_mps(commanded)
        ground = distance_m(lat, lon, item.latitude_deg, item.longitude_deg)
        dz = item.altitude_amsl_m - alt
        if isinstance(item, Takeoff):
            time = TAKEOFF_OVERHEAD_S + max(dz, 0.0) / vehicle.climb_mps + vehicle.level_s(ground, speed)
        elif isinstance(item, Land):
            search = vehicle.PLD_SRCH_TOUT if item.precision else 0.0
            time = (
                vehicle.level_s(ground, speed)
                + search
                + vehicle.descent_s(-dz)
                + LAND_DETECT_S
                + vehicle.COM_DISARM_LAND
            )
        else:
            vertical = dz / vehicle.climb_mps if dz > 0 else -dz / vehicle.descent_mps
            time = max(vehicle.level_s(ground, speed), vertical) + item.hold_s
        total += time
        out.append(Leg(k, time, total))
        lat, lon, alt = item.latitude_deg, item.longitude_deg, item.altitude_amsl_m
    return out
