"""The mock's flight: flies the stored mission (or hold, RTL, land, take-off) as a PX4 multicopter does.

Every rate comes from the PX4 parameters (`mission.mock.params.Params`), read on each step:

- Legs are straight 3-D lines from where the vehicle is to the item; the vehicle stops at every
  positional item. Along a leg the speed follows a trapezoid (a triangle on short legs): from 0 it
  accelerates at MPC_ACC_HOR, cruises at the leg's cap, decelerates at MPC_ACC_HOR to 0 at the item. The
  cap is the largest speed along the line with horizontal speed <= min(commanded, MPC_XY_VEL_MAX) (the
  commanded speed is DO_CHANGE_SPEED's, else MPC_XY_CRUISE) and vertical speed <= MPC_Z_V_AUTO_UP climbing
  (MPC_Z_V_AUTO_DN descending), each also <= MPC_Z_VEL_MAX_UP (MPC_Z_VEL_MAX_DN). When the cap changes
  mid-leg (a PARAM_SET, a DO_CHANGE_SPEED command) the rest of the leg is planned again from the current
  speed.
- Take-off (item, command or mode) climbs vertically at min(MPC_TKO_SPEED, MPC_Z_VEL_MAX_UP), at constant
  speed; a mission that starts on the ground with another item first climbs to MIS_TAKEOFF_ALT.
- Landing: level flight to the land point, a hover of PLD_SRCH_TOUT s when precision landing is asked
  (param2 != 0; the mock never sees the target), then the descent: MPC_Z_V_AUTO_DN above MPC_LAND_ALT1
  over the ground, linear in height from MPC_Z_V_AUTO_DN to MPC_LAND_SPEED between ALT1 and ALT2,
  MPC_LAND_SPEED below ALT2. Disarms COM_DISARM_LAND s after touch-down.
- NAV_WAYPOINT holds param1 s at the point; NAV_LOITER_TIME hovers param1 s at its centre (PX4
  multicopters ignore the radius).
- The ground: flat around each known pad (where the vehicle stood when armed, and every land item of the
  missions it got); the ground under a point is the nearest pad's elevation. On the ground the reported
  altitude is the ground.
- A mission whose take-off item is below home is rejected when started (STATUSTEXT critical): the vehicle
  stays on the ground and disarms COM_DISARM_PRFLT s after arming (PX4's preflight auto-disarm; the
  mock applies it only to a rejected mission, since at a speed-up of 1000 it would disarm any vehicle
  whose ground station takes more than 10 ms between arming and starting).

Like PX4 it sets home on arming; its battery and position-loss failsafes are `mission.mock.failsafe`'s,
run at every pass of `Flight.step` (Descend, their last resort, sinks at MPC_LAND_SPEED).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from mission.geodesy import bearing_deg, distance_m, offset
from mission.items import RawItem
from mission.mock.battery import Battery
from mission.mock.failsafe import Failsafes
from mission.mock.params import Params

PX4_MODES: dict[str, tuple[int, int]] = {
    "manual": (1, 0),
    "position": (3, 0),
    "takeoff": (4, 2),
    "hold": (4, 3),
    "mission": (4, 4),
    "rtl": (4, 5),
    "land": (4, 6),
}
INFO = mavlink.MAV_SEVERITY_INFO
CRITICAL = mavlink.MAV_SEVERITY_CRITICAL
TAKEOFF_BELOW_HOME = "Mission rejected: Takeoff altitude below home altitude!"
_RELATIVE_FRAMES = (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
_POSITIONAL = (
    mavlink.MAV_CMD_NAV_WAYPOINT,
    mavlink.MAV_CMD_NAV_LOITER_TIME,
    mavlink.MAV_CMD_NAV_TAKEOFF,
    mavlink.MAV_CMD_NAV_LAND,
)
_EPS = 1e-9
Point = tuple[float, float, float]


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


# --- motion profiles --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Profile:
    """Speed along a path of `length` m: pieces of constant acceleration (duration s, start speed, accel)."""

    length: float
    pieces: tuple[tuple[float, float, float], ...]

    @classmethod
    def trapezoid(cls, length: float, v0: float, vmax: float, accel: float) -> Profile:
        """From speed `v0` to a stop after `length` m: reach `vmax` at `accel`, cruise, brake at `accel`
        (a triangle when the leg is too short; a harder brake when `v0` cannot stop in time)."""
        if length <= _EPS:
            return cls(0.0, ())
        v0 = max(0.0, v0)
        if v0 * v0 >= 2 * accel * length:  # cannot stop in time at `accel`: brake harder, at once
            a = v0 * v0 / (2 * length)
            return cls(length, ((v0 / a, v0, -a),))
        peak = min(vmax, math.sqrt((2 * accel * length + v0 * v0) / 2))
        pieces: list[tuple[float, float, float]] = []
        if v0 > peak:  # slow down to the new cap first
            pieces.append(((v0 - peak) / accel, v0, -accel))
        elif peak > v0:
            pieces.append(((peak - v0) / accel, v0, accel))
        ramp = abs(peak * peak - v0 * v0) / (2 * accel)
        brake = peak * peak / (2 * accel)
        cruise = length - ramp - brake
        if cruise > _EPS and peak > 0:
            pieces.append((cruise / peak, peak, 0.0))
        pieces.append((peak / accel, peak, -accel))
        return cls(length, tuple(pieces))

    @property
    def duration(self) -> float:
        return sum(d for d, _, _ in self.pieces)

    def at(self, t: float) -> tuple[float, float]:
        """(distance, speed) at `t` s."""
        s = 0.0
        for d, v, a in self.pieces:
            if t < d:
                return min(self.length, s + v * t + a * t * t / 2), v + a * t
            s += v * d + a * d * d / 2
            t -= d
        return self.length, 0.0


def trapezoid_time(length: float, vmax: float, accel: float) -> float:
    """Time of a rest-to-rest leg: L/v + v/a when it reaches v, else 2 sqrt(L/a)."""
    if length <= 0:
        return 0.0
    if length >= vmax * vmax / accel:
        return length / vmax + vmax / accel
    return 2 * math.sqrt(length / accel)


def landing_speed(height: float, p: Params) -> float:
    """PX4's descent speed at `height` m over the ground in a landing."""
    fast, slow = p["MPC_Z_V_AUTO_DN"], p["MPC_LAND_SPEED"]
    alt1, alt2 = p["MPC_LAND_ALT1"], min(p["MPC_LAND_ALT2"], p["MPC_LAND_ALT1"])
    if height >= alt1:
        return fast
    if height <= alt2:
        return slow
    return slow + (fast - slow) * (height - alt2) / (alt1 - alt2)


