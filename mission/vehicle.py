"""The link to one vehicle through MAVSDK (the native `mavsdk` binding, asyncio API).

`Vehicle.connect(url)` finds the first autopilot on a MAVSDK connection URL (`udpin://`, `udpout://`,
`serial://`, ...). `upload` sends a mission with MissionRaw and, after any failure that is not a refusal,
downloads the vehicle's mission and compares it before deciding: a lost final MISSION_ACK makes MAVSDK
report TIMEOUT although the vehicle stored the mission. Whole uploads are retried a bounded number of
times. Every failure is a `VehicleError` naming the step that failed and MAVSDK's result.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import json
import logging
import math
import time
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import astuple, dataclass, fields
from types import TracebackType
from typing import Any, TypeVar

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, MavsdkConnectionError, System
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
from mavsdk.asyncio.plugins.events import EventsAsync
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync, MissionRawError, MissionRawResult
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, StatusTextType, TelemetryAsync
from mavsdk.logging import LogLevel, log_subscribe
from mavsdk.plugins.param import ParamError, ParamResult

from mission.flight import VehicleParams
from mission.geodesy import distance_m
from mission.items import RawItem, same_mission

log = logging.getLogger(__name__)
T = TypeVar("T")
_mavsdk_log = logging.getLogger("mavsdk")
_REFUSALS = frozenset(
    {
        MissionRawResult.DENIED,
        MissionRawResult.INVALID_ARGUMENT,
        MissionRawResult.TOO_MANY_MISSION_ITEMS,
        MissionRawResult.UNSUPPORTED,
        MissionRawResult.INT_MESSAGES_NOT_SUPPORTED,
        MissionRawResult.MISSION_TYPE_NOT_CONSISTENT,
    }
)
# PX4's event log levels (MAVLink's severities) as MAVSDK's StatusTextType names
_EVENT_LEVELS = dict(
    enumerate(("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG"))
)
_REFUSING = frozenset({"ERROR", "CRITICAL", "ALERT", "EMERGENCY"})
_WARNING = _REFUSING | {"WARNING"}
_LEVELS = {
    LogLevel.DEBUG: logging.DEBUG,
    LogLevel.INFO: logging.INFO,
    LogLevel.WARN: logging.WARNING,
    LogLevel.ERROR: logging.ERROR,
}


@functools.cache
def _route_mavsdk_logs() -> None:
    """Send MAVSDK's own log lines to the `mavsdk` Python logger instead of stdout.

    Once per process: subscribing again replaces (and frees) the ctypes callback that native threads
    of other live connections may be calling at that moment, which crashes the interpreter."""

    def handler(level: LogLevel, message: str, file: str | None, line: int) -> bool:
        _mavsdk_log.log(_LEVELS.get(level, logging.INFO), "%s", message)
        return True

    log_subscribe(handler)


@dataclass(frozen=True)
class VehicleText:
    """A STATUSTEXT of the vehicle: when it arrived (monotonic wall clock), how severe, what it said."""

    at: float
    severity: str
    text: str

    @property
    def is_warning(self) -> bool:
        return self.severity in _WARNING


class VehicleError(RuntimeError):
    """A step of talking to the vehicle failed; `step` says which, `result` MAVSDK's result name."""

    def __init__(self, step: str, detail: str, result: str | None = None):
        super().__init__(f"{step} failed: {detail}" + (f" (MAVSDK result {result})" if result else ""))
        self.step = step
        self.detail = detail
        self.result = result


class StartRefused(VehicleError):
    """The vehicle refused to start the mission and stands on the ground; what it said is in `detail`.
    PX4 refuses for passing reasons too (the mission not yet validated after its upload, a link or input
    check not yet updated), so a start may be tried again."""


class LinkLost(VehicleError):
    """The vehicle went quiet in flight: it flies on by its own failsafe, and may come back."""


@dataclass(frozen=True)
class UploadReport:
    """How an upload succeeded: after how many whole attempts, and whether only a download proved it."""

    attempts: int
    verified_by_download: bool


