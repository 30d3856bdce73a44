"""Fly a whole plan: sortie after sortie, with a battery swap at the hangar in between, resumable.

`Dispatcher.run` builds and checks every mission first (nothing is sent if one fails), then for each
sortie not yet done: checks the vehicle stands disarmed at the departure hangar with battery enough for
the mission plus the reserve, uploads (verified), arms and starts, follows the flight until the vehicle
stands landed and disarmed at the arrival hangar, and waits for the hangar to swap the battery. Every
step is saved in the `DispatchStore` before the next begins, so a restarted dispatch resumes at the
right sortie and never flies a finished one again: a sortie cut after its upload is first set to what
the vehicle shows (`_reconcile`: followed in flight, recorded landed if flown meanwhile), not re-flown.

Abort (`request_abort`): a vehicle in the air is sent to land at the nearest hangar of the plan by
uploading a two-item mission (waypoint over the hangar at the current or transit altitude, then a
precision landing) and restarting the mission from item 0; that works the same on PX4 and the mock and
keeps the precision landing, unlike RTL (which goes to home, the departure hangar).

Pause (`request_pause`, `request_continue`): a vehicle in the air is put in PX4's Hold (AUTO.LOITER)
where it is, status PAUSED and a "paused" event; a continue flies its mission on from the item it was
flying (AUTO.MISSION again), status RUNNING and a "continued" event. While paused the dispatch follows the
vehicle as in flight: its battery drains, PX4's failsafes and the battery check here still act, and an
abort lands it at the nearest hangar; a flight's time limit is lengthened by the time it held. A vehicle
that refuses the Hold (or the Mission mode again) flies on as it was ("pause refused", "continue
refused") and is asked again every `PAUSE_RETRY_S`. A pause asked while the vehicle is on the ground
(between sorties) holds the next sortie there until continued.

Pads: before each sortie's pre-flight check, the hangars' side (`Hangar.clear_to_land`) must give the
vehicle a pad at the hangar the sortie lands at; while every pad there is held by other vehicles the
sortie is held on the ground ("pad hold", status HELD), polled every `pad_poll_s`, and a hold longer
than `pad_timeout_s` fails the dispatch. A dispatcher flying alone (`SimulatedHangar`) is always clear.

Weather (`weather`, a `mission.weather.WeatherSource`): before the pre-flight check of each sortie not
yet uploaded, the conditions at the departure hangar are checked against `weather_limits`. Bad weather
(or none known) holds the dispatch on the ground: status HELD, a "weather hold" event with the reason,
the conditions polled every `weather_poll_s`; once they clear, status RUNNING again ("weather cleared")
and the sortie flies. A hold longer than `weather_timeout_s` fails the dispatch saying so (it can be
resumed later); an abort during a hold ends the dispatch aborted without flying. A vehicle in the air
is never held: a sortie uploaded or flying is followed whatever the weather.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import json
import logging
import math
from collections.abc import Callable
from dataclasses import astuple
from typing import NoReturn, Protocol

from mission.build import MissionOptions, SortieMission, build_plan, land_at
from mission.checks import Limits, MissionCheckError, check_missions, mission_time_s
from mission.flight import Leg, VehicleParams, legs
from mission.health import RETURN_MODE, HealthWatch
from mission.items import same_mission, to_raw
from mission.plan import GeoHangar, MissionPlan
from mission.store import DispatchEvent, DispatchState, DispatchStore, Status, Step
from mission.terrain import Point, path_over
from mission.vehicle import LinkLost, Snapshot, StartRefused, Vehicle, VehicleError, VehicleText
from mission.weather import Conditions, WeatherLimits, WeatherSource, WeatherUnavailable, hold_reason

log = logging.getLogger(__name__)
BATTERY_SLACK = 0.02
"""Of the endurance: how far the battery may fall behind the plan before the vehicle is diverted
(reports come in whole percent)."""
PAUSE_RETRY_S = 5.0
"""Seconds before a pause or continue the vehicle refused is asked of it again."""
DLL_ACTIONS = {0: "nothing", 1: "hold", 2: "return to launch", 3: "land", 5: "terminate", 6: "disarm"}
"""PX4's NAV_DLL_ACT values."""


class Hangar(Protocol):
    """The hangars' side: a pad to land on, and a swap of the battery of the vehicle standing in
    hangar `hangar_id`."""

    async def clear_to_land(self, hangar_id: str) -> str | None:
        """Give the vehicle a pad of hangar `hangar_id` for its next landing: None once it has one,
        else why not yet (every pad held by other vehicles)."""
        ...

    async def swap_battery(self, hangar_id: str) -> None:
        """Return when the hangar reports the battery swapped."""
        ...


class SimulatedHangar:
    """Every hangar swaps a battery in `swap_s` seconds (wall clock)."""

    def __init__(self, swap_s: float = 0.0):
        if not swap_s >= 0:
            raise ValueError(f"swap_s must be >= 0, got {swap_s}")
        self.swap_s = swap_s
        self.swaps: list[str] = []

    async def clear_to_land(self, hangar_id: str) -> str | None:
        return None  # one vehicle, its pads to itself

    async def swap_battery(self, hangar_id: str) -> None:
        await asyncio.sleep(self.swap_s)
        self.swaps.append(hangar_id)


class HeldTooLong(Exception):
    """A sortie held on the ground for the weather longer than the dispatcher's `weather_timeout_s`, or
    for a pad longer than its `pad_timeout_s`."""


def _duration(seconds: float) -> str:
    """'0.5 s', '45 s', '12 min', '2 h 5 min'."""
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 90:
        return f"{seconds:.0f} s"
    minutes = round(seconds / 60)
    return f"{minutes} min" if minutes < 60 else f"{minutes // 60} h {minutes % 60} min"


