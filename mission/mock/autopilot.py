"""A mock PX4 quadrotor over MAVLink (pymavlink), for `make run` and the flight tests.

It answers what MAVSDK asks of an autopilot: HEARTBEAT as a PX4 quadrotor with PX4 custom modes,
AUTOPILOT_VERSION and HOME_POSITION on request, SET_MESSAGE_INTERVAL, COMMAND_ACK for every command, the
full mission protocol (`mission.mock.store`), the parameter protocol over PX4's parameters
(`mission.mock.params`: PARAM_REQUEST_READ by name or index, PARAM_REQUEST_LIST, PARAM_SET; int
parameters bytewise; an unknown name gets no answer, as from PX4), DO_SET_MODE mission / hold / RTL /
land, arm / disarm and take-off. It flies the mission at `speedup` times real time as PX4 would with its
parameters (`mission.mock.kinematics`), drains the battery by the UAV profile's endurance and streams
MISSION_CURRENT, MISSION_ITEM_REACHED, GLOBAL_POSITION_INT, BATTERY_STATUS, SYS_STATUS,
EXTENDED_SYS_STATE and SYSTEM_TIME, and STATUSTEXT for what PX4 announces (take-off, landing, a rejected
mission, failsafes). A landed, disarmed vehicle gets a full battery `swap_s` simulated seconds later (the
hangar it stands in swaps the pack). Messages travel at wall-clock speed; the flight and the vehicle's
clock (time_boot_ms, as PX4 SITL's lockstep clock) run `speedup` times faster; a HEARTBEAT goes out at
once when the mode, arming or landed state changes, so that a ground station sees a failsafe's brief
Hold even at a high speed-up.

Faults (`Faults`) are test-only hooks, off unless the constructor is given them (`faults`; `towerpatrol
mock-autopilot` only with a fault flag): a mock made without them, as `towerpatrol run` flies, runs none of
them (its link neither loses nor delays, its link's `drop_for` refuses, uploads and starts are never
refused). They cut the link (PX4's data-link-loss failsafe answers) or the GNSS signal in flight. A
vehicle without GNSS reports what PX4 does: SYS_STATUS without the GPS sensor present (PX4 marks GPS
present only while its estimator fuses it: MAVSDK's health then has no global and no local position),
GPS_RAW_INT without a fix, and GLOBAL_POSITION_INT on, as PX4 streams its estimator's dead-reckoned
position; the failsafes of `mission.mock.failsafe` act on it and on the battery (whose SYS_STATUS health
bit drops below BAT_LOW_THR, as PX4's battery check fails).
"""

from __future__ import annotations

import logging
import math
import select
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from mission.items import RawItem
from mission.mock.battery import Battery
from mission.mock.failsafe import LOW, battery_level
from mission.mock.faults import Faults
from mission.mock.kinematics import Flight, FlightEvents, custom_mode, mode_named
from mission.mock.link import UdpLink
from mission.mock.params import Params
from mission.mock.store import MissionStore
from mission.plan import UavProfile

MISSION_NOT_POSSIBLE = "Switching to mode 'Mission' is currently not possible"
"""What PX4 says when it refuses to start a mission (its reasons follow in the same text)."""

log = logging.getLogger(__name__)
DLL_MODES = {1: "hold", 2: "rtl", 3: "land"}
"""PX4's NAV_DLL_ACT: the flight mode each value switches to on a lost data link."""
WARNING = mavlink.MAV_SEVERITY_WARNING

SYSTEM_ID = 1
COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1
TICK_S = 0.01
FORCE_DISARM_MAGIC = 21196
_CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
)
# Default stream periods in wall-clock seconds, by message id; SET_MESSAGE_INTERVAL changes them.
_STREAMS: dict[int, float] = {
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.1,
    mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: 0.5,
    mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: 0.5,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 0.2,
    mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: 0.5,
    mavlink.MAVLINK_MSG_ID_HOME_POSITION: 2.0,
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
}
# Streams whose default period is in simulated seconds, as every stream of PX4 SITL in lockstep (only
# SYSTEM_TIME here, so that a ground station learns the vehicle's clock rate within a short flight),
# but never faster than _MIN_PERIOD_S of the wall clock.
_SIM_TIMED = frozenset({mavlink.MAVLINK_MSG_ID_SYSTEM_TIME})
_MIN_PERIOD_S = 0.02