@dataclass(frozen=True)
class Snapshot:
    """The vehicle as last reported: position (AMSL), battery, landed state, arming, mission progress."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float
    battery_fraction: float
    """0..1; NaN while unknown."""
    landed_state: str
    armed: bool
    mission_current: int
    mission_total: int
    connected: bool
    flight_mode: str = "UNKNOWN"
    """MAVSDK's `FlightMode` name (PX4's mode from the heartbeat): MISSION while a mission flies."""
    position_ok: bool = True
    """Whether the vehicle has a global position (MAVSDK's health, from PX4's sensor status)."""
    rc_lost: bool = False
    """A remote control that was there is gone (never true for a vehicle flown without one)."""

    @property
    def on_ground(self) -> bool:
        return self.landed_state == LandedState.ON_GROUND.name

    @property
    def in_air(self) -> bool:
        return self.landed_state in (
            LandedState.IN_AIR.name,
            LandedState.TAKING_OFF.name,
            LandedState.LANDING.name,
        )

    def distance_to_m(self, lat: float, lon: float) -> float:
        if math.isnan(self.latitude_deg) or math.isnan(self.longitude_deg):
            return math.inf
        return distance_m(self.latitude_deg, self.longitude_deg, lat, lon)


def to_mavsdk(items: Sequence[RawItem]) -> list[MissionItem]:
    """MAVSDK's MissionItem has MISSION_ITEM_INT's fields in RawItem's order."""
    return [MissionItem(*astuple(r)) for r in items]


def from_mavsdk(items: Sequence[MissionItem]) -> list[RawItem]:
    return [RawItem(*(getattr(i, f.name) for f in fields(RawItem))) for i in items]


