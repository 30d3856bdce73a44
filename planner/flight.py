"""The one flight model: the time of every leg of a sortie from its 3-D geometry and the wind.

The planner prices sorties with it and the mission's checks price the mission items with the same
functions, so "feasible" means the same thing on both sides. Energy is time in the air. A leg flies
stop to stop (a PX4 multicopter stops at every waypoint) between two working points:

- a hangar's is over its pad at `transit_height_m`: the take-off climbs there vertically
  (`takeoff_overhead_s` for arming, spool-up and PX4's take-off ramp, then `climb_mps`), and the landing
  descends from there (`descent_mps` down to `land_alt1_m`, slowing to `land_speed_mps` at `land_alt2_m`,
  then `land_detect_s` to touch-down detection and disarming; `precision_search_s` more where the
  hangar asks for precision landing);
- a tower's is its approach point, `standoff_m` from the tower on the bearing `standoff_bearing_deg`, at
  its top plus `clearance_m`; the inspection holds there.

A leg takes the longer of its horizontal and vertical times (PX4 flies both at once). Horizontally it
runs at the ground speed the wind triangle gives for the air speed `cruise_mps`, plus `v / (a / 2)` for
stopping and starting (`acceleration_mps2` is PX4's `MPC_ACC_HOR`; its jerk-limited ramps make the
effective rate about half); vertically at `climb_mps` or `descent_mps`. Where a DEM was surveyed
(`planner.terrain`), a leg that would not clear the ground flies through its via points instead (each
part a leg as above), and a leg left out of the survey is not flown.

Without a `Flight` (the paper's model) legs are flat straight lines at cruise speed (in the wind, if
any), take-off and landing cost the UAV's fixed `takeoff_s` and `landing_s`, and no stop costs
anything. The kernels take the model as a small vector (`Flight.vector`) and the working points as
an array (x, y, altitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

BLOCKED_S = 1e9
"""The time of a leg that may not be flown: beyond any battery, and finite so that sums stay numbers."""

# the kernel vector: cruise air speed, climb, descent, effective acceleration, acceptance radius, wind,
# FLAT (1.0 for the paper's calm flat model, where a leg's time is its length over the cruise speed) and
# TERRAIN (1.0 where the legs were surveyed against a DEM, `planner.terrain`)
CRUISE, CLIMB, DESCENT, ACC, ACCEPT, WIND_E, WIND_N, FLAT, TERRAIN = range(9)


@dataclass(frozen=True)
class Flight:
    """How the vehicle flies a sortie in three dimensions (defaults: PX4 v1.17's multicopter parameters
    and towerpatrol's mission options). The air speed is the UAV's cruise speed; the wind is the
    instance's (weather, not vehicle)."""

    climb_mps: float = 3.0
    descent_mps: float = 1.5
    acceleration_mps2: float = 3.0
    accept_radius_m: float = 2.0
    takeoff_overhead_s: float = 12.0
    land_alt1_m: float = 10.0
    land_alt2_m: float = 5.0
    land_speed_mps: float = 0.7
    land_detect_s: float = 10.0
    precision_search_s: float = 10.0
    transit_height_m: float = 60.0
    clearance_m: float = 10.0
    standoff_m: float = 15.0
    standoff_bearing_deg: float = 180.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"flight.{f.name} must be finite, got {value}")
            if f.name != "standoff_bearing_deg" and value < 0:
                raise ValueError(f"flight.{f.name} must be >= 0, got {value}")
        for name in ("climb_mps", "descent_mps", "land_speed_mps", "transit_height_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"flight.{name} must be > 0, got {getattr(self, name)}")

    def vector(self, cruise_mps: float, wind: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """The kernel form of this model at air speed `cruise_mps` in `wind` (`wind_vector`)."""
        return np.array(
            [
                cruise_mps,
                self.climb_mps,
                self.descent_mps,
                self.acceleration_mps2 / 2,
                self.accept_radius_m,
                *wind,
                0.0,
                0.0,
            ],
            dtype=np.float64,
        )

    def standoff_xy(self) -> tuple[float, float]:
        """The approach point's offset from its tower on a local plane (east, north) in metres."""
        b = math.radians(self.standoff_bearing_deg)
        return self.standoff_m * math.sin(b), self.standoff_m * math.cos(b)

    def takeoff_s(self) -> float:
        """Arming to the hangar's working point: the overhead, then the climb."""
        return self.takeoff_overhead_s + self.transit_height_m / self.climb_mps

    def landing_s(self, precision: bool) -> float:
        """The hangar's working point to disarmed on the pad."""
        search = self.precision_search_s if precision else 0.0
        return search + descent_s(self, self.transit_height_m) + self.land_detect_s


def flat_vector(cruise_mps: float, wind: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """The paper's model as a kernel vector: level legs at cruise speed, stops and climbs cost nothing."""
    flat = 1.0 if wind == (0.0, 0.0) else 0.0
    return np.array([cruise_mps, math.inf, math.inf, 0.0, 0.0, *wind, flat, 0.0], dtype=np.float64)


def wind_vector(speed_mps: float, from_deg: float) -> tuple[float, float]:
    """A wind given as forecasts give it (speed, where it blows from, clockwise from north) as the
    vector (east, north) the air moves along, m/s."""
    to = math.radians(from_deg + 180.0)
    return speed_mps * math.sin(to), speed_mps * math.cos(to)


def descent_s(flight: Flight, height_m: float) -> float:
    """Descending `height_m` to the ground: the descent rate, slowing linearly in height between
    `land_alt1_m` and `land_alt2_m` to the landing speed, which it keeps to touch-down."""
    v_auto, v_land = flight.descent_mps, max(flight.land_speed_mps, 0.05)
    alt1 = max(flight.land_alt1_m, flight.land_alt2_m)
    alt2 = min(flight.land_alt2_m, alt1)
    h = max(height_m, 0.0)
    t = max(h - alt1, 0.0) / v_auto
    band = min(h, alt1) - min(h, alt2)
    if band > 0:
        top = min(h, alt1)
        v_top = v_land + (v_auto - v_land) * (top - alt2) / max(alt1 - alt2, 1e-9)
        t += band * math.log(v_top / v_land) / (v_top - v_land) if v_top != v_land else band / v_land
    return t + min(h, alt2) / v_land


@njit(cache=True, nogil=True)
def ground_speed(fm, dx, dy):
    """Speed over the ground along (dx, dy) flying at `fm`'s air speed in its wind; 0 when the wind
    is too strong to make way."""
    v = fm[CRUISE]
    if fm[WIND_E] == 0.0 and fm[WIND_N] == 0.0:
        return v
    d = math.sqrt(dx * dx + dy * dy)
    if d == 0.0:
        return v
    ux = dx / d
    uy = dy / d
    along = fm[WIND_E] * ux + fm[WIND_N] * uy
    cross = fm[WIND_N] * ux - fm[WIND_E] * uy
    disc = v * v - cross * cross
    if disc <= 0.0:
        return 0.0
    return max(along + math.sqrt(disc), 0.0)


@njit(cache=True, nogil=True)
def level_s(fm, ground_m, speed):
    """A stop-to-stop horizontal leg of `ground_m` at `speed`: cruise plus stopping and starting."""
    if ground_m <= 0.0:
        return 0.0
    if speed <= 0.0:
        return np.inf
    a = fm[ACC]
    if a <= 0.0 or ground_m <= fm[ACCEPT]:
        return ground_m / speed
    ramp = speed * speed / a
    if ground_m >= ramp:
        return ground_m / speed + speed / a
    return 2.0 * math.sqrt(ground_m / a)


@njit(cache=True, nogil=True)
def vertical_s(fm, dz):
    """Climbing (dz > 0) or descending `dz` metres."""
    if dz > 0.0:
        return dz / fm[CLIMB]
    return -dz / fm[DESCENT]


@njit(cache=True, nogil=True)
def leg_s(fm, dx, dy, dz):
    """One leg between two working points (dx east, dy north, dz up, metres)."""
    ground = math.sqrt(dx * dx + dy * dy)
    return max(level_s(fm, ground, ground_speed(fm, dx, dy)), vertical_s(fm, dz))


@njit(cache=True, nogil=True, inline="always")
def node_leg_s(fm, wp, lift, p, q):
    """The leg from node p's working point to node q's (rows of `wp`: x, y, altitude); where the legs
    were surveyed against terrain, its time from `lift` (`planner.terrain.TerrainLegs.table`), and
    `BLOCKED_S` if it was not surveyed. Inlined: a call per leg that takes arrays costs more than the
    leg."""
    if fm[TERRAIN] != 0.0:
        for k in range(lift.shape[1]):
            other = lift[p, k, 0]
            if other < 0.0:
                break
            if other == q:
                return lift[p, k, 1]
        return BLOCKED_S
    return leg_s(fm, wp[q, 0] - wp[p, 0], wp[q, 1] - wp[p, 1], wp[q, 2] - wp[p, 2])