@dataclass
class FlightLog:
    """What happened, for tests and the CLI: missions accepted, items reached, battery, landings, and a
    timeline in simulated seconds (the vehicle's boot time): ("reached", seq), ("landed", 0),
    ("status", severity) with the text in `statustexts`, ("armed", 1) / ("armed", 0)."""

    missions: list[list[RawItem]] = field(default_factory=list)
    reached: list[tuple[RawItem, float]] = field(default_factory=list)
    landings: list[tuple[float, float, float]] = field(default_factory=list)
    min_battery_in_air: float = 1.0
    swaps: int = 0
    timeline: list[tuple[float, str, int]] = field(default_factory=list)
    statustexts: list[tuple[float, int, str]] = field(default_factory=list)

    def times(self, event: str, value: int | None = None) -> list[float]:
        """Simulated times of `event` (with `value`, if given)."""
        return [t for t, e, v in self.timeline if e == event and (value is None or v == value)]


class MockAutopilot:
    """One simulated vehicle on one MAVLink link; `start` runs it in a thread, `run` in the caller, and
    `serve` runs several in one thread (`mission.mock.fleet`).

    `uav` gives the battery's endurance only: the flight follows the PX4 parameters, whose defaults
    `params` may override (name -> value, e.g. {"MPC_XY_VEL_MAX": 20.0}). `system_id` is its MAVLink
    system id: vehicles that share a ground station need distinct ones, as PX4 SITL instances have.
    `faults` opts in to the test-only fault hooks (None: none of them is on the vehicle's path).
    """

    def __init__(
        self,
        listen: str,
        home: tuple[float, float, float],
        uav: UavProfile,
        *,
        speedup: float = 1.0,
        swap_s: float = 120.0,
        faults: Faults | None = None,
        params: Mapping[str, float] | None = None,
        system_id: int = SYSTEM_ID,
    ):
        if not (math.isfinite(speedup) and speedup > 0):
            raise ValueError(f"speedup must be > 0, got {speedup}")
        if not swap_s >= 0:
            raise ValueError(f"swap_s must be >= 0, got {swap_s}")
        if not 1 <= system_id <= 255:
            raise ValueError(f"system_id must be in 1..255, got {system_id}")
        self.system_id = system_id
        self.faults = faults
        self.speedup = speedup
        self.swap_s = swap_s
        self.log = FlightLog()
        self.link = UdpLink(listen, self.faults, system_id, COMPONENT_ID)
        self._mav = self.link.mav
        self.params = Params(params)
        self.battery = Battery(uav.endurance_s, 1.0 if faults is None else faults.battery_factor)
        self.flight = Flight(
            home,
            self.params,
            self.battery,
            FlightEvents(
                self._on_reached, self._on_current, self._on_landed, self._on_status, self._on_armed
            ),
        )
        self.store = MissionStore(self._mav, self.link.send, self.faults, self._on_mission, self._on_drop)
        self._periods = dict(_STREAMS)
        self._next_send = dict.fromkeys(_STREAMS, 0.0)
        self._disarmed_s = 0.0
        self._airborne_at: float | None = None  # simulated clock of the current flight's take-off
        self._flights = 0
        self._cut = False
        self._gps_back_at: float | None = None  # wall clock the GNSS returns, while it is lost
        self._gps_cut = False
        self._heard_at = time.monotonic()  # the last message from the ground station (wall clock)
        self._link_failsafe = False
        self._text_id = 0
        self._starts_refused = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._last = time.monotonic()  # wall clock of the last tick

    # --- life cycle -----------------------------------------------------------------------------

    @property
    def address(self) -> tuple[str, int]:
        return self.link.address

    def start(self) -> MockAutopilot:
        self._thread = threading.Thread(target=self.run, name="mock-autopilot", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        self.link.close()

    def __enter__(self) -> MockAutopilot:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def run(self) -> None:
        """Serve until `stop`: receive, simulate, stream."""
        serve([self], self._stop)

    def tick(self) -> None:
        """Handle what has arrived, simulate the wall-clock time since the last tick, and stream."""
        for msg in self.link.receive(0.0):
            self._heard_at, self._link_failsafe = time.monotonic(), False
            try:
                with self._lock:
                    self._handle(msg)
            except Exception:  # one bad message must not stop the vehicle
                log.exception("mock autopilot %d: failed to handle %s", self.system_id, msg.get_type())
        now = time.monotonic()
        with self._lock:
            before = (self.flight.armed, self._landed_state(), self.flight.mode)
            gps_before = self.flight.failsafes.gps_lost
            self._simulate((now - self._last) * self.speedup)
            self._count_flights()
            if self.faults is not None:
                self._link_faults(self.faults)
                self._gps_faults(self.faults)
            self._link_failsafe_check()
            if self.flight.failsafes.gps_lost != gps_before:  # before any mode the loss leads to
                self._send_stream(mavlink.MAVLINK_MSG_ID_SYS_STATUS)
                self._send_stream(mavlink.MAVLINK_MSG_ID_GPS_RAW_INT)
            if (
                self.flight.armed,
                self._landed_state(),
                self.flight.mode,
            ) != before:  # tell at once, not at the next period
                self._send_stream(mavlink.MAVLINK_MSG_ID_HEARTBEAT)
                self._send_stream(mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)
            self.store.tick()
            self._stream(now)
        self._last = now
        self.link.flush()

    def locked(self, action: Callable[[MockAutopilot], object]) -> object:
        """Run `action` on the vehicle between two ticks (for tests that inspect or poke it)."""
        with self._lock:
            return action(self)

    # --- simulation -----------------------------------------------------------------------------

    def _simulate(self, dt: float) -> None:
        f = self.flight
        f.step(dt)
        if not f.on_ground:
            self.log.min_battery_in_air = min(self.log.min_battery_in_air, self.battery.remaining)
        if f.armed or not f.on_ground:
            self._disarmed_s = 0.0
        elif self.battery.remaining < 1.0:
            self._disarmed_s += dt
            if self._disarmed_s >= self.swap_s:
                self.battery.swap()
                self.log.swaps += 1

    def _count_flights(self) -> None:
        f = self.flight
        if f.on_ground:
            self._airborne_at = None
        elif self._airborne_at is None:
            self._airborne_at, self._flights = f.clock, self._flights + 1

    def _in_flight_for(self, flight: int) -> float | None:
        """Simulated seconds since take-off, if flying flight number `flight`."""
        if self._airborne_at is None or self._flights != flight:
            return None
        return self.flight.clock - self._airborne_at

    def _link_faults(self, faults: Faults) -> None:
        """The in-flight link cut of `faults`."""
        after = faults.cut_link_after_s
        flown = self._in_flight_for(faults.cut_link_flight)
        if after is not None and flown is not None and not self._cut and flown >= after:
            self._cut = True
            log.warning("mock autopilot %d: link cut for %.1f s (fault)", self.system_id, faults.cut_link_s)
            self.link.drop_for(faults.cut_link_s)

    def _link_failsafe_check(self) -> None:
        """PX4's data-link-loss failsafe: after `COM_DL_LOSS_T` without the ground station, in the air,
        `NAV_DLL_ACT` 1 holds, 2 returns, 3 lands (0 does nothing: a mission flies on). That timer runs
        on the wall clock, whatever the speed-up: a ground station talks in real time (MAVSDK's heartbeat
        is once a second)."""
        f = self.flight
        action = int(self.params["NAV_DLL_ACT"])
        lost = time.monotonic() - self._heard_at > self.params["COM_DL_LOSS_T"]
        if lost and not self._link_failsafe and not f.on_ground and action in DLL_MODES:
            self._link_failsafe = True
            self._on_status(WARNING, f"Connection to ground station lost, {DLL_MODES[action]}")
            f.set_mode(DLL_MODES[action])

    def _gps_faults(self, faults: Faults) -> None:
        """The in-flight GNSS loss of `faults`: lost `gps_loss_after_s` simulated seconds after take-off,
        back `gps_loss_s` wall-clock seconds later (on the ground or in the air)."""
        after = faults.gps_loss_after_s
        flown = self._in_flight_for(faults.gps_loss_flight)
        if after is not None and flown is not None and not self._gps_cut and flown >= after:
            self._gps_cut = True
            log.warning("mock autopilot %d: GNSS lost for %.1f s (fault)", self.system_id, faults.gps_loss_s)
            self._gps_back_at = time.monotonic() + faults.gps_loss_s
            self.flight.failsafes.lose_gps(self.flight)
        if self._gps_back_at is not None and time.monotonic() >= self._gps_back_at:
            self._gps_back_at = None
            self.flight.failsafes.regain_gps(self.flight)

    def _on_mission(self, items: list[RawItem]) -> None:
        self.log.missions.append(items)
        self.flight.set_mission(items)

    def _on_drop(self, seconds: float) -> None:
        log.warning("mock autopilot %d: link dropped for %.1f s (fault)", self.system_id, seconds)
        self.link.drop_for(seconds)

    def _on_reached(self, seq: int) -> None:
        self.log.reached.append((self.flight.mission[seq], self.battery.remaining))
        self.log.timeline.append((self.flight.clock, "reached", seq))
        self.link.send(self._mav.mission_item_reached_encode(seq))

    def _on_current(self, seq: int) -> None:
        self._send_mission_current()

    def _on_landed(self) -> None:
        f = self.flight
        self.log.landings.append((f.lat, f.lon, f.alt))
        self.log.timeline.append((f.clock, "landed", 0))

    def _on_armed(self, armed: bool) -> None:
        self.log.timeline.append((self.flight.clock, "armed", int(armed)))

    def _on_status(self, severity: int, text: str) -> None:
        self.log.statustexts.append((self.flight.clock, severity, text))
        self.log.timeline.append((self.flight.clock, "status", severity))
        self._send_statustext(severity, text)

    def _send_statustext(self, severity: int, text: str) -> None:
        """STATUSTEXT, in 50-byte chunks as PX4 sends a longer text (one id, chunk_seq 0, 1, ...; a text
        that fills its last chunk is ended by an empty one)."""
        data = text.encode()
        if len(data) < 50:
            self.link.send(self._mav.statustext_encode(severity, data))
            return
        self._text_id = self._text_id % 0xFFFF + 1
        chunks = [data[k : k + 50] for k in range(0, len(data), 50)]
        if len(chunks[-1]) == 50:
            chunks.append(b"")
        for seq, chunk in enumerate(chunks):
            self.link.send(self._mav.statustext_encode(severity, chunk, self._text_id, seq))

    # --- messages in ----------------------------------------------------------------------------

    def _handle(self, msg: mavlink.MAVLink_message) -> None:
        target = getattr(msg, "target_system", self.system_id)
        if target not in (0, self.system_id):
            return
        kind = msg.get_type()
        if kind == "MISSION_SET_CURRENT":
            if self.flight.set_current(msg.seq):
                self._send_mission_current()
        elif self.store.handle(msg):
            pass
        elif kind in ("PARAM_REQUEST_READ", "PARAM_REQUEST_LIST", "PARAM_SET"):
            self._param(msg)
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(msg)
        elif kind == "SET_MODE":
            self._set_mode(msg.base_mode, msg.custom_mode)

    def _command(self, msg: mavlink.MAVLink_message) -> None:
        c = msg.command
        p = [msg.param1, msg.param2, msg.param3, msg.param4]
        if msg.get_type() == "COMMAND_INT":
            p += [msg.x / 1e7, msg.y / 1e7, msg.z]
        else:
            p += [msg.param5, msg.param6, msg.param7]
        result, after = self._execute(c, p)
        self.link.send(
            self._mav.command_ack_encode(c, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
        )
        if after is not None:
            after()

    def _execute(self, c: int, p: list[float]) -> tuple[int, Callable[[], None] | None]:
        ok, denied = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED
        f = self.flight
        if c == mavlink.MAV_CMD_REQUEST_MESSAGE:
            sender = self._on_request(int(p[0]))
            return (ok, sender) if sender else (mavlink.MAV_RESULT_UNSUPPORTED, None)
        if c == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            return ok, self._send_autopilot_version
        if c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            self._set_interval(int(p[0]), p[1])
            return ok, None
        if c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            done = f.arm() if p[0] == 1 else f.disarm(force=p[1] == FORCE_DISARM_MAGIC)  # p2 may be NaN
            return (ok if done else denied), None
        if c == mavlink.MAV_CMD_DO_SET_MODE:
            return (ok if self._set_mode(int(p[0]), int(p[1]) << 16 | int(p[2]) << 24) else denied), None
        if c == mavlink.MAV_CMD_MISSION_START:
            return (ok if self._to_mode("mission") else denied), None
        if c == mavlink.MAV_CMD_NAV_TAKEOFF:
            return (ok if f.takeoff(None if math.isnan(p[6]) else p[6]) else denied), None
        if c == mavlink.MAV_CMD_NAV_LAND:
            return (ok if f.set_mode("land") else denied), None
        if c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return (ok if f.set_mode("rtl") else denied), None
        if c == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
            return (ok if f.set_current(int(p[0])) else denied), self._send_mission_current
        if c == mavlink.MAV_CMD_DO_REPOSITION:
            alt = f.alt if math.isnan(p[6]) else p[6]
            return (ok if f.reposition(p[4], p[5], alt) else denied), None
        if c == mavlink.MAV_CMD_DO_CHANGE_SPEED and p[1] > 0:
            f.change_speed(p[1])
            return ok, None
        return mavlink.MAV_RESULT_UNSUPPORTED, None

    def _param(self, msg: mavlink.MAVLink_message) -> None:
        """The parameter protocol, as PX4 answers it: every read, list entry or set gets PARAM_VALUE; an
        unknown name (or index) gets nothing."""
        kind, params = msg.get_type(), self.params
        if kind == "PARAM_REQUEST_LIST":
            for name in params:
                self._send_param(name)
            return
        name = _param_name(msg.param_id)
        if kind == "PARAM_REQUEST_READ":
            if msg.param_index >= 0:
                name = params.name_at(msg.param_index) or ""
            if name in params:
                self._send_param(name)
        elif params.set_from_mavlink(name, msg.param_value, msg.param_type):
            log.info("mock autopilot %d: %s = %g", self.system_id, name, params[name])
            self._send_param(name)

    def _send_param(self, name: str) -> None:
        p = self.params
        index = p.index(name)
        assert index is not None
        self.link.send(
            self._mav.param_value_encode(name.encode(), p.wire_value(name), p.param_type(name), len(p), index)
        )

    def _set_mode(self, base_mode: int, custom: int) -> bool:
        if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return False
        name = mode_named((custom >> 16) & 0xFF, (custom >> 24) & 0xFF)
        return name is not None and self._to_mode(name)

    def _to_mode(self, name: str) -> bool:
        """Switch the flight's mode; a start of the mission on the ground may be refused (fault)."""
        f = self.flight
        refused = 0 if self.faults is None else self.faults.refuse_starts
        if name == "mission" and f.on_ground and self._starts_refused < refused:
            self._starts_refused += 1
            self._on_status(mavlink.MAV_SEVERITY_ERROR, MISSION_NOT_POSSIBLE)
            return True  # acknowledged, as PX4 was seen to (MAVSDK's start_mission succeeds)
        return f.set_mode(name)

    def _set_interval(self, msg_id: int, interval_us: float) -> None:
        if msg_id not in _STREAMS:
            return
        if interval_us < 0:
            self._periods[msg_id] = math.inf
        elif interval_us == 0:
            self._periods[msg_id] = _STREAMS[msg_id]
        else:
            self._periods[msg_id] = max(_MIN_PERIOD_S, interval_us / 1e6)
        self._next_send[msg_id] = 0.0

    def _on_request(self, msg_id: int) -> Callable[[], None] | None:
        if msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return self._send_autopilot_version
        if msg_id in _STREAMS:
            return lambda: self._send_stream(msg_id)
        return None

    # --- messages out ---------------------------------------------------------------------------

    def _stream(self, now: float) -> None:
        for msg_id, period in self._periods.items():
            if now >= self._next_send[msg_id]:
                if msg_id in _SIM_TIMED and period == _STREAMS[msg_id]:
                    period = max(_MIN_PERIOD_S, period / self.speedup)
                self._next_send[msg_id] = now + period
                self._send_stream(msg_id)

    def _send_stream(self, msg_id: int) -> None:
        m, f, b = self._mav, self.flight, self.battery
        boot_ms = self.boot_ms
        if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                mavlink.MAV_MODE_FLAG_SAFETY_ARMED if f.armed else 0
            )
            status = mavlink.MAV_STATE_ACTIVE if f.armed else mavlink.MAV_STATE_STANDBY
            msg = m.heartbeat_encode(
                mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, base, custom_mode(f.mode), status
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            vn, ve, vd = f.velocity_ned
            msg = m.global_position_int_encode(
                boot_ms,
                round(f.lat * 1e7),
                round(f.lon * 1e7),
                round(f.alt * 1000),
                round((f.alt - f.home[2]) * 1000),
                round(vn * 100),
                round(ve * 100),
                round(vd * 100),
                round(f.heading_deg * 100) % 36000,
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_GPS_RAW_INT and f.failsafes.gps_lost:
            msg = m.gps_raw_int_encode(
                boot_ms * 1000, mavlink.GPS_FIX_TYPE_NO_FIX, 0, 0, 0, 65535, 65535, 0, 0, 0
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_GPS_RAW_INT:
            msg = m.gps_raw_int_encode(
                boot_ms * 1000,
                mavlink.GPS_FIX_TYPE_3D_FIX,
                round(f.lat * 1e7),
                round(f.lon * 1e7),
                round(f.alt * 1000),
                80,
                120,
                0,
                0,
                14,
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_BATTERY_STATUS:
            cells = [round(b.voltage_v / 4 * 1000)] * 4 + [65535] * 6
            msg = m.battery_status_encode(
                0,
                mavlink.MAV_BATTERY_FUNCTION_ALL,
                mavlink.MAV_BATTERY_TYPE_LIPO,
                2500,
                cells,
                -1,
                -1,
                -1,
                b.percent,
                round(b.time_remaining_s),
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS:
            msg = m.sys_status_encode(
                *self._sensors(), 100, round(b.voltage_v * 1000), -1, b.percent, 0, 0, 0, 0, 0, 0
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            msg = m.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED, self._landed_state())
        elif msg_id == mavlink.MAVLINK_MSG_ID_SYSTEM_TIME:
            msg = m.system_time_encode(round(time.time() * 1e6), boot_ms)
        elif msg_id == mavlink.MAVLINK_MSG_ID_MISSION_CURRENT:
            self._send_mission_current()
            return
        elif msg_id == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
            lat, lon, alt = f.home
            msg = m.home_position_encode(
                round(lat * 1e7),
                round(lon * 1e7),
                round(alt * 1000),
                0,
                0,
                0,
                [1, 0, 0, 0],
                0,
                0,
                0,
                boot_ms * 1000,
            )
        else:
            return
        self.link.send(msg)

    def _sensors(self) -> tuple[int, int, int]:
        """SYS_STATUS (present, enabled, health), as PX4 fills them from its health report: GPS present only
        while fused (then also enabled; when disarmed its failing check makes it enabled and unhealthy),
        the battery unhealthy below BAT_LOW_THR."""
        gps, battery = mavlink.MAV_SYS_STATUS_SENSOR_GPS, mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
        present = enabled = health = battery
        if battery_level(self.battery.remaining, self.params) >= LOW:
            health = 0
        if not self.flight.failsafes.gps_lost:
            present, enabled, health = present | gps, enabled | gps, health | gps
        elif not self.flight.armed:
            enabled |= gps
        else:
            health |= gps
        return present, enabled, health

    @property
    def boot_ms(self) -> int:
        """The vehicle's time_boot_ms: simulated milliseconds since start (wraps at 2**32)."""
        return int(self.flight.clock * 1000) & 0xFFFFFFFF

    def _landed_state(self) -> int:
        f = self.flight
        if f.on_ground:
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        if f.landing:
            return mavlink.MAV_LANDED_STATE_LANDING
        return mavlink.MAV_LANDED_STATE_IN_AIR

    def _send_mission_current(self) -> None:
        f = self.flight
        n = len(f.mission)
        if not n:
            state = mavlink.MISSION_STATE_NO_MISSION
        elif f.current >= n:
            state = mavlink.MISSION_STATE_COMPLETE
        elif f.mode == "mission" and f.armed:
            state = mavlink.MISSION_STATE_ACTIVE
        else:
            state = mavlink.MISSION_STATE_NOT_STARTED
        seq = min(f.current, max(n - 1, 0))
        self.link.send(self._mav.mission_current_encode(seq, n, state, int(f.mode == "mission")))

    def _send_autopilot_version(self) -> None:
        self.link.send(
            self._mav.autopilot_version_encode(
                _CAPABILITIES,
                (1 << 24) | (15 << 16) | (0 << 8) | 255,
                0,
                0,
                0,
                [0] * 8,
                [0] * 8,
                [0] * 8,
                0,
                0,
                0x746F776572,
                [0] * 18,
            )
        )


def serve(vehicles: Sequence[MockAutopilot], stop: threading.Event) -> None:
    """Run `vehicles` in the calling thread until `stop` is set: one loop waits up to a tick for any of
    their links, then ticks each (its own clock, flight and battery; the speed-up is each vehicle's)."""
    now = time.monotonic()
    for vehicle in vehicles:
        vehicle._last = now
    links = [vehicle.link for vehicle in vehicles]
    while not stop.is_set():
        select.select(links, [], [], TICK_S)
        for vehicle in vehicles:
            vehicle.tick()


def _param_name(raw: str | bytes) -> str:
    """A param_id as text (pymavlink gives str or bytes, NUL-padded)."""
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)
    return text.split("\x00", 1)[0]