class Vehicle:
    """One connected autopilot; use `async with await Vehicle.connect(url)` or call `close`."""

    def __init__(self, sdk: Mavsdk, system: System):
        self._sdk = sdk
        self.system = system
        self.mission = MissionRawAsync(system)
        self.action = ActionAsync(system)
        self.telemetry = TelemetryAsync(system)
        self.param = ParamAsync(system)
        self.direct = MavlinkDirectAsync(system)
        self.events = EventsAsync(system)
        self.texts: list[VehicleText] = []
        self.mission_sent_at: float | None = None
        """When the last upload began (monotonic): PX4 checks a mission on upload and says then if it
        will not fly it, yet still acknowledges the start."""
        self._boot: list[tuple[float, float]] = []  # (vehicle boot s, wall monotonic s): first, last
        self._calls: set[asyncio.Future[Any]] = set()
        self._listeners = [
            asyncio.ensure_future(self._collect_texts()),
            asyncio.ensure_future(self._collect_events()),
            asyncio.ensure_future(self._collect_clock()),
        ]

    async def _native(self, call: Awaitable[T]) -> T:
        """Await a MAVSDK call shielded from cancellation and remembered until it returns. The call runs
        in an executor thread that a cancelled task does not stop; `close` waits for it, because
        destroying a plugin while one of its calls still runs crashes the process. (So cancel the task
        that uses the vehicle, never every task of the loop: that would cancel these too.)"""
        future = asyncio.ensure_future(call)
        self._calls.add(future)
        future.add_done_callback(self._calls.discard)
        return await asyncio.shield(future)

    @classmethod
    async def connect(cls, url: str, timeout_s: float = 15.0) -> Vehicle:
        """Connect to `url` and wait for its autopilot."""
        _route_mavsdk_logs()
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            await sdk.add_any_connection(url)
        except MavsdkConnectionError as exc:
            sdk.destroy()
            raise VehicleError("connect", f"cannot open {url}: {exc}") from None
        system = await sdk.first_autopilot(timeout_s=timeout_s)
        if system is None:
            sdk.destroy()
            raise VehicleError("connect", f"no autopilot heard on {url} within {timeout_s:.0f} s")
        vehicle = cls(sdk, system)
        await vehicle._first_telemetry(timeout_s)
        return vehicle

    async def _first_telemetry(self, timeout_s: float) -> None:
        """Wait until arming (from a heartbeat heard by the new telemetry plugin: until then MAVSDK says
        disarmed), position, battery and landed state have been reported, so that snapshots mean
        something."""
        deadline = time.monotonic() + timeout_s
        armed = self.telemetry.subscribe_armed()
        try:
            await asyncio.wait_for(anext(armed), timeout_s)
        except TimeoutError:
            await self.close()
            raise VehicleError("connect", f"the autopilot sent no heartbeat in {timeout_s:.0f} s") from None
        finally:
            await armed.aclose()
        while True:
            s = await self.snapshot()
            known = not math.isnan(s.latitude_deg) and not math.isnan(s.battery_fraction)
            if known and s.landed_state != LandedState.UNKNOWN.name:
                return
            if time.monotonic() > deadline:
                await self.close()
                raise VehicleError(
                    "connect", f"the autopilot sent no position, battery or landed state in {timeout_s:.0f} s"
                )
            await asyncio.sleep(0.05)

    async def close(self) -> None:
        """Wait for MAVSDK calls still running (of a cancelled task), then release the plugins and link."""
        for task in self._listeners:
            task.cancel()
        await asyncio.gather(*self._listeners, return_exceptions=True)
        await asyncio.gather(*self._calls, return_exceptions=True)
        for plugin in (self.mission, self.action, self.telemetry, self.param, self.direct, self.events):
            plugin.destroy()
        self._sdk.destroy()

    # --- what the vehicle says and knows ----------------------------------------------------------

    async def _collect_texts(self) -> None:
        """Keep every STATUSTEXT (PX4 says there why it refuses a mission or a mode)."""
        async for t in self.telemetry.subscribe_status_text():
            self._heard(StatusTextType(t.type).name, t.text)

    async def _collect_events(self) -> None:
        """Keep PX4's events too: it reports a rejected mission as an event, not as a STATUSTEXT."""
        async for e in self.events.subscribe_events():
            self._heard(_EVENT_LEVELS.get(e.log_level, "INFO"), e.message)

    def _heard(self, severity: str, message: str) -> None:
        text = VehicleText(time.monotonic(), severity, " ".join(message.split()))
        self.texts.append(text)
        log.log(logging.WARNING if text.is_warning else logging.INFO, "vehicle says: %s", text.text)

    async def _collect_clock(self) -> None:
        """Follow the vehicle's own clock (SYSTEM_TIME.time_boot_ms): a simulator's runs faster."""
        async for m in self.direct.subscribe_message("SYSTEM_TIME"):
            with contextlib.suppress(ValueError, KeyError, TypeError):
                sample = (json.loads(m.fields_json)["time_boot_ms"] / 1000, time.monotonic())
                if self._boot and sample[0] < self._boot[-1][0]:
                    self._boot.clear()  # the vehicle rebooted
                self._boot[1:] = [sample]

    def texts_since(self, since: float) -> list[VehicleText]:
        return [t for t in self.texts if t.at >= since]

    def clock_s(self) -> float | None:
        """The vehicle's time since boot in seconds (None until SYSTEM_TIME arrives): the last report,
        carried on at the rate the vehicle's clock has run against ours (a simulator's runs faster)."""
        if not self._boot:
            return None
        (b0, w0), (b1, w1) = self._boot[0], self._boot[-1]
        rate = (b1 - b0) / (w1 - w0) if w1 - w0 > 0.5 else 1.0
        return b1 + (time.monotonic() - w1) * rate

    async def params(self) -> tuple[VehicleParams, list[str]]:
        """The PX4 parameters the flight model uses, and the names the vehicle does not have (their
        PX4 defaults are used)."""
        values: dict[str, float] = {}
        missing: list[str] = []
        for name in VehicleParams.names():
            try:
                values[name] = float(await self._native(self.param.get_param_float(name)))
            except ParamError as exc:
                if exc.result == ParamResult.WRONG_TYPE:
                    values[name] = float(await self._native(self.param.get_param_int(name)))
                elif exc.result in (ParamResult.DOES_NOT_EXIST, ParamResult.TIMEOUT):
                    missing.append(name)
                else:
                    raise VehicleError("parameters", f"reading {name} failed", exc.result.name) from None
        return VehicleParams(**values), missing

    async def __aenter__(self) -> Vehicle:
        return self

    async def __aexit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.close()

    # --- missions -------------------------------------------------------------------------------

    async def download(self, attempts: int = 3) -> list[RawItem]:
        """The mission stored on the vehicle; a transfer that times out (a busy link, or PX4 aborting a
        slow transfer: "Operation timeout, aborting transfer") is tried again, `attempts` in all."""
        attempt = 1
        while True:
            try:
                return from_mavsdk(await self._native(self.mission.download_mission()))
            except MissionRawError as exc:
                if exc.result == MissionRawResult.NO_MISSION_AVAILABLE:
                    return []
                if exc.result != MissionRawResult.TIMEOUT or attempt >= attempts:
                    raise VehicleError(
                        "mission download",
                        f"the vehicle did not send its mission ({attempt} attempt{'s' * (attempt > 1)})",
                        exc.result.name,
                    ) from None
                log.warning("mission download timed out (attempt %d of %d); trying again", attempt, attempts)
                attempt += 1

    async def upload(self, items: Sequence[RawItem], attempts: int = 3) -> UploadReport:
        """Upload `items`, verifying by download after any failure; at most `attempts` whole uploads."""
        if attempts < 1:
            raise ValueError("attempts must be >= 1")
        notes: list[str] = []
        self.mission_sent_at = time.monotonic()
        for attempt in range(1, attempts + 1):
            try:
                await self._native(self.mission.upload_mission(to_mavsdk(items)))
                return UploadReport(attempt, False)
            except MissionRawError as exc:
                if exc.result in _REFUSALS:
                    raise VehicleError(
                        "mission upload",
                        f"the vehicle refused the mission on attempt {attempt}",
                        exc.result.name,
                    ) from None
                upload_result = exc.result.name
            try:
                stored = await self.download()
            except VehicleError as exc:
                notes.append(f"attempt {attempt}: upload {upload_result}, verifying download {exc.result}")
                continue
            if same_mission(stored, items):
                log.info("upload reported %s but the vehicle holds the mission: success", upload_result)
                return UploadReport(attempt, True)
            notes.append(
                f"attempt {attempt}: upload {upload_result}, the vehicle holds {len(stored)} other items"
            )
        raise VehicleError(
            "mission upload", f"{attempts} attempts failed and none verified: " + "; ".join(notes)
        )

    # --- flying ---------------------------------------------------------------------------------

    async def snapshot(self) -> Snapshot:
        """The latest telemetry (MAVSDK keeps the last value of each stream)."""
        t = self.telemetry
        pos = await self._native(t.position())
        battery = await self._native(t.battery())
        landed = await self._native(t.landed_state())
        progress = await self._native(self.mission.mission_progress())
        health = await self._native(t.health())
        rc = await self._native(t.rc_status())
        return Snapshot(
            pos.latitude_deg,
            pos.longitude_deg,
            pos.absolute_altitude_m,
            battery.remaining_percent / 100,  # MAVSDK 4 reports percent; NaN until the first report
            LandedState(landed).name,
            await self._native(t.armed()),
            progress.current,
            progress.total,
            await self._native(self.system.is_connected()),
            FlightMode(await self._native(t.flight_mode())).name,
            health.is_global_position_ok,
            rc.was_available_once and not rc.is_available,
        )

    async def home(self) -> tuple[float, float, float]:
        """The vehicle's home position (lat, lon, altitude AMSL), waiting for the first report."""
        for _ in range(100):
            h = await self._native(self.telemetry.home())
            if not math.isnan(h.latitude_deg) and not (h.latitude_deg == 0 and h.longitude_deg == 0):
                return h.latitude_deg, h.longitude_deg, h.absolute_altitude_m
            await asyncio.sleep(0.1)
        raise VehicleError("home position", "the vehicle reported no home position within 10 s")

    async def arm_and_start(self) -> None:
        """Arm, then start the uploaded mission (DO_SET_MODE to PX4's AUTO.MISSION)."""
        try:
            await self._native(self.action.arm())
        except ActionError as exc:
            raise VehicleError("arm", "the vehicle did not arm", exc.result.name) from None
        try:
            await self._native(self.mission.start_mission())
        except MissionRawError as exc:
            raise VehicleError(
                "start mission", "the vehicle did not start the mission", exc.result.name
            ) from None

    async def start_again(self) -> None:
        """Arm and start the uploaded mission once more after a refusal; only what the vehicle says from
        now on counts for the take-off check."""
        self.mission_sent_at = time.monotonic()
        await self.arm_and_start()

    async def disarm(self) -> None:
        """Disarm on the ground (a refused start leaves PX4 armed until its own timeout)."""
        try:
            await self._native(self.action.disarm())
        except ActionError as exc:
            raise VehicleError("disarm", "the vehicle did not disarm", exc.result.name) from None

    async def restart_mission(self) -> None:
        """Make the uploaded mission current from item 0 and fly it (used to divert in flight)."""
        try:
            await self._native(self.mission.set_current_mission_item(0))
            await self._native(self.mission.start_mission())
        except MissionRawError as exc:
            raise VehicleError(
                "start mission", "the vehicle did not take the new mission", exc.result.name
            ) from None

    async def hold(self, timeout_s: float = 10.0) -> Snapshot:
        """Pause the mission: PX4's Hold (AUTO.LOITER), the vehicle stops and hovers where it is; returns
        once the vehicle reports the mode."""
        try:
            await self._native(self.mission.pause_mission())
        except MissionRawError as exc:
            raise VehicleError("pause", "the vehicle did not hold", exc.result.name) from None
        return await self._in_mode(FlightMode.HOLD, "pause", timeout_s)

    async def continue_mission(self, timeout_s: float = 10.0) -> Snapshot:
        """Fly the paused mission on (DO_SET_MODE AUTO.MISSION again: PX4 keeps the current item);
        returns once the vehicle reports the mode."""
        try:
            await self._native(self.mission.start_mission())
        except MissionRawError as exc:
            raise VehicleError(
                "continue", "the vehicle did not fly its mission on", exc.result.name
            ) from None
        return await self._in_mode(FlightMode.MISSION, "continue", timeout_s)

    async def _in_mode(self, mode: FlightMode, step: str, timeout_s: float) -> Snapshot:
        """The first snapshot in flight mode `mode`; `VehicleError` naming `step` after `timeout_s`."""
        deadline = time.monotonic() + timeout_s
        while True:
            s = await self.snapshot()
            if s.flight_mode == mode.name:
                return s
            if time.monotonic() > deadline:
                raise VehicleError(
                    step, f"the vehicle is in {s.flight_mode}, not {mode.name}, after {timeout_s:.0f} s"
                )
            await asyncio.sleep(0.05)

    def _check_takeoff(self, since: float, timed_out: bool, was_armed: bool, s: Snapshot) -> None:
        said = self.texts_since(since)
        refusals = [t.text for t in said if t.severity in _REFUSING]
        why = None
        if refusals:
            why = "the vehicle refused the mission"
        elif was_armed and not s.armed:
            why = "the vehicle disarmed without taking off"
        elif timed_out:
            why = f"the vehicle did not take off within {time.monotonic() - since:.0f} s"
        if why is not None:
            heard = refusals or [t.text for t in said if t.is_warning]
            error = StartRefused if refusals and s.on_ground else VehicleError
            said_what = ": it said " + "; ".join(f"'{t}'" for t in heard) if heard else ""
            raise error("take-off", why + said_what)

    async def _settled_at(
        self, where: tuple[float, float], tolerance_m: float, settle_s: float = 3.0
    ) -> Snapshot:
        """The landed vehicle's snapshot once its position report is within `tolerance_m` of `where`; the
        landed state may arrive before the last position report, so wait up to `settle_s` for it."""
        deadline = time.monotonic() + settle_s
        while True:
            s = await self.snapshot()
            d = s.distance_to_m(*where)
            if d <= tolerance_m:
                return s
            if time.monotonic() > deadline:
                raise VehicleError("flight", f"the vehicle landed {d:.0f} m from where it should have")
            await asyncio.sleep(0.05)

    async def follow(
        self,
        until_at: tuple[float, float],
        *,
        timeout_s: float,
        flown: bool = False,
        link_timeout_s: float = 20.0,
        arrival_tolerance_m: float = 10.0,
        on_sample: Callable[[Snapshot], None] | None = None,
        stop: asyncio.Event | None = None,
        period_s: float = 0.1,
        takeoff_timeout_s: float | None = None,
    ) -> tuple[Snapshot, bool]:
        """Follow a flight until the vehicle has flown (or `flown` says it did, when resuming) and stands
        landed and disarmed; then it must be within `arrival_tolerance_m` of `until_at`. Returns the latest
        snapshot and whether the flight ended that way (False: `stop` was set first).

        With `takeoff_timeout_s` (a mission just started), a vehicle that does not take off in that time,
        disarms on the ground or says it refuses (a STATUSTEXT of error severity) fails the flight with
        what it said: PX4 may acknowledge the mission's start and then reject the mission."""
        start = time.monotonic()
        lost_since: float | None = None
        was_armed = False
        while True:
            s = await self.snapshot()
            if on_sample is not None:
                on_sample(s)
            flown = flown or s.in_air
            if flown and s.on_ground and not s.armed:
                return await self._settled_at(until_at, arrival_tolerance_m), True
            if not flown and takeoff_timeout_s is not None:
                was_armed = was_armed or s.armed
                since = min(start, self.mission_sent_at or start)
                self._check_takeoff(since, time.monotonic() - start > takeoff_timeout_s, was_armed, s)
            if stop is not None and stop.is_set():
                return s, False
            now = time.monotonic()
            lost_since = None if s.connected else (lost_since or now)
            if lost_since is not None and now - lost_since > link_timeout_s:
                raise LinkLost("flight", f"no telemetry for {link_timeout_s:.0f} s: the link is lost")
            if now - start > timeout_s:
                raise VehicleError("flight", f"the vehicle has not landed after {timeout_s:.0f} s")
            await asyncio.sleep(period_s)
