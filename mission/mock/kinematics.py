"""The mock's flight: flies the stored mission (or hold, RTL, land, take-off) kinematically.

Point-mass model: ground speed as commanded (the profile's cruise speed, or DO_CHANGE_SPEED), climb and
descent at the profile's vertical rates, both at once. The ground is flat at the home altitude except
where a landing item says otherwise (a hangar at another elevation). Like PX4 it sets home on arming,
disarms 2 s after touching down, and lands when the battery reaches its emergency level.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from mission.geodesy import bearing_deg, distance_m, offset
from mission.items import RawItem
from mission.mock.battery import Battery
from mission.plan import UavProfile

PX4_MODES: dict[str, tuple[int, int]] = {
    "manual": (1, 0),
    "position": (3, 0),
    "takeoff": (4, 2),
    "hold": (4, 3),
    "mission": (4, 4),
    "rtl": (4, 5),
    "land": (4, 6),
}
DISARM_AFTER_LAND_S = 2.0
EMERGENCY_BATTERY = 0.05
DEFAULT_TAKEOFF_HEIGHT_M = 2.5
RTL_HEIGHT_M = 30.0
_ARRIVED_M = 0.05
_RELATIVE_FRAMES = (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


def custom_mode(mode: str) -> int:
    """PX4's custom_mode word of a flight mode: main mode in byte 2, sub mode in byte 3."""
    main, sub = PX4_MODES[mode]
    return (main << 16) | (sub << 24)


def mode_named(main: int, sub: int) -> str | None:
    """The flight mode of PX4 (main, sub) modes, None if the mock does not fly it."""
    for name, (m, s) in PX4_MODES.items():
        if m == main and (s == sub or (m != 4 and sub == 0)):
            return name
    return None


@dataclass
class FlightEvents:
    """What the autopilot wants to hear about (each defaults to doing nothing)."""

    reached: Callable[[int], None] = lambda seq: None
    current: Callable[[int], None] = lambda seq: None
    landed: Callable[[], None] = lambda: None