def descend(height: float, dt: float, p: Params) -> tuple[float, float]:
    """Land from `height` m for `dt` s: (height after, time left after touch-down)."""
    fast, slow = p["MPC_Z_V_AUTO_DN"], p["MPC_LAND_SPEED"]
    alt1, alt2 = p["MPC_LAND_ALT1"], min(p["MPC_LAND_ALT2"], p["MPC_LAND_ALT1"])
    while dt > _EPS and height > _EPS:
        if height > alt1 + _EPS:
            low, v = alt1, fast
        elif height > alt2 + _EPS:  # speed linear in height: exponential in time
            k = (fast - slow) / (alt1 - alt2)
            if abs(k) < 1e-12:
                low, v = alt2, slow
            else:
                h0 = alt2 - slow / k  # v = k (h - h0)
                need = math.log((height - h0) / (alt2 - h0)) / k
                if need >= dt:
                    return h0 + (height - h0) * math.exp(-k * dt), 0.0
                height, dt = alt2, dt - need
                continue
        else:
            low, v = 0.0, slow
        need = (height - low) / v
        if need >= dt:
            return height - v * dt, 0.0
        height, dt = low, dt - need
    return max(height, 0.0) if height > _EPS else 0.0, max(dt, 0.0)


def descent_time(height: float, p: Params) -> float:
    """Seconds from `height` m over the ground to touch-down."""
    _, left = descend(height, 1e9, p)
    return 1e9 - left