def _towers(ids: list[str]) -> str:
    """'3 towers (5, 6, 7)', the first ten named."""
    more = ", …" if len(ids) > 10 else ""
    return f"{len(ids)} tower{'s' if len(ids) != 1 else ''} ({', '.join(ids[:10])}{more})"


def fingerprint(missions: list[SortieMission]) -> str:
    """A digest of every item of every mission: a stored dispatch resumes only the very same missions."""
    data = [[astuple(r) for r in m.raw()] for m in missions]
    return hashlib.sha256(json.dumps(data).encode()).hexdigest()[:16]


class Dispatcher:
    """Flies `plan` on the vehicle at `vehicle_url`, persisting every step in `store`."""

    def __init__(
        self,
        plan: MissionPlan,
        vehicle_url: str,
        store: DispatchStore,
        hangar: Hangar,
        *,
        options: MissionOptions | None = None,
        limits: Limits | None = None,
        upload_attempts: int = 3,
        connect_timeout_s: float = 15.0,
        flight_timeout_s: float | None = None,
        battery_wait_s: float = 60.0,
        arrival_tolerance_m: float = 10.0,
        home_tolerance_m: float = 15.0,
        takeoff_timeout_s: float = 60.0,
        start_attempts: int = 3,
        start_retry_s: float = 2.0,
        on_event: Callable[[DispatchEvent], None] | None = None,
        on_telemetry: Callable[[int, Snapshot], None] | None = None,
        on_params: Callable[[VehicleParams], None] | None = None,
        weather: WeatherSource | None = None,
        weather_limits: WeatherLimits | None = None,
        weather_poll_s: float = 60.0,
        weather_timeout_s: float = 3600.0,
        pad_poll_s: float = 2.0,
        pad_timeout_s: float = 3600.0,
        link_timeout_s: float = 20.0,
        link_wait_s: float = 600.0,
        continues: DispatchState | None = None,
        paused: bool = False,
    ):
        """`continues`: the state of an earlier dispatch of the same missions that ended before its
        last sortie; a new dispatch (empty `store`) starts after the sorties that one finished.
        `paused`: a pause was asked and not continued (a dispatch resumed while paused)."""
        self.plan = plan
        self.url = vehicle_url
        self.store = store
        self.hangar = hangar
        self.options = options or MissionOptions()
        self.limits = limits or Limits()
        self.upload_attempts = upload_attempts
        self.connect_timeout_s = connect_timeout_s
        self.flight_timeout_s = flight_timeout_s
        self.battery_wait_s = battery_wait_s
        self.arrival_tolerance_m = arrival_tolerance_m
        self.home_tolerance_m = home_tolerance_m
        self.takeoff_timeout_s = takeoff_timeout_s
        if start_attempts < 1 or start_retry_s < 0:
            raise ValueError(
                f"start_attempts must be >= 1 and start_retry_s >= 0, got {start_attempts}, {start_retry_s}"
            )
        self.start_attempts = start_attempts
        self.start_retry_s = start_retry_s
        if not link_timeout_s > 0 or not link_wait_s >= 0:
            raise ValueError(
                f"link_timeout_s must be > 0 and link_wait_s >= 0, got {link_timeout_s}, {link_wait_s}"
            )
        self.link_timeout_s = link_timeout_s
        self.link_wait_s = link_wait_s
        self.vehicle_params: VehicleParams | None = None
        self.on_event = on_event
        self.on_telemetry = on_telemetry
        self.on_params = on_params
        if not weather_poll_s > 0 or not weather_timeout_s >= 0:
            raise ValueError(
                f"weather_poll_s must be > 0 and weather_timeout_s >= 0, got {weather_poll_s} and "
                f"{weather_timeout_s}"
            )
        self.weather = weather
        self.weather_limits = weather_limits or WeatherLimits()
        self.weather_poll_s = weather_poll_s
        self.weather_timeout_s = weather_timeout_s
        if not pad_poll_s > 0 or not pad_timeout_s >= 0:
            raise ValueError(
                f"pad_poll_s must be > 0 and pad_timeout_s >= 0, got {pad_poll_s}, {pad_timeout_s}"
            )
        self.pad_poll_s, self.pad_timeout_s = pad_poll_s, pad_timeout_s
        self.missions = build_plan(plan, self.options)
        self.continues = continues
        self._abort = asyncio.Event()
        self._pause = paused
        """Whether the operator wants the dispatch paused (`request_pause`, `request_continue`)."""
        self._paused_now = False
        """Whether the vehicle holds for a pause now (in the air)."""
        self._paused_at = 0.0
        self._held_s = 0.0
        """Seconds the vehicle held for pauses in this run (a flight's time limit is lengthened by them)."""
        self._refused: bool | None = None
        """The request (True: pause, False: continue) the vehicle refused last, until one is done."""
        self._pause_retry_at = 0.0
        self._wake = asyncio.Event()
        """Set by an abort or a pause or continue: a flight being followed stops being followed to act."""
        self._divert: str | None = None
        """Why the vehicle turns to the nearest hangar on its own account (the battery), else None."""

    # --- public ---------------------------------------------------------------------------------

    def request_abort(self) -> None:
        """Stop the dispatch: a flying vehicle lands at the nearest hangar, no further sortie starts."""
        self._abort.set()
        self._wake.set()

    def request_pause(self) -> None:
        """Hold a flying vehicle where it is (or the next sortie on the ground) until `request_continue`."""
        if not self._pause:
            self._pause, self._pause_retry_at = True, 0.0
            self._wake.set()

    def request_continue(self) -> None:
        """Fly the paused mission on from where it paused (or start the sortie held on the ground)."""
        if self._pause:
            self._pause, self._pause_retry_at = False, 0.0
            self._wake.set()

    async def abort(self) -> DispatchState:
        """Abort a dispatch that is not running here (e.g. after a restart): connect, land a flying vehicle
        at the nearest hangar, and mark the dispatch aborted. A running `run` takes `request_abort`."""
        state, _ = self._load()
        try:
            async with await Vehicle.connect(self.url, self.connect_timeout_s) as vehicle:
                return await self._land_nearest(vehicle, state)
        except VehicleError as exc:
            return self._fail(state, f"abort: {exc}")

    async def run(self) -> DispatchState:
        """Fly (or resume) the plan; the returned state says done, failed (with the error) or aborted."""
        state, created = self._load()
        if state.status == Status.DONE:
            return state
        try:
            check_missions(self.missions, self.plan, self.limits)
        except MissionCheckError as exc:
            return self._fail(state, str(exc))
        self._set_status(state, Status.RUNNING)
        if not created:
            self._event("dispatch resumed", state.current)
        else:
            flown = [k + 1 for k, step in enumerate(state.steps) if step == Step.DONE]
            self._event("dispatch started", state.current, **({"flown_before": flown} if flown else {}))
        try:
            vehicle = await Vehicle.connect(self.url, self.connect_timeout_s)
        except VehicleError as exc:
            return self._fail(state, str(exc))
        try:
            async with vehicle:
                await self._read_params(vehicle)
                while True:
                    try:
                        for k, mission in enumerate(self.missions):
                            if state.steps[k] == Step.DONE:
                                continue
                            await self._sortie(vehicle, state, k, mission)
                            if self._abort.is_set():
                                return await self._land_nearest(vehicle, state)
                        break
                    except LinkLost as exc:
                        await self._wait_for_link(vehicle, state, exc)
        except VehicleError as exc:
            return self._fail(
                state, f"sortie {state.current + 1 if state.current is not None else '-'}: {exc}"
            )
        except HeldTooLong as exc:
            return self._fail(state, str(exc))
        self._set_status(state, Status.DONE)
        self._event("dispatch done")
        return state

    # --- steps ----------------------------------------------------------------------------------

    def _load(self) -> tuple[DispatchState, bool]:
        """The stored state of these missions, or a new one (then True: the dispatch starts, not resumes)."""
        fp = fingerprint(self.missions)
        state = self.store.load()
        if state is None:
            state = DispatchState(self.plan.name, fp, [Step.PENDING] * len(self.missions))
            if self.continues is not None:
                self._continue(state, self.continues)
            self.store.save(state)
            return state, True
        if state.fingerprint != fp or len(state.steps) != len(self.missions):
            raise ValueError(
                f"the stored dispatch is of other missions (plan '{state.plan_name}', fingerprint "
                f"{state.fingerprint}); these are {fp}: start a new dispatch with an empty store"
            )
        return state, False

    def _continue(self, state: DispatchState, earlier: DispatchState) -> None:
        """Start new `state` after the sorties `earlier` finished (their towers inspected); the one it
        was cut in is flown whole."""
        if earlier.fingerprint != state.fingerprint or len(earlier.steps) != len(state.steps):
            raise ValueError(
                f"the earlier dispatch of plan '{earlier.plan_name}' flew other missions (fingerprint "
                f"{earlier.fingerprint}, these are {state.fingerprint}): it cannot be continued"
            )
        for k, step in enumerate(earlier.steps):
            if step == Step.DONE:
                state.steps[k] = Step.DONE
                state.inspected += [ins.tower.id for ins in self.missions[k].inspections]

    def _set_status(self, state: DispatchState, status: Status, error: str | None = None) -> None:
        """Write the dispatch's status (and its error, None but when it fails): the one place that does."""
        state.status, state.error = status, error
        self.store.save(state)

    def _set(self, state: DispatchState, k: int, step: Step, **detail: object) -> None:
        state.steps[k] = step
        self.store.save(state)
        self._event(str(step), k, **detail)

    def _event(self, kind: str, k: int | None = None, **detail: object) -> None:
        event = DispatchEvent(kind, None if k is None else k + 1, dict(detail))
        self.store.append_event(event)
        log.info("dispatch %s: %s %s", self.plan.name, kind, detail or "")
        if self.on_event is not None:
            self.on_event(event)

    def _fail(self, state: DispatchState, error: str) -> DispatchState:
        self._set_status(state, Status.FAILED, error)
        self._event("dispatch failed", state.current, error=error)
        return state

    def _report(self, k: int | None) -> Callable[[Snapshot], None]:
        """Hands each snapshot of sortie `k` (0-based; None: none current) to `on_telemetry`."""
        sortie = 0 if k is None else k + 1

        def report(s: Snapshot) -> None:
            if self.on_telemetry is not None:
                self.on_telemetry(sortie, s)

        return report

    async def _read_params(self, vehicle: Vehicle) -> None:
        """Read the parameters the vehicle flies by: from here on missions are priced with them."""
        params, missing = await vehicle.params()
        self.vehicle_params = params
        if self.on_params is not None:
            self.on_params(params)
        cruise = self.plan.uav.cruise_speed_mps
        self._event(
            "vehicle parameters",
            speed_mps=params.speed_mps(cruise),
            MPC_XY_VEL_MAX=params.MPC_XY_VEL_MAX,
            MPC_Z_V_AUTO_UP=params.MPC_Z_V_AUTO_UP,
            MPC_Z_V_AUTO_DN=params.MPC_Z_V_AUTO_DN,
            MPC_LAND_SPEED=params.MPC_LAND_SPEED,
            failsafe=self._failsafe(),
            missing=missing,
        )
        if params.NAV_DLL_ACT == 0:
            self._event(
                "link-loss failsafe disabled",
                why="NAV_DLL_ACT is 0: PX4 does nothing of its own on a lost link; in a mission it flies on "
                "and lands at the mission's end",
            )
        if params.speed_mps(cruise) < cruise:
            self._event(
                "vehicle slower than planned",
                plan_mps=cruise,
                vehicle_mps=params.speed_mps(cruise),
                why=f"MPC_XY_VEL_MAX is {params.MPC_XY_VEL_MAX:g} m/s",
            )

    def _failsafe(self) -> str:
        """What the vehicle does on a lost link, in words (PX4's NAV_DLL_ACT after COM_DL_LOSS_T)."""
        p = self.vehicle_params or VehicleParams()
        action = DLL_ACTIONS.get(int(p.NAV_DLL_ACT), f"action {p.NAV_DLL_ACT:g}")
        return (
            f"NAV_DLL_ACT {p.NAV_DLL_ACT:g}: {action} after {p.COM_DL_LOSS_T:g} s without the ground station"
        )

    async def _wait_for_link(self, vehicle: Vehicle, state: DispatchState, lost: LinkLost) -> None:
        """The link is lost in flight: the dispatch is LINK_LOST while the vehicle flies on by its
        failsafe; back to RUNNING when telemetry returns within `link_wait_s` (then each sortie is
        reconciled with what the vehicle shows, as after a restart), else `LinkLost` again."""
        k = state.current
        self._set_status(state, Status.LINK_LOST)
        self._event("link lost", k, error=str(lost), waiting_s=self.link_wait_s, failsafe=self._failsafe())
        loop = asyncio.get_running_loop()
        began = loop.time()
        while loop.time() - began < self.link_wait_s:
            if (await vehicle.snapshot()).connected:
                await asyncio.sleep(1.0)  # fresh telemetry first: what it showed before the cut is stale
                s = await vehicle.snapshot()
                self._set_status(state, Status.PAUSED if self._paused_now else Status.RUNNING)
                self._event(
                    "link regained",
                    k,
                    lost_s=round(loop.time() - began + self.link_timeout_s, 1),
                    in_air=s.in_air,
                    armed=s.armed,
                    battery=s.battery_fraction,
                    mission_current=s.mission_current,
                )
                return
            if self._abort.is_set():
                raise LinkLost("abort", "the link is lost: the vehicle cannot be told to land")
            await asyncio.sleep(0.2)
        raise LinkLost(
            "flight",
            f"no telemetry for {self.link_timeout_s + self.link_wait_s:.0f} s; the vehicle flies on by its "
            f"failsafe ({self._failsafe()})",
        )

    def _battery_short(self, priced: list[Leg], s: Snapshot, elapsed_s: float | None) -> str | None:
        """Why the battery no longer covers the rest of the mission with the reserve, or None: what is
        left to fly (of the mission's legs `priced` as `_priced` prices them) against the battery above
        the reserve (the battery's fraction of the UAV's endurance, the plan's unit). What is left is the
        plan's time less the time flown since the start (`elapsed_s`, the vehicle's clock, when this
        dispatcher saw the start), and at least what follows the item under way."""
        if not (math.isfinite(s.battery_fraction) and s.mission_total and s.mission_current > 0):
            return None
        total = priced[-1].cumulative_s
        through = [leg.cumulative_s for leg in priced if leg.item_index <= s.mission_current]
        left = total - max(through, default=0.0)
        if elapsed_s is not None:
            left = max(left, total - elapsed_s)
        uav = self.plan.uav
        have = s.battery_fraction * uav.endurance_s - uav.reserve_s
        if left <= have + BATTERY_SLACK * uav.endurance_s:
            return None
        return (
            f"the battery is at {s.battery_fraction:.0%} with {left:.0f} s of the mission left, which needs "
            f"{(left + uav.reserve_s) / uav.endurance_s:.0%} with the {uav.reserve_fraction:.0%} reserve: "
            "it drains faster than planned"
        )

    def _priced(self, mission: SortieMission) -> list[Leg]:
        """The mission's legs as `_energy_s` prices them."""
        if self.vehicle_params is None:
            return mission_time_s(mission, self.plan)
        h, params = mission.sortie.from_hangar, self.vehicle_params
        return legs(
            mission.items,
            (h.lat_deg, h.lon_deg, h.elevation_m),
            params.flight(self.plan.flight),
            params.MPC_XY_CRUISE,
            max_speed_mps=params.MPC_XY_VEL_MAX,
            wind=self.plan.wind,
        )

    def _profile_s(self, mission: SortieMission) -> float:
        """The mission's time in the air by the plan's profile (what the plan was made with)."""
        return mission_time_s(mission, self.plan)[-1].cumulative_s

    def _energy_s(self, mission: SortieMission) -> float:
        """The mission's time in the air: as the vehicle flies it once its parameters are known (arming
        to disarmed), else by the plan's profile."""
        return self._priced(mission)[-1].cumulative_s

    async def _sortie(self, vehicle: Vehicle, state: DispatchState, k: int, mission: SortieMission) -> None:
        if state.steps[k] in (Step.UPLOADED, Step.STARTED, Step.AIRBORNE):
            await self._reconcile(vehicle, state, k, mission)
        if state.steps[k] in (Step.PENDING, Step.UPLOADED):
            await self._pause_gate(state, k, mission)
            if self._abort.is_set():
                return
            if state.steps[k] == Step.PENDING:
                await self._weather_gate(state, k, mission)
                if self._abort.is_set():
                    return
                await self._pad_gate(state, k, mission)
                if self._abort.is_set():
                    return
            await self._preflight(vehicle, k, mission)
            report = await vehicle.upload(mission.raw(), self.upload_attempts)
            self._set(state, k, Step.UPLOADED, attempts=report.attempts, verified=report.verified_by_download)
            await vehicle.arm_and_start()
            self._set(state, k, Step.STARTED)
        if state.steps[k] in (Step.STARTED, Step.AIRBORNE):
            await self._follow_started(vehicle, state, k, mission)
        if state.steps[k] == Step.LANDED and not self._abort.is_set():
            if k + 1 < len(self.missions):
                await self.hangar.swap_battery(mission.sortie.to_hangar.id)
            self._set(state, k, Step.DONE, hangar=mission.sortie.to_hangar.id)

    async def _follow_started(
        self, vehicle: Vehicle, state: DispatchState, k: int, mission: SortieMission
    ) -> None:
        """Follow the sortie; a start the vehicle refused on the ground is tried again after
        `start_retry_s`, `start_attempts` in all, each refusal an event with what the vehicle said; after
        the last the vehicle is disarmed, ready for the next dispatch."""
        for attempt in range(1, self.start_attempts + 1):
            try:
                await self._follow(vehicle, state, k, mission)
                return
            except StartRefused as exc:
                if attempt == self.start_attempts or self._abort.is_set():
                    await vehicle.disarm()
                    raise
                self._event("start refused", k, attempt=attempt, said=exc.detail)
                await asyncio.sleep(self.start_retry_s)
                await vehicle.start_again()

    async def _pause_gate(self, state: DispatchState, k: int, mission: SortieMission) -> None:
        """Hold sortie `k` on the ground (status PAUSED) while a pause is asked; returns once it is
        continued, or at an abort request."""
        if not self._pause or self._abort.is_set():
            return
        hangar = mission.sortie.from_hangar.id
        loop = asyncio.get_running_loop()
        began = loop.time()
        self._set_status(state, Status.PAUSED)
        self._event("paused", k, on_ground=True, hangar=hangar)
        while self._pause and not self._abort.is_set():
            self._wake.clear()
            await self._wake.wait()
        if not self._abort.is_set():
            self._set_status(state, Status.RUNNING)
            self._event("continued", k, on_ground=True, hangar=hangar, paused_s=round(loop.time() - began, 1))

    def _pause_due(self) -> bool:
        """Whether the flying vehicle is to be held or flown on now: a pause or continue asked and not yet
        done, no abort, and no refusal of it within `PAUSE_RETRY_S`."""
        wanted = self._pause != self._paused_now and not self._abort.is_set()
        return wanted and asyncio.get_running_loop().time() >= self._pause_retry_at

    async def _apply_pause(self, vehicle: Vehicle, state: DispatchState, k: int, health: HealthWatch) -> None:
        """Hold the flying vehicle for a pause, or fly it on after one; the Hold is ours, so the health
        watch is told it is no failsafe. A vehicle that refuses is left as it flies, said once per
        request ("pause refused", "continue refused"), and asked again after `PAUSE_RETRY_S`."""
        loop = asyncio.get_running_loop()
        pause = self._pause
        try:
            s = await (vehicle.hold() if pause else vehicle.continue_mission())
        except VehicleError as exc:
            self._pause_retry_at = loop.time() + PAUSE_RETRY_S
            if self._refused != pause:
                self._refused = pause
                what = "the vehicle flies its mission on" if pause else "the vehicle holds where it is"
                self._event(f"{'pause' if pause else 'continue'} refused", k, said=exc.detail, words=what)
            return
        self._refused = None
        health.mode, self._paused_now = s.flight_mode, pause
        self._set_status(state, Status.PAUSED if pause else Status.RUNNING)
        detail = {"battery": s.battery_fraction, "mission_current": s.mission_current}
        if pause:
            self._paused_at = loop.time()
            where = {
                "lat_lon": [s.latitude_deg, s.longitude_deg],
                "altitude_amsl_m": round(s.altitude_amsl_m, 1),
            }
            self._event("paused", k, **where, **detail)
        else:
            paused_s = loop.time() - self._paused_at
            self._held_s += paused_s
            self._event("continued", k, paused_s=round(paused_s, 1), **detail)

    async def _conditions(self, hangar: GeoHangar) -> tuple[Conditions | None, str | None]:
        """The weather at `hangar` and why it holds a sortie (None: fly); unknown weather holds too."""
        assert self.weather is not None
        try:
            conditions = await self.weather.conditions(hangar.lat_deg, hangar.lon_deg)
        except WeatherUnavailable as exc:
            return None, f"weather unknown: {exc}"
        return conditions, hold_reason(conditions, self.weather_limits)

    def _weather_detail(self, hangar: GeoHangar, conditions: Conditions | None) -> dict[str, object]:
        if conditions is None:
            return {"hangar": hangar.id}
        c = conditions.to_dict()
        return {"hangar": hangar.id, "weather_time": c.pop("time"), **c}

    async def _weather_gate(self, state: DispatchState, k: int, mission: SortieMission) -> None:
        """Hold sortie `k` on the ground while the weather at its departure hangar is not fit to fly;
        returns when it is, or at an abort request (the status stays HELD: the caller ends the dispatch
        aborted); raises `HeldTooLong` after `weather_timeout_s` of holding."""
        if self.weather is None:
            return
        hangar = mission.sortie.from_hangar
        loop = asyncio.get_running_loop()
        held_at: float | None = None
        while True:
            conditions, reason = await self._conditions(hangar)
            now = loop.time()
            if reason is None:
                assert conditions is not None
                if held_at is None:
                    self._event("weather ok", k, **self._weather_detail(hangar, conditions))
                else:
                    self._set_status(state, Status.RUNNING)
                    self._event(
                        "weather cleared",
                        k,
                        held_s=round(now - held_at, 1),
                        **self._weather_detail(hangar, conditions),
                    )
                return
            if held_at is None:
                held_at = now
                self._set_status(state, Status.HELD)
                self._event("weather hold", k, reason=reason, **self._weather_detail(hangar, conditions))
            elif now - held_at >= self.weather_timeout_s:
                raise HeldTooLong(
                    f"sortie {k + 1}: held {_duration(now - held_at)} at hangar '{hangar.id}' for weather "
                    f"({reason}) and gave up"
                )
            wait = min(self.weather_poll_s, max(0.0, held_at + self.weather_timeout_s - now))
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._abort.wait(), wait)
            if self._abort.is_set():
                return

    async def _pad_gate(self, state: DispatchState, k: int, mission: SortieMission) -> None:
        """Hold the sortie on the ground (status HELD, a "pad hold" event saying who holds the pads)
        until the hangar it lands at gives the vehicle a pad ("pad clear"), so that two vehicles never
        meet on one; returns at an abort request; raises `HeldTooLong` after `pad_timeout_s`."""
        hangar = mission.sortie.to_hangar
        if hangar.id == mission.sortie.from_hangar.id:
            return  # it lands on the pad it takes off from, its own (and no outage holds it)
        loop = asyncio.get_running_loop()
        held_at: float | None = None
        while (reason := await self.hangar.clear_to_land(hangar.id)) is not None:
            now = loop.time()
            if held_at is None:
                held_at = now
                self._set_status(state, Status.HELD)
                self._event("pad hold", k, hangar=hangar.id, reason=reason)
            elif now - held_at >= self.pad_timeout_s:
                raise HeldTooLong(
                    f"sortie {k + 1}: held {_duration(now - held_at)} for a pad at hangar '{hangar.id}' "
                    f"({reason}) and gave up"
                )
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._abort.wait(), self.pad_poll_s)
            if self._abort.is_set():
                return
        if held_at is not None:
            self._set_status(state, Status.RUNNING)
            self._event("pad clear", k, hangar=hangar.id, held_s=round(loop.time() - held_at, 1))

    async def _reconcile(
        self, vehicle: Vehicle, state: DispatchState, k: int, mission: SortieMission
    ) -> None:
        """After a restart, set a sortie that was cut after its upload to what the vehicle shows: flying
        it (AIRBORNE), armed on the ground before its first item (started again: the process may have died
        between arming and starting; STARTED), landed after flying it while nobody watched (LANDED), or
        not yet started (UPLOADED: it is flown from the pre-flight check on). The process may have died
        between starting the mission and saving that, so UPLOADED is checked like STARTED."""
        s = await vehicle.snapshot()
        if s.in_air or s.armed:
            if not same_mission(await vehicle.download(), mission.raw()):
                raise VehicleError("resume", "the armed vehicle holds another mission than this sortie's")
            if s.in_air or s.mission_current > 0:  # flying it, or landed from it and not yet disarmed
                self._set(state, k, Step.AIRBORNE, resumed=True)
            else:  # armed at the departure hangar, the mission perhaps never started: (re)start it
                await vehicle.arm_and_start()
                self._set(state, k, Step.STARTED, resumed=True, restarted=True)
        elif state.steps[k] == Step.AIRBORNE and self._back_home(s, mission):
            self._set(state, k, Step.PENDING, returned=mission.sortie.from_hangar.id)
        elif state.steps[k] == Step.AIRBORNE or await self._flown_unwatched(vehicle, s, mission):
            self._check_at(s, mission.sortie.to_hangar, "resume")
            self._unwatched(state, k, mission)
            self._set(state, k, Step.LANDED, resumed=True)
        else:
            state.steps[k] = Step.UPLOADED

    def _unwatched(self, state: DispatchState, k: int, mission: SortieMission) -> None:
        """The towers of a sortie landed at its arrival hangar that were passed while nobody watched (a
        restart, a lost link)."""
        for ins in mission.inspections:
            self._inspected(state, k, ins.tower.id, battery=None, unwatched=True)

    def _back_home(self, s: Snapshot, mission: SortieMission) -> bool:
        """A sortie seen in the air came back down at its departure hangar, not its arrival one (PX4's
        return on a lost link or low battery): it is flown again from the pre-flight check."""
        sortie = mission.sortie
        home, arrival = sortie.from_hangar, sortie.to_hangar
        near = s.distance_to_m(home.lat_deg, home.lon_deg) <= self.arrival_tolerance_m
        returned = s.flight_mode == RETURN_MODE  # PX4 keeps the mode after landing: a round trip too
        return near and (
            returned or s.distance_to_m(arrival.lat_deg, arrival.lon_deg) > self.arrival_tolerance_m
        )

    async def _flown_unwatched(self, vehicle: Vehicle, s: Snapshot, mission: SortieMission) -> bool:
        """Whether the landed, disarmed vehicle flew this sortie while no dispatcher watched: it holds the
        sortie's mission and its progress has moved on, or it stands at the arrival hangar, away from the
        departure one. (PX4 may reset the progress after landing, so a round trip to the departure
        hangar that was flown unwatched counts as not flown and is flown again.)"""
        if not same_mission(await vehicle.download(), mission.raw()):
            return False
        sortie = mission.sortie
        moved = (
            s.distance_to_m(sortie.from_hangar.lat_deg, sortie.from_hangar.lon_deg) > self.arrival_tolerance_m
        )
        arrived = (
            s.distance_to_m(sortie.to_hangar.lat_deg, sortie.to_hangar.lon_deg) <= self.arrival_tolerance_m
        )
        return s.mission_current > 0 or (moved and arrived)

    def _check_at(self, s: Snapshot, hangar: GeoHangar, step: str) -> None:
        d = s.distance_to_m(hangar.lat_deg, hangar.lon_deg)
        if d > self.arrival_tolerance_m:
            raise VehicleError(step, f"the vehicle stands {d:.0f} m from hangar '{hangar.id}'")

    async def _preflight(self, vehicle: Vehicle, k: int, mission: SortieMission) -> None:
        """On the ground, disarmed, at the departure hangar, with battery for the mission and the reserve."""
        s = await vehicle.snapshot()
        if not s.on_ground or s.armed:
            raise VehicleError(
                "pre-flight", f"the vehicle is {s.landed_state}, armed={s.armed}; it must be landed"
            )
        self._check_at(s, mission.sortie.from_hangar, "pre-flight")
        await self._check_home(vehicle, mission)
        need = self._profile_s(mission) / self.plan.uav.endurance_s + self.plan.uav.reserve_fraction
        priced = self._energy_s(mission)
        if priced > self.plan.uav.usable_s:
            self._event(
                "longer than the battery as the vehicle flies it",
                k,
                planned_s=round(priced, 1),
                usable_s=round(self.plan.uav.usable_s, 1),
            )
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.battery_wait_s
        while not s.battery_fraction >= need:  # NaN (unknown) is not enough either
            if loop.time() > deadline:
                raise VehicleError(
                    "pre-flight",
                    f"battery at {s.battery_fraction:.0%} at hangar '{mission.sortie.from_hangar.id}'; "
                    f"sortie {k + 1} needs {need:.0%} (mission and reserve)",
                )
            await asyncio.sleep(0.1)
            s = await vehicle.snapshot()
        self._event("pre-flight ok", k, battery=s.battery_fraction, needed=round(need, 3))

    async def _check_home(self, vehicle: Vehicle, mission: SortieMission) -> None:
        """The vehicle's home altitude must be the departure hangar's elevation: the mission's altitudes
        are AMSL from the plan's elevations, and a vehicle elsewhere would fly them too low (PX4 refuses a
        take-off below home, after acknowledging the start)."""
        _, _, home_alt = await vehicle.home()
        h = mission.sortie.from_hangar
        if abs(home_alt - h.elevation_m) > self.home_tolerance_m:
            raise VehicleError(
                "pre-flight",
                f"the vehicle's home altitude is {home_alt:.1f} m AMSL but hangar '{h.id}' stands at "
                f"{h.elevation_m:.1f} m in the plan ({abs(home_alt - h.elevation_m):.0f} m apart, more "
                f"than {self.home_tolerance_m:.0f} m): the mission's altitudes do not fit; correct the "
                "hangar's elevation",
            )
        take_off = mission.takeoff_altitude_amsl_m
        if take_off <= home_alt:
            raise VehicleError(
                "pre-flight",
                f"the take-off altitude {take_off:.1f} m AMSL is not above the vehicle's home altitude "
                f"{home_alt:.1f} m",
            )

    def _inspected(self, state: DispatchState, k: int, tower: str, **detail: object) -> None:
        """Record tower `tower` of sortie `k` inspected, once."""
        if tower not in state.inspected:
            state.inspected.append(tower)
            self.store.save(state)
            self._event("tower inspected", k, tower=tower, **detail)

    async def _follow(self, vehicle: Vehicle, state: DispatchState, k: int, mission: SortieMission) -> None:
        priced = self._priced(mission)  # once: the battery check reads it at every sample
        planned_s = priced[-1].cumulative_s
        low = [math.inf]
        report = self._report(k)
        watched_start = state.steps[k] == Step.STARTED
        started_at = vehicle.clock_s()
        said = len(vehicle.texts)
        health = HealthWatch(self.vehicle_params or VehicleParams())
        if self._paused_now:  # followed again (a lost link came back): the vehicle holds for the pause
            health.mode = "HOLD"
        first = await vehicle.snapshot()

        def sample(s: Snapshot) -> None:
            nonlocal said
            report(s)
            texts = vehicle.texts[said:]
            said += len(texts)
            for text in texts:
                self._vehicle_said(k, text)
            for kind, detail in health.see(s, texts):
                self._event(kind, k, **detail)
            if s.in_air and math.isfinite(s.battery_fraction):
                low[0] = min(low[0], s.battery_fraction)
                if state.steps[k] == Step.STARTED:
                    self._set(state, k, Step.AIRBORNE)
            if state.steps[k] != Step.AIRBORNE:
                return  # before take-off the progress may still be the previous mission's (PX4)
            if self._pause_due():
                self._wake.set()  # a pause asked before the take-off, now in the air; or a retry
            for ins in mission.inspections:
                if s.mission_current > ins.item_index and s.mission_total:
                    self._inspected(state, k, ins.tower.id, battery=s.battery_fraction)
            if self._divert is None and not self._abort.is_set():
                now, elapsed = vehicle.clock_s(), None
                if watched_start and started_at is not None and now is not None:
                    elapsed = now - started_at
                self._divert = self._battery_short(priced, s, elapsed)
                if self._divert is not None:
                    self.request_abort()

        to = mission.sortie.to_hangar
        loop = asyncio.get_running_loop()
        # the flight's time limit, lengthened by the time it held for pauses
        deadline, held_before = loop.time() + (self.flight_timeout_s or 2 * planned_s + 120), self._held_s
        try:
            while True:
                self._wake.clear()
                airborne = state.steps[k] == Step.AIRBORNE
                if airborne and self._pause_due():
                    await self._apply_pause(vehicle, state, k, health)
                left_s = deadline + self._held_s - held_before - loop.time()
                s, finished = await vehicle.follow(
                    (to.lat_deg, to.lon_deg),
                    link_timeout_s=self.link_timeout_s,
                    flown=airborne,
                    # paused, it holds until continued or its battery's failsafe takes it down
                    timeout_s=2 * self.plan.uav.endurance_s if self._paused_now else max(0.0, left_s),
                    arrival_tolerance_m=self.arrival_tolerance_m,
                    on_sample=sample,
                    stop=self._wake,
                    takeoff_timeout_s=self.takeoff_timeout_s if watched_start else None,
                )
                if finished or self._abort.is_set():
                    break
            if finished and self._paused_now:  # down while paused (a failsafe): no longer holding
                self._paused_now = False
                self._set_status(state, Status.RUNNING)
        except LinkLost:
            raise
        except VehicleError as exc:
            if health.failsafe is None:
                raise
            await self._cut_by_failsafe(vehicle, state, k, mission, health.failsafe, exc.detail)
        if not finished:
            return  # aborted in flight
        missed = [i.tower.id for i in mission.inspections if i.tower.id not in state.inspected]
        if health.failsafe is not None and missed:  # a return to a round trip's hangar: not flown
            await self._cut_by_failsafe(
                vehicle, state, k, mission, health.failsafe, "it landed before the mission's end"
            )
        self._unwatched(state, k, mission)
        ended_at = vehicle.clock_s()
        flown_s = None
        if watched_start and started_at is not None and ended_at is not None:
            flown_s = ended_at - started_at
        used = first.battery_fraction - s.battery_fraction if watched_start else math.nan
        self._set(
            state,
            k,
            Step.LANDED,
            hangar=to.id,
            battery=s.battery_fraction,
            battery_min=low[0] if math.isfinite(low[0]) else None,
            planned_s=round(planned_s, 1),
            flown_s=None if flown_s is None else round(flown_s, 1),
            planned_battery=round(planned_s / self.plan.uav.endurance_s, 3),
            flown_battery=round(used, 3) if math.isfinite(used) else None,
        )

    async def _cut_by_failsafe(
        self, vehicle: Vehicle, state: DispatchState, k: int, mission: SortieMission, failsafe: str, what: str
    ) -> NoReturn:
        """Fail sortie `k`, which the vehicle's failsafe took out of its mission: landed back at its
        departure hangar it is to be flown again (PENDING), else it stays where it is."""
        s = await vehicle.snapshot()
        home = mission.sortie.from_hangar
        if s.on_ground and s.distance_to_m(home.lat_deg, home.lon_deg) <= self.arrival_tolerance_m:
            self._set(state, k, Step.PENDING, returned=home.id, why=f"the vehicle {failsafe}")
            what = f"it landed back at its departure hangar '{home.id}' (a resume flies the sortie again)"
        skipped = self._skipped(state, k)
        raise VehicleError(
            "flight",
            f"the vehicle's failsafe took over: it {failsafe}; {what}; {_towers(skipped)} not inspected",
        )

    def _skipped(self, state: DispatchState, k: int) -> list[str]:
        """The plan's towers not inspected, said as a "towers skipped" event of sortie `k`."""
        skipped = [t.id for t in self.plan.towers if t.id not in state.inspected]
        self._event("towers skipped", k, towers=skipped)
        return skipped

    def _vehicle_said(self, k: int, text: VehicleText) -> None:
        self._event("vehicle says", k, severity=text.severity, text=text.text)

    def _way_down(self, s: Snapshot) -> tuple[GeoHangar, float, list[Point] | None]:
        """Where a vehicle in the air at `s` lands when aborted or diverted: the nearest hangar, at the
        current or transit altitude, over via points that keep the terrain clearance where the plan has
        a DEM (the nearest hangar with such a path; with none, the nearest, straight: via None)."""
        by_distance = sorted(self.plan.hangars, key=lambda h: s.distance_to_m(h.lat_deg, h.lon_deg))
        here = (s.latitude_deg, s.longitude_deg, s.altitude_amsl_m)
        ground, clearance = self.limits.terrain, self.limits.terrain_clearance_m
        for hangar in by_distance:
            altitude = max(s.altitude_amsl_m, hangar.elevation_m + self.plan.flight.transit_height_m)
            if ground is None:
                return hangar, altitude, []
            via = path_over(ground, here, (hangar.lat_deg, hangar.lon_deg, altitude), clearance)
            if via is not None:
                return hangar, altitude, via
        hangar = by_distance[0]
        return hangar, max(s.altitude_amsl_m, hangar.elevation_m + self.plan.flight.transit_height_m), None

    async def _land_nearest(self, vehicle: Vehicle, state: DispatchState) -> DispatchState:
        s = await vehicle.snapshot()
        if state.status == Status.PAUSED:  # the landing flies the vehicle out of its pause
            self._paused_now = False
            self._set_status(state, Status.RUNNING)
        if s.in_air or s.armed:
            hangar, altitude, via = self._way_down(s)
            what = "diverted" if self._divert else "abort"
            self._event(
                f"{what}: landing at the nearest hangar",
                state.current,
                hangar=hangar.id,
                from_lat_lon=[s.latitude_deg, s.longitude_deg],
                **({"via": [list(v) for v in via]} if via else {}),
                **({"terrain": "no path clear of the terrain found: flying straight"} if via is None else {}),
                **({"why": self._divert} if self._divert else {}),
            )
            await vehicle.upload(to_raw(land_at(hangar, altitude, via or ())))
            await vehicle.restart_mission()
            s, _ = await vehicle.follow(
                (hangar.lat_deg, hangar.lon_deg),
                timeout_s=self.flight_timeout_s or 2 * self.plan.uav.endurance_s,
                arrival_tolerance_m=self.arrival_tolerance_m,
                on_sample=self._report(state.current),
            )
            self._event(f"{what}: landed", state.current, hangar=hangar.id, battery=s.battery_fraction)
            if self._divert:
                k = state.current or 0
                skipped = self._skipped(state, k)
                return self._fail(
                    state,
                    f"sortie {k + 1}: {self._divert}; landed at the nearest hangar '{hangar.id}'; "
                    f"{_towers(skipped)} not inspected: plan them again from there",
                )
        self._set_status(state, Status.ABORTED)
        self._event("dispatch aborted", state.current)
        return state