@dataclass
class Flight:
    """The vehicle's state and the mission it flies; `step` advances it by simulated seconds."""

    home: tuple[float, float, float]
    uav: UavProfile
    battery: Battery
    events: FlightEvents = field(default_factory=FlightEvents)

    def __post_init__(self) -> None:
        self.lat, self.lon, self.alt = self.home
        self.ground_alt = self.home[2]
        self.armed = False
        self.on_ground = True
        self.landing = False
        self.mode = "hold"
        self.speed_mps = self.uav.cruise_speed_mps
        self.velocity_ned = (0.0, 0.0, 0.0)
        self.heading_deg = 0.0
        self.mission: list[RawItem] = []
        self.current = 0
        self.capturing_interval_s: float | None = None
        self.photos = 0.0
        self.roi: tuple[float, float, float] | None = None
        self._hold_left: float | None = None
        self._ground_s = 0.0
        self._target: tuple[float, float, float] | None = None
        self._rtl_phase = 0
        self._flown = False

    # --- commands -------------------------------------------------------------------------------

    def set_mission(self, items: list[RawItem]) -> None:
        self.mission = list(items)
        self.set_current(0)

    def set_current(self, seq: int) -> bool:
        if self.mission and not 0 <= seq < len(self.mission):
            return False
        self.current = seq
        self._hold_left = None
        self.events.current(seq)
        return True

    def set_mode(self, mode: str) -> bool:
        """Switch flight mode as PX4 would allow it; False if refused."""
        if mode == "mission" and not self.mission:
            return False
        if mode == "takeoff":
            if not (self.armed and self.on_ground):
                return False
            self._target = (self.lat, self.lon, self.ground_alt + DEFAULT_TAKEOFF_HEIGHT_M)
        if mode == "rtl":
            self._rtl_phase = 0
        if mode == "mission":
            self._hold_left = None
        self.mode = mode
        return True

    def arm(self) -> bool:
        if self.armed:
            return True
        if not self.on_ground or self.battery.remaining <= EMERGENCY_BATTERY:
            return False
        self.armed = True
        self._ground_s = 0.0
        self._flown = False
        self.home = (self.lat, self.lon, self.alt)
        return True

    def disarm(self, force: bool = False) -> bool:
        if not self.on_ground and not force:
            return False
        self.armed = False
        self.velocity_ned = (0.0, 0.0, 0.0)
        return True

    def takeoff(self, altitude_amsl_m: float | None) -> bool:
        if not self.armed or not self.on_ground:
            return False
        alt = altitude_amsl_m if altitude_amsl_m is not None else self.ground_alt + DEFAULT_TAKEOFF_HEIGHT_M
        self._target = (self.lat, self.lon, alt)
        self.mode = "takeoff"
        return True

    def reposition(self, lat: float, lon: float, alt: float) -> bool:
        """DO_REPOSITION: fly there and hold."""
        if not self.armed or self.on_ground:
            return False
        self._target = (lat, lon, alt)
        self.mode = "hold"
        return True

    # --- simulation -----------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        """Advance `dt` simulated seconds."""
        if not self.armed:
            self.velocity_ned = (0.0, 0.0, 0.0)
            return
        start = (self.lat, self.lon, self.alt)
        total = dt
        for _ in range(10_000):  # each pass ends one item or phase, or spends all of dt
            if dt <= 1e-9 or not self.armed:
                break
            airborne = not self.on_ground
            left = self._advance(dt)
            used = dt - left
            if airborne or not self.on_ground:
                self.battery.drain(used)
            elif self._flown:
                self._ground_s += used
                if self._ground_s >= DISARM_AFTER_LAND_S:
                    self.disarm()
            dt = left
        if self.capturing_interval_s:
            self.photos += total / self.capturing_interval_s
        if not self.on_ground and self.battery.remaining <= EMERGENCY_BATTERY and self.mode != "land":
            self.mode = "land"
        self._set_velocity(start, total)

    def _set_velocity(self, start: tuple[float, float, float], dt: float) -> None:
        d = distance_m(start[0], start[1], self.lat, self.lon)
        if d > 1e-3:
            self.heading_deg = bearing_deg(start[0], start[1], self.lat, self.lon) % 360
        h = math.radians(self.heading_deg)
        v = d / dt if dt > 0 else 0.0
        self.velocity_ned = (v * math.cos(h), v * math.sin(h), -(self.alt - start[2]) / dt if dt > 0 else 0.0)

    def _advance(self, dt: float) -> float:
        """Spend up to `dt` in the current mode; returns the time left over (after a transition)."""
        if self.mode == "mission":
            return self._mission(dt)
        if self.mode == "takeoff":
            assert self._target is not None
            left = self._move_to(*self._target, dt)
            if left > 0 or self._at(*self._target):
                self._target = None
                self.mode = "hold"
            return left
        if self.mode == "hold":
            if self._target is not None:
                left = self._move_to(*self._target, dt)
                if self._at(*self._target):
                    self._target = None
                return left if self._target is not None else 0.0
            return 0.0
        if self.mode == "land":
            return self._descend_to(self.ground_alt, dt)
        if self.mode == "rtl":
            return self._rtl(dt)
        return 0.0  # manual and position modes: the mock has no pilot, so it stays put

    def _at(self, lat: float, lon: float, alt: float) -> bool:
        return distance_m(self.lat, self.lon, lat, lon) < _ARRIVED_M and abs(self.alt - alt) < _ARRIVED_M

    def _move_to(self, lat: float, lon: float, alt: float, dt: float) -> float:
        """Fly toward a point, horizontally and vertically at once; the time left after arriving. From
        the ground it lifts off first, rather than slide along it."""
        d = distance_m(self.lat, self.lon, lat, lon)
        lift = self.ground_alt + DEFAULT_TAKEOFF_HEIGHT_M
        if self.on_ground and d > _ARRIVED_M and alt < lift:
            dt = self._move_to(self.lat, self.lon, lift, dt)
            if dt <= 0:
                return 0.0
        dz = alt - self.alt
        rate = self.uav.climb_rate_mps if dz > 0 else self.uav.descent_rate_mps
        need = max(d / self.speed_mps, abs(dz) / rate)
        if dz > 0 and self.on_ground:
            self.on_ground = False
            self.landing = False
        if need <= dt:
            self.lat, self.lon, self.alt = lat, lon, alt
            return dt - need
        if d > 0:
            self.lat, self.lon = offset(
                self.lat, self.lon, bearing_deg(self.lat, self.lon, lat, lon), d * dt / need
            )
        self.alt += dz * dt / need
        return 0.0

    def _descend_to(self, ground: float, dt: float) -> float:
        if self.on_ground:
            return 0.0
        self.landing = True
        left = self._move_to(self.lat, self.lon, ground, dt)
        if self.alt <= ground + 1e-6:
            self._touch_down(ground)
        return left

    def _touch_down(self, ground: float) -> None:
        self.alt = self.ground_alt = ground
        self.on_ground = True
        self.landing = False
        self._ground_s = 0.0
        self._flown = True
        self.events.landed()

    def _rtl(self, dt: float) -> float:
        home_lat, home_lon, home_alt = self.home
        cruise = max(self.alt, home_alt + RTL_HEIGHT_M)
        if self._rtl_phase == 0:
            left = self._move_to(self.lat, self.lon, cruise, dt)
            self._rtl_phase = 1 if self._at(self.lat, self.lon, cruise) else 0
            return left
        if self._rtl_phase == 1:
            left = self._move_to(home_lat, home_lon, self.alt, dt)
            self._rtl_phase = 2 if self._at(home_lat, home_lon, self.alt) else 1
            return left
        self.ground_alt = home_alt
        return self._descend_to(home_alt, dt)

    # --- missions -------------------------------------------------------------------------------

    def _altitude(self, item: RawItem) -> float:
        return float(item.z) + (self.home[2] if item.frame in _RELATIVE_FRAMES else 0.0)

    def _done(self) -> None:
        seq = self.current
        self._hold_left = None
        self.events.reached(seq)
        if seq + 1 < len(self.mission):
            self.current = seq + 1
            self.events.current(self.current)
        else:
            self.current = len(self.mission)

    def _mission(self, dt: float) -> float:
        if self.current >= len(self.mission):
            return 0.0  # finished: hover in place, or stand on the ground until disarmed
        item = self.mission[self.current]
        c = item.command
        lat, lon, alt = item.latitude_deg, item.longitude_deg, self._altitude(item)
        if c == mavlink.MAV_CMD_NAV_TAKEOFF:
            left = self._move_to(self.lat, self.lon, max(alt, self.alt), dt)
            if self._at(self.lat, self.lon, max(alt, self.alt)):
                self._done()
            return left
        if c == mavlink.MAV_CMD_NAV_WAYPOINT:
            return self._hold_at(lat, lon, alt, float(item.param1), dt)
        if c == mavlink.MAV_CMD_NAV_LOITER_TIME:
            return self._orbit(lat, lon, alt, float(item.param3), float(item.param1), dt)
        if c == mavlink.MAV_CMD_NAV_LAND:
            if not self._at(lat, lon, self.alt) and not self.landing:
                return self._move_to(lat, lon, self.alt, dt)
            self.ground_alt = alt
            left = self._descend_to(alt, dt)
            if self.on_ground:
                self._done()
            return left
        self._do_command(item)
        self._done()
        return dt

    def _do_command(self, item: RawItem) -> None:
        c = item.command
        if c == mavlink.MAV_CMD_DO_CHANGE_SPEED and item.param2 > 0:
            self.speed_mps = float(item.param2)
        elif c == mavlink.MAV_CMD_DO_SET_ROI_LOCATION:
            self.roi = (item.latitude_deg, item.longitude_deg, self._altitude(item))
        elif c == mavlink.MAV_CMD_DO_SET_ROI_NONE:
            self.roi = None
        elif c == mavlink.MAV_CMD_IMAGE_START_CAPTURE:
            self.photos += 1
            self.capturing_interval_s = float(item.param2) if item.param2 > 0 else None
        elif c == mavlink.MAV_CMD_IMAGE_STOP_CAPTURE:
            self.capturing_interval_s = None

    def _hold_at(self, lat: float, lon: float, alt: float, hold_s: float, dt: float) -> float:
        if self._hold_left is None:
            left = self._move_to(lat, lon, alt, dt)
            if not self._at(lat, lon, alt):
                return left
            self._hold_left = max(0.0, hold_s)
            dt = left
        spend = min(dt, self._hold_left)
        self._hold_left -= spend
        if self._hold_left <= 1e-9:
            self._done()
        return dt - spend

    def _orbit(self, lat: float, lon: float, alt: float, radius: float, loiter_s: float, dt: float) -> float:
        if self._hold_left is None:
            toward = (
                bearing_deg(lat, lon, self.lat, self.lon)
                if distance_m(lat, lon, self.lat, self.lon) > 0.5
                else 0.0
            )
            entry = offset(lat, lon, toward, radius)
            left = self._move_to(*entry, alt, dt)
            if not self._at(*entry, alt):
                return left
            self._hold_left = max(0.0, loiter_s)
            dt = left
        spend = min(dt, self._hold_left)
        if radius > 0 and spend > 0:
            angle = bearing_deg(lat, lon, self.lat, self.lon) + math.degrees(self.speed_mps * spend / radius)
            self.lat, self.lon = offset(lat, lon, angle, radius)
        self._hold_left -= spend
        if self._hold_left <= 1e-9:
            self._done()
        return dt - spend