# --- the flight -------------------------------------------------------------------------------------


@dataclass
class FlightEvents:
    """What the autopilot wants to hear about (each defaults to doing nothing)."""

    reached: Callable[[int], None] = lambda seq: None
    current: Callable[[int], None] = lambda seq: None
    landed: Callable[[], None] = lambda: None
    status: Callable[[int, str], None] = lambda severity, text: None
    """A STATUSTEXT PX4 would send: (MAV_SEVERITY, text)."""
    armed: Callable[[bool], None] = lambda armed: None
    """Armed or disarmed (by a command or by itself), at `Flight.clock`."""


@dataclass
class _Phase:
    """One step of a plan: climb (to alt), leg (to lat, lon, alt), hold (for `left` s), descend (to alt,
    as Land does), sink (to alt at MPC_LAND_SPEED, as Descend does)."""

    kind: str
    lat: float = 0.0
    lon: float = 0.0
    alt: float = 0.0
    left: float = 0.0


class _Leg:
    """A straight 3-D leg flown along a trapezoid profile."""

    def __init__(self, start: tuple[float, float, float], end: tuple[float, float, float], v0: float,
                 vmax: float, accel: float):  # fmt: skip
        self.start, self.end = start, end
        self.ground = distance_m(start[0], start[1], end[0], end[1])
        self.bearing = bearing_deg(start[0], start[1], end[0], end[1]) if self.ground > 1e-6 else 0.0
        self.dz = end[2] - start[2]
        self.length = math.hypot(self.ground, self.dz)
        self.vmax = vmax
        self.profile = Profile.trapezoid(self.length, v0, vmax, accel)
        self.t = 0.0

    def advance(self, dt: float) -> float:
        """Fly `dt` s; the time left after arriving."""
        total = self.profile.duration
        spend = min(dt, total - self.t)
        self.t += spend
        return dt - spend if self.t >= total - _EPS else 0.0

    @property
    def done(self) -> bool:
        return self.t >= self.profile.duration - _EPS

    def state(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(lat, lon, alt), (vn, ve, vd) now."""
        if self.done or self.length <= _EPS:
            return self.end, (0.0, 0.0, 0.0)
        s, v = self.profile.at(self.t)
        f = s / self.length
        lat, lon = offset(self.start[0], self.start[1], self.bearing, self.ground * f)
        h = math.radians(self.bearing)
        vh, vz = v * self.ground / self.length, v * self.dz / self.length
        return (lat, lon, self.start[2] + self.dz * f), (vh * math.cos(h), vh * math.sin(h), -vz)


@dataclass
class Flight:
    """The vehicle's state and the mission it flies; `step` advances it by simulated seconds."""

    home: tuple[float, float, float]
    params: Params
    battery: Battery
    events: FlightEvents = field(default_factory=FlightEvents)

    def __post_init__(self) -> None:
        self.lat, self.lon, self.alt = self.home
        self.ground_alt = self.home[2]
        self.clock = 0.0
        """Simulated seconds since start (PX4's boot time in lockstep)."""
        self.armed = False
        self.on_ground = True
        self.landing = False
        self.mode = "hold"
        self.commanded_speed: float | None = None
        """DO_CHANGE_SPEED's ground speed; None: MPC_XY_CRUISE."""
        self.velocity_ned = (0.0, 0.0, 0.0)
        self.heading_deg = 0.0
        self.mission: list[RawItem] = []
        self.current = 0
        self.mission_rejected = False
        self.capturing_interval_s: float | None = None
        self.photos = 0.0
        self.roi: tuple[float, float, float] | None = None
        self.pads: list[tuple[float, float, float]] = [self.home]
        self._plan: list[_Phase] | None = None
        self._leg: _Leg | None = None
        self._checked = False
        self._ground_s = 0.0
        self._flown = False
        self.failsafes = Failsafes()

    # --- parameters -----------------------------------------------------------------------------

    @property
    def speed_mps(self) -> float:
        """The horizontal speed cap of legs now: the commanded speed (or MPC_XY_CRUISE), <= MPC_XY_VEL_MAX."""
        p = self.params
        wanted = self.commanded_speed if self.commanded_speed is not None else p["MPC_XY_CRUISE"]
        return max(0.1, min(wanted, p["MPC_XY_VEL_MAX"]))

    def change_speed(self, speed_mps: float) -> bool:
        """DO_CHANGE_SPEED (ground speed): > 0 sets it; anything else leaves it."""
        if not speed_mps > 0:
            return False
        self.commanded_speed = float(speed_mps)
        return True

    def _path_cap(self, ground: float, dz: float) -> float:
        p = self.params
        length = math.hypot(ground, dz)
        if length <= _EPS:
            return 1.0
        cap = math.inf
        if ground > _EPS:
            cap = self.speed_mps * length / ground
        if abs(dz) > _EPS:
            vz = (
                min(p["MPC_Z_V_AUTO_UP"], p["MPC_Z_VEL_MAX_UP"])
                if dz > 0
                else min(p["MPC_Z_V_AUTO_DN"], p["MPC_Z_VEL_MAX_DN"])
            )
            cap = min(cap, max(0.05, vz) * length / abs(dz))
        return cap

    def ground_at(self, lat: float, lon: float) -> float:
        """The ground's elevation under a point: that of the nearest known pad."""
        return min(self.pads, key=lambda pad: distance_m(lat, lon, pad[0], pad[1]))[2]

    def _status(self, severity: int, text: str) -> None:
        self.events.status(severity, text)

    # --- commands -------------------------------------------------------------------------------

    def set_mission(self, items: list[RawItem]) -> None:
        self.mission = list(items)
        self.commanded_speed = None
        self._checked = False
        self.mission_rejected = False
        for item in self.mission:
            if item.command == mavlink.MAV_CMD_NAV_LAND:
                self._add_pad((item.latitude_deg, item.longitude_deg, self._altitude(item)))
        self.set_current(0)

    def _add_pad(self, pad: tuple[float, float, float]) -> None:
        self.pads = [q for q in self.pads if distance_m(q[0], q[1], pad[0], pad[1]) > 1.0] + [pad]

    def set_current(self, seq: int) -> bool:
        if self.mission and not 0 <= seq < len(self.mission):
            return False
        self.current = seq
        if self.mode == "mission":
            self._new_plan(None)
        self.events.current(seq)
        return True

    def set_mode(self, mode: str) -> bool:
        """Switch flight mode as PX4 would allow it; False if refused."""
        if mode not in PX4_MODES:
            return False
        if mode == "mission" and not self.mission:
            return False
        if mode == "takeoff" and not (self.armed and self.on_ground):
            return False
        self.mode = mode
        p = self.params
        if mode == "mission":
            self._checked = False
            self.mission_rejected = False
            self._new_plan(None)
        elif mode == "takeoff":
            self._new_plan([_Phase("climb", alt=self.ground_alt + p["MIS_TAKEOFF_ALT"])])
        elif mode == "land":
            ground = self.ground_at(self.lat, self.lon)
            self._new_plan([] if self.on_ground else [_Phase("descend", alt=ground)])
        elif mode == "rtl":
            self._new_plan([] if self.on_ground else self._rtl_plan())
        else:  # hold; manual and position: the mock has no pilot, so it hovers
            self._new_plan([] if self.on_ground else [_Phase("hold", left=math.inf)])
        return True

    def arm(self) -> bool:
        if self.armed:
            return True
        if not self.on_ground or self.battery.remaining <= self.params["BAT_EMERGEN_THR"]:
            return False
        self.armed = True
        self.events.armed(True)
        self._ground_s = 0.0
        self._flown = False
        self._checked = False
        self.mission_rejected = False
        self.alt = self.ground_alt
        self.home = (self.lat, self.lon, self.alt)
        self._add_pad(self.home)
        if self.mode == "mission":
            self._new_plan(None)
        return True

    def disarm(self, force: bool = False) -> bool:
        if not self.on_ground and not force:
            return False
        if self.armed:
            self.armed = False
            self.events.armed(False)
        self.velocity_ned = (0.0, 0.0, 0.0)
        self._leg = None
        return True

    def takeoff(self, altitude_amsl_m: float | None) -> bool:
        if not self.armed or not self.on_ground:
            return False
        alt = (
            altitude_amsl_m
            if altitude_amsl_m is not None
            else self.ground_alt + self.params["MIS_TAKEOFF_ALT"]
        )
        self.mode = "takeoff"
        self._new_plan([_Phase("climb", alt=alt)])
        return True

    def reposition(self, lat: float, lon: float, alt: float) -> bool:
        """DO_REPOSITION: fly there and hold."""
        if not self.armed or self.on_ground:
            return False
        self.mode = "hold"
        self._new_plan([_Phase("leg", lat, lon, alt), _Phase("hold", left=math.inf)])
        return True

    def descend_in_place(self) -> None:
        """PX4's Descend (no position estimate): straight down at MPC_LAND_SPEED; PX4 reports it as Land."""
        self.mode = "land"
        self._new_plan([_Phase("sink", alt=self.ground_at(self.lat, self.lon))])

    @property
    def sinking(self) -> bool:
        """In Descend (see `descend_in_place`)."""
        return self.mode == "land" and bool(self._plan and self._plan[0].kind == "sink")

    def _new_plan(self, plan: list[_Phase] | None) -> None:
        self._plan = plan
        self._leg = None

    def _rtl_plan(self) -> list[_Phase]:
        home_lat, home_lon, home_alt = self.home
        cruise = max(self.alt, home_alt + self.params["RTL_RETURN_ALT"])
        return [
            _Phase("leg", self.lat, self.lon, cruise),
            _Phase("leg", home_lat, home_lon, cruise),
            _Phase("descend", alt=home_alt),
        ]

    # --- simulation -----------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        """Advance `dt` simulated seconds."""
        end = self.clock + dt
        if not self.armed:
            self.clock = end
            self.velocity_ned = (0.0, 0.0, 0.0)
            return
        total = dt
        for _ in range(10_000):  # each pass ends one item or phase, a failsafe's wait, or spends all of dt
            if dt <= _EPS or not self.armed:
                break
            self.failsafes.check(self)
            spend = min(dt, max(self.failsafes.horizon(self), 1e-6))
            airborne = not self.on_ground
            self.velocity_ned = (0.0, 0.0, 0.0)
            before = self.clock
            used = spend - self._advance(spend)  # moves the clock on as its phases spend time
            self.clock = before + used
            if airborne or not self.on_ground:
                self.battery.drain(used)
            else:  # on the ground, armed: after a landing, or since arming (PX4's preflight auto-disarm)
                limit = math.inf
                if self._flown:
                    limit = self.params["COM_DISARM_LAND"]
                elif self.mission_rejected:
                    limit = self.params["COM_DISARM_PRFLT"]
                if self._ground_s + used >= limit:
                    self.clock = before + max(0.0, limit - self._ground_s)  # disarmed right on time
                    if not self._flown:
                        self._status(INFO, "Disarmed by auto preflight disarming")
                    self.disarm()
                self._ground_s += used
            dt -= used
        self.clock = end
        if self.capturing_interval_s:
            self.photos += total / self.capturing_interval_s
        if self.on_ground:
            self.alt = self.ground_alt
            self.velocity_ned = (0.0, 0.0, 0.0)

    def _advance(self, dt: float) -> float:
        """Spend up to `dt` in the current mode; returns the time left over (after a transition)."""
        if self.mode == "mission":
            return self._mission(dt)
        if self._plan is None:
            return 0.0
        left = self._run(dt)
        if self._plan:
            return 0.0
        if self.mode == "takeoff":  # PX4 holds when the take-off is done
            self.mode = "hold"
            self._new_plan([_Phase("hold", left=math.inf)])
            return left
        return 0.0  # a finished plan (landed, or nothing to do): stand still

    def _run(self, dt: float) -> float:
        """Run the plan's phases; the time left once all are done (0 while one still runs)."""
        assert self._plan is not None
        while self._plan:
            phase = self._plan[0]
            had = dt
            dt, done = self._phase(phase, dt)
            self.clock += had - dt  # so that events are stamped when they happen
            if done and phase.kind in ("descend", "sink") and not self.on_ground:
                self._touch_down(phase.alt)
            if not done:
                return 0.0
            self._plan.pop(0)
            self._leg = None
        return dt

    def _phase(self, ph: _Phase, dt: float) -> tuple[float, bool]:
        p = self.params
        if ph.kind == "hold":
            if ph.left <= _EPS:
                return dt, True
            spend = min(dt, ph.left)
            ph.left -= spend
            return dt - spend, ph.left <= _EPS
        if ph.kind == "climb":
            if ph.alt <= self.alt + _EPS:
                return dt, True
            self._lift_off()
            v = max(0.05, min(p["MPC_TKO_SPEED"], p["MPC_Z_VEL_MAX_UP"]))
            need = (ph.alt - self.alt) / v
            if need <= dt:
                self.alt = ph.alt
                return dt - need, True
            self.alt += v * dt
            self.velocity_ned = (0.0, 0.0, -v)
            return 0.0, False
        if ph.kind == "leg":
            return self._fly_leg((ph.lat, ph.lon, ph.alt), dt)
        if ph.kind == "descend":
            if self.on_ground:
                return dt, True
            self.landing = True
            height, left = descend(self.alt - ph.alt, dt, p)
            self.alt = ph.alt + height
            if height <= _EPS:  # `_run` touches down, at the time it happens
                return left, True
            self.velocity_ned = (0.0, 0.0, landing_speed(height, p))
            return 0.0, False
        if ph.kind == "sink":
            if self.on_ground:
                return dt, True
            self.landing = True
            v = max(0.05, p["MPC_LAND_SPEED"])
            need = (self.alt - ph.alt) / v
            if need <= dt:  # `_run` touches down
                self.alt = ph.alt
                return dt - need, True
            self.alt -= v * dt
            self.velocity_ned = (0.0, 0.0, v)
            return 0.0, False
        raise AssertionError(f"unknown phase {ph.kind}")

    def _fly_leg(self, end: tuple[float, float, float], dt: float) -> tuple[float, bool]:
        here = (self.lat, self.lon, self.alt)
        leg = self._leg
        if leg is None or leg.end != end:
            leg = self._leg = self._make_leg(here, end, 0.0)
        elif abs(self._path_cap(leg.ground, leg.dz) - leg.vmax) > 1e-6 and not leg.done:
            vn, ve, vd = leg.state()[1]
            leg = self._leg = self._make_leg(here, end, math.sqrt(vn * vn + ve * ve + vd * vd))
        if leg.length > _EPS and end[2] > self.alt:
            self._lift_off()
        left = leg.advance(dt)
        (self.lat, self.lon, self.alt), self.velocity_ned = leg.state()
        if leg.ground > 1e-3:
            self.heading_deg = leg.bearing % 360
        return left, leg.done

    def _make_leg(self, start: Point, end: Point, v0: float) -> _Leg:
        ground = distance_m(start[0], start[1], end[0], end[1])
        cap = self._path_cap(ground, end[2] - start[2])
        return _Leg(start, end, v0, cap, max(0.05, self.params["MPC_ACC_HOR"]))

    def _lift_off(self) -> None:
        if self.on_ground:
            self.on_ground = False
            self.landing = False
            self._status(INFO, "Takeoff detected")

    def _touch_down(self, ground: float) -> None:
        self.alt = self.ground_alt = ground
        self.on_ground = True
        self.landing = False
        self._ground_s = 0.0
        self._flown = True
        self.velocity_ned = (0.0, 0.0, 0.0)
        self._add_pad((self.lat, self.lon, ground))
        self._status(INFO, "Landing detected")
        self.events.landed()

    # --- missions -------------------------------------------------------------------------------

    def _altitude(self, item: RawItem) -> float:
        return float(item.z) + (self.home[2] if item.frame in _RELATIVE_FRAMES else 0.0)

    def _check_mission(self) -> bool:
        """PX4's check when a mission starts on the ground: a take-off item below home is refused."""
        self._checked = True
        for item in self.mission[self.current :]:
            if item.command == mavlink.MAV_CMD_NAV_TAKEOFF:
                if self._altitude(item) < self.home[2]:
                    self.mission_rejected = True
                    self._status(CRITICAL, TAKEOFF_BELOW_HOME)
                    return False
                break
        return True

    def _done(self) -> None:
        seq = self.current
        self._new_plan(None)
        self.events.reached(seq)
        if seq + 1 < len(self.mission):
            self.current = seq + 1
            self.events.current(self.current)
        else:
            self.current = len(self.mission)
            self._status(INFO, f"Mission finished, {'landed' if self.on_ground else 'loitering'}")

    def _mission(self, dt: float) -> float:
        if self.current >= len(self.mission) or self.mission_rejected:
            return 0.0  # finished or refused: hover in place, or stand on the ground until disarmed
        if self.on_ground and not self._checked and not self._check_mission():
            return 0.0
        item = self.mission[self.current]
        if item.command not in _POSITIONAL:
            self._do_command(item)
            self._done()
            return dt
        if self._plan is None:
            self._plan = self._item_plan(item)
        left = self._run(dt)
        if self._plan:
            return 0.0
        self._done()
        return left

    def _item_plan(self, item: RawItem) -> list[_Phase]:
        p = self.params
        c = item.command
        lat, lon, alt = item.latitude_deg, item.longitude_deg, self._altitude(item)
        plan: list[_Phase] = []
        if c == mavlink.MAV_CMD_NAV_TAKEOFF:
            top = max(alt, self.alt)
            plan.append(_Phase("climb", alt=top))
            if distance_m(self.lat, self.lon, lat, lon) > 0.05:
                plan.append(_Phase("leg", lat, lon, top))
            return plan
        level = self.alt
        if self.on_ground:  # PX4 takes off first, to MIS_TAKEOFF_ALT
            level = self.ground_alt + p["MIS_TAKEOFF_ALT"]
            plan.append(_Phase("climb", alt=level))
        if c == mavlink.MAV_CMD_NAV_LAND:
            level = max(level, alt + p["MIS_TAKEOFF_ALT"])
            plan.append(_Phase("leg", lat, lon, level))
            if item.param2 != 0:
                plan.append(_Phase("hold", left=max(0.0, p["PLD_SRCH_TOUT"])))
            plan.append(_Phase("descend", alt=alt))
            return plan
        plan.append(_Phase("leg", lat, lon, alt))
        plan.append(_Phase("hold", left=max(0.0, float(item.param1))))
        return plan

    def _do_command(self, item: RawItem) -> None:
        c = item.command
        if c == mavlink.MAV_CMD_DO_CHANGE_SPEED:
            self.change_speed(float(item.param2))
        elif c == mavlink.MAV_CMD_DO_SET_ROI_LOCATION:
            self.roi = (item.latitude_deg, item.longitude_deg, self._altitude(item))
        elif c == mavlink.MAV_CMD_DO_SET_ROI_NONE:
            self.roi = None
        elif c == mavlink.MAV_CMD_IMAGE_START_CAPTURE:
            self.photos += 1
            self.capturing_interval_s = float(item.param2) if item.param2 > 0 else None
        elif c == mavlink.MAV_CMD_IMAGE_STOP_CAPTURE:
            self.capturing_interval_s = None
