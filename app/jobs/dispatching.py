"""Flying dispatches in the service: mission's `Dispatcher` on one asyncio loop in a background thread,
its state, events and the vehicle's latest telemetry in the database, resumed after a restart. A
database outage does not stop a flying dispatch: its store keeps what it cannot write
(`app.services.dispatch_store.DbDispatchStore`) and the runner writes it once the database is back.

Hangars are simulated (`mission.dispatch.SimulatedHangar`, a battery swap takes `swap_s`): the service
has no hangar integration yet. The vehicle's state (where it stands, what it does, its battery) follows
the dispatch's telemetry and events (`app.services.vehicle_state`). With a weather provider
(`app.weather`), every dispatch holds a sortie on the ground while the forecast at its departure hangar
is outside `weather_limits`; the forecasts are shared by all dispatches of the runner
(`app.weather.ForecastSource`)."""

from __future__ import annotations

import asyncio
import logging
import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import asdict
from typing import Any, TypeVar

from sqlalchemy import select, update
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from app.db import database_unavailable
from app.models import Dispatch, Plan, Vehicle
from app.models import Hangar as HangarRow
from app.models.base import utcnow
from app.models.status import DISPATCH_ACTIVE
from app.services import pads, vehicle_state
from app.services.dispatch_store import (
    RETRY_FIRST_S,
    RETRY_MAX_S,
    DbDispatchStore,
    backoff,
    set_status,
    stored_state,
)
from app.services.dispatches import flyable
from app.services.terrain import line_dem
from app.settings import Settings
from app.weather import ForecastSource, WeatherProvider
from mission.checks import Limits
from mission.dispatch import Dispatcher, Hangar, SimulatedHangar
from mission.flight import VehicleParams
from mission.store import DispatchEvent as MissionEvent
from mission.store import Status
from mission.vehicle import Snapshot
from mission.weather import WeatherLimits

log = logging.getLogger(__name__)
T = TypeVar("T")


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


class TelemetryRecorder:
    """Stores a flying dispatch's latest vehicle snapshot in `dispatches.telemetry`, and its battery,
    position and time on the vehicle (`vehicle_state.observe`): the first one, every change of landed
    state, arming or sortie, and otherwise one per `interval_s`, so the database sees about one small
    write a second however fast MAVSDK reports. Snapshots without a position are skipped; an unknown
    battery is stored as null. While the database is unavailable snapshots are skipped (it is only the
    latest position), trying again every `RETRY_MAX_S`."""

    def __init__(self, sessions: sessionmaker[Session], dispatch_id: int, vehicle_id: int, interval_s: float):
        self.sessions, self.dispatch_id, self.interval_s = sessions, dispatch_id, interval_s
        self.vehicle_id = vehicle_id
        self._last_at = -math.inf
        self._last_key: tuple[object, ...] | None = None
        self._retry_at: float | None = None  # while the database is unavailable: when to try again

    def __call__(self, sortie: int, s: Snapshot) -> None:
        if not (math.isfinite(s.latitude_deg) and math.isfinite(s.longitude_deg)):
            return
        now, key, at = time.monotonic(), (sortie, s.landed_state, s.armed), utcnow()
        if self._retry_at is not None and now < self._retry_at:
            return
        if key == self._last_key and now - self._last_at < self.interval_s:
            return
        self._last_at, self._last_key = now, key
        telemetry: dict[str, Any] = {
            "sortie": sortie,
            "time": at.isoformat(),
            "latitude_deg": s.latitude_deg,
            "longitude_deg": s.longitude_deg,
            "altitude_amsl_m": _finite(s.altitude_amsl_m),
            "battery_fraction": _finite(s.battery_fraction),
            "landed_state": s.landed_state,
            "armed": s.armed,
            "mission_current": s.mission_current,
            "mission_total": s.mission_total,
        }
        try:
            with self.sessions() as session:
                session.execute(
                    update(Dispatch).where(Dispatch.id == self.dispatch_id).values(telemetry=telemetry)
                )
                position = {
                    "lat_deg": s.latitude_deg,
                    "lon_deg": s.longitude_deg,
                    "alt_amsl_m": telemetry["altitude_amsl_m"],
                }
                vehicle_state.observe(session, self.vehicle_id, at, telemetry["battery_fraction"], position)
                session.commit()
        except SQLAlchemyError as exc:
            if not database_unavailable(exc):
                raise
            if self._retry_at is None:
                log.warning(
                    "dispatch %s: telemetry not stored, the database is unavailable", self.dispatch_id
                )
            self._retry_at, self._last_key = now + RETRY_MAX_S, None  # the next try writes
            return
        if self._retry_at is not None:
            log.info("dispatch %s: telemetry stored again", self.dispatch_id)
            self._retry_at = None


class ChargingHangar:
    """The hangars' side, telling `on_swap` (the vehicle charges there) before each battery swap, and
    giving pads by `clear` (`app.services.pads`: held in the database, shared by every dispatch)."""

    def __init__(self, hangar: Hangar, on_swap: Callable[[str], None], clear: Callable[[str], str | None]):
        self.hangar, self.on_swap, self.clear = hangar, on_swap, clear

    async def clear_to_land(self, hangar_id: str) -> str | None:
        return self.clear(hangar_id)

    async def swap_battery(self, hangar_id: str) -> None:
        self.on_swap(hangar_id)
        await self.hangar.swap_battery(hangar_id)


class InProcessDispatchRunner:
    def __init__(
        self,
        sessions: sessionmaker[Session],
        replica: str,
        swap_s: float = 0.0,
        connect_timeout_s: float = 15.0,
        telemetry_interval_s: float = 1.0,
        *,
        weather: WeatherProvider | None = None,
        weather_limits: WeatherLimits | None = None,
        weather_poll_s: float = 60.0,
        weather_timeout_s: float = 3600.0,
        weather_cache_s: float = 3600.0,
        link_timeout_s: float = 20.0,
        link_wait_s: float = 600.0,
        abort_poll_s: float = 1.0,
    ):
        """`weather` (None: no weather gate) is asked for a forecast per hangar at most every
        `weather_cache_s` seconds; a held sortie polls it every `weather_poll_s` and its dispatch fails
        after `weather_timeout_s` of holding. A vehicle not heard for `link_timeout_s` in flight makes
        its dispatch `link_lost` for up to `link_wait_s` (`mission.dispatch.Dispatcher`). An abort asked
        through the database reaches a dispatch flying here within `abort_poll_s`."""
        self.sessions, self.replica = sessions, replica
        self.swap_s, self.connect_timeout_s = swap_s, connect_timeout_s
        self.telemetry_interval_s = telemetry_interval_s
        self.weather = None if weather is None else ForecastSource(weather, cache_s=weather_cache_s)
        self.weather_limits = weather_limits or WeatherLimits()
        self.weather_poll_s, self.weather_timeout_s = weather_poll_s, weather_timeout_s
        self.link_timeout_s, self.link_wait_s = link_timeout_s, link_wait_s
        self.abort_poll_s = abort_poll_s
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="dispatch-loop", daemon=True)
        self._thread.start()
        self._flying: dict[int, Dispatcher] = {}
        self._tasks: dict[int, asyncio.Task[None]] = {}  # each dispatch's newest task (strong references)

    def _dispatcher(self, dispatch_id: int, store: DbDispatchStore) -> Dispatcher:
        with self.sessions() as session:
            dispatch = session.get(Dispatch, dispatch_id)
            assert dispatch is not None
            plan = session.get(Plan, dispatch.plan_id)
            vehicle = session.get(Vehicle, dispatch.vehicle_id)
            if plan is None or vehicle is None:
                raise ValueError("its plan or vehicle was deleted")
            mission = flyable(plan)
            url, vehicle_id = vehicle.connection_url, vehicle.id
            earlier = None if dispatch.continues_id is None else session.get(Dispatch, dispatch.continues_id)
            continues = None if earlier is None else stored_state(earlier)
            paused = dispatch.pause_requested_at is not None
            dem = line_dem(session, plan.line_id)  # every leg over the line's terrain, where it has one
        hangars = [(h.id, h.lat_deg, h.lon_deg) for h in mission.hangars]

        def track(kind: str, detail: dict[str, Any]) -> None:
            self._track(dispatch_id, vehicle_id, hangars, kind, detail)

        return Dispatcher(
            mission,
            url,
            store,
            ChargingHangar(
                SimulatedHangar(self.swap_s),
                lambda h: track("battery swap", {"hangar": h}),
                lambda h: self._clear_to_land(vehicle_id, h),
            ),
            limits=Limits(terrain=dem),
            connect_timeout_s=self.connect_timeout_s,
            on_event=lambda event: track(event.kind, event.detail),
            on_telemetry=TelemetryRecorder(self.sessions, dispatch_id, vehicle_id, self.telemetry_interval_s),
            on_params=lambda params: self._store_params(vehicle_id, params),
            weather=self.weather,
            weather_limits=self.weather_limits,
            weather_poll_s=self.weather_poll_s,
            weather_timeout_s=self.weather_timeout_s,
            link_timeout_s=self.link_timeout_s,
            link_wait_s=self.link_wait_s,
            continues=continues,
            paused=paused,
        )

    def _track(
        self,
        dispatch_id: int,
        vehicle_id: int,
        hangars: list[tuple[str, float, float]],
        kind: str,
        detail: dict[str, Any],
    ) -> None:
        """Keep the vehicle's state with the dispatch's event `kind` (`vehicle_state.after_event`); not
        while the database is unavailable (the next event writes it again)."""
        try:
            with self.sessions() as session:
                telemetry = None
                if kind == "dispatch failed":
                    telemetry = session.scalar(select(Dispatch.telemetry).where(Dispatch.id == dispatch_id))
                vehicle_state.after_event(session, vehicle_id, kind, detail, telemetry, hangars)
                session.commit()
        except SQLAlchemyError as exc:
            if not database_unavailable(exc):
                raise
            log.warning(
                "vehicle %s: its state after '%s' not stored, the database is unavailable", vehicle_id, kind
            )

    def _clear_to_land(self, vehicle_id: int, hangar: str) -> str | None:
        """A pad of `hangar` (by name) for the vehicle's next landing (`pads.clear_to_land`); held while
        the database is unavailable (nobody can tell the pads free)."""
        try:
            with self.sessions() as session:
                hangar_id = session.scalar(select(HangarRow.id).where(HangarRow.name == hangar))
                if hangar_id is None:
                    return f"hangar '{hangar}' is no longer known"
                reason = pads.clear_to_land(session, vehicle_id, hangar_id)
                session.commit()
                return reason
        except SQLAlchemyError as exc:
            if not database_unavailable(exc):
                raise
            return "the database is unavailable: the pads cannot be told free"

    def _store_params(self, vehicle_id: int, params: VehicleParams) -> None:
        """Keep the PX4 parameters the vehicle reported, so plans made for it are priced at them (not
        while the database is unavailable: the next dispatch reads them again)."""
        try:
            with self.sessions() as session:
                session.execute(
                    update(Vehicle)
                    .where(Vehicle.id == vehicle_id)
                    .values(flight_params={**asdict(params), "read_at": utcnow().isoformat()})
                )
                session.commit()
        except SQLAlchemyError as exc:
            if not database_unavailable(exc):
                raise
            log.warning("vehicle %s: its parameters not stored, the database is unavailable", vehicle_id)

    async def _retrying(self, dispatch_id: int, what: Callable[[], T]) -> T:
        """`what()`, tried again at the store's backoff while the database is unavailable."""
        waits = backoff()
        while True:
            try:
                return what()
            except Exception as exc:
                if not database_unavailable(exc):
                    raise
                wait = next(waits)
                if wait == RETRY_FIRST_S:
                    log.warning("dispatch %s: waiting for the database (%s)", dispatch_id, type(exc).__name__)
            await asyncio.sleep(wait)

    def _set_failed(self, dispatch_id: int, error: str) -> None:
        with self.sessions() as session:
            set_status(session, dispatch_id, Status.FAILED, error)
            session.commit()

    async def _fail(self, dispatch_id: int, store: DbDispatchStore, error: str) -> None:
        """End a dispatch its `Dispatcher` could not fly (its plan changed, an unexpected error): failed
        in its stored state too, so a resume starts from the steps it had. Through the dispatch's store,
        after what it left pending; a state the database cannot tell now is waited for."""
        state = await self._retrying(dispatch_id, store.load)
        if state is None:
            await self._retrying(dispatch_id, lambda: self._set_failed(dispatch_id, error))
        else:
            state.status, state.error = Status.FAILED, error
            store.save(state)
        k = None if state is None else state.current
        store.append_event(MissionEvent("dispatch failed", None if k is None else k + 1, {"error": error}))

    async def _fly(self, dispatch_id: int, store: DbDispatchStore, abort_only: bool) -> None:
        """Fly (or abort) the dispatch; one that fails for another reason than the database is failed.
        A start the database cannot serve (its plan, its stored state) is tried again at the backoff,
        unless a newer task of the dispatch (an abort) waits to take over."""
        waits = backoff()
        while self._tasks.get(dispatch_id) is asyncio.current_task():
            try:
                dispatcher = self._dispatcher(dispatch_id, store)
                abort_only = abort_only or self._abort_asked(dispatch_id)
                self._flying[dispatch_id] = dispatcher
                watch = asyncio.create_task(self._watch_abort(dispatch_id, dispatcher))
                try:
                    await (dispatcher.abort() if abort_only else dispatcher.run())
                finally:
                    watch.cancel()
                return
            except Exception as exc:
                self._flying.pop(dispatch_id, None)
                if not database_unavailable(exc):
                    log.exception("dispatch %s failed", dispatch_id)
                    await self._fail(dispatch_id, store, f"{type(exc).__name__}: {exc}")
                    return
                wait = next(waits)
                log.warning(
                    "dispatch %s: the database is unavailable to start it; again in %g s", dispatch_id, wait
                )
            await asyncio.sleep(wait)

    def _abort_asked(self, dispatch_id: int) -> bool:
        """Whether an abort of the dispatch was asked (of any replica: `abort_requested_at`)."""
        return self._asked(dispatch_id)[0]

    def _asked(self, dispatch_id: int) -> tuple[bool, bool]:
        """Whether an abort, and whether a pause, of the dispatch is asked (of any replica:
        `abort_requested_at`, `pause_requested_at`)."""
        with self.sessions() as session:
            row = session.execute(
                select(Dispatch.abort_requested_at, Dispatch.pause_requested_at).where(
                    Dispatch.id == dispatch_id
                )
            ).one_or_none()
        return (False, False) if row is None else (row[0] is not None, row[1] is not None)

    async def _watch_abort(self, dispatch_id: int, dispatcher: Dispatcher) -> None:
        """Tell the dispatcher to abort once an abort is asked through the database, by whichever
        replica, and to pause or continue as asked there: every `abort_poll_s` (an outage only delays
        it)."""
        while True:
            await asyncio.sleep(self.abort_poll_s)
            try:
                abort, pause = await asyncio.to_thread(self._asked, dispatch_id)
            except SQLAlchemyError as exc:
                if not database_unavailable(exc):
                    raise
                continue
            if abort:
                dispatcher.request_abort()
                return
            if pause:
                dispatcher.request_pause()
            else:
                dispatcher.request_continue()

    async def _resync(self, store: DbDispatchStore) -> None:
        """While the dispatch flies, write what an outage left pending once the database is back (at
        the store's backoff), though the dispatcher may not write again for a while (a long leg)."""
        while True:
            await asyncio.sleep(max(store.retry_in, RETRY_FIRST_S))
            if store.pending and store.retry_in == 0:
                store.flush()

    @staticmethod
    async def _written(store: DbDispatchStore) -> None:
        """Return once nothing is pending, trying the database at the store's backoff."""
        while not store.flush():
            await asyncio.sleep(max(store.retry_in, RETRY_FIRST_S))

    async def _run(self, dispatch_id: int, abort_only: bool) -> None:
        """Fly (or abort) one dispatch, then write what a database outage left pending; a task of the
        same dispatch still closing its vehicle link (a failed dispatch resumed at once) or writing is
        awaited first, so one dispatch never flies twice and its events stay in order. A shutdown
        cancels a pending write: the next start resumes from what was stored."""
        task = asyncio.current_task()
        assert task is not None
        previous = self._tasks.get(dispatch_id)
        self._tasks[dispatch_id] = task
        if previous is not None:
            await asyncio.gather(previous, return_exceptions=True)
        store = DbDispatchStore(self.sessions, dispatch_id)
        resync = asyncio.create_task(self._resync(store))
        try:
            await self._fly(dispatch_id, store, abort_only)
            resync.cancel()
            await self._written(store)
        finally:
            resync.cancel()
            await asyncio.gather(resync, return_exceptions=True)
            if store.pending:
                log.warning("dispatch %s: stopped before the database took its last steps", dispatch_id)
            self._flying.pop(dispatch_id, None)
            if self._tasks.get(dispatch_id) is task:
                del self._tasks[dispatch_id]

    def start(self, dispatch_id: int) -> None:
        self.fly(dispatch_id)

    def fly(self, dispatch_id: int) -> Future[None]:
        """Fly the dispatch (or abort it, if that was asked); the future ends when it does."""
        return asyncio.run_coroutine_threadsafe(self._run(dispatch_id, False), self._loop)

    def abort(self, dispatch_id: int) -> None:
        """The abort is asked in the database already (`abort_requested_at`): a dispatch flying here is
        told at once to land at the nearest hangar; one of this replica that no task flies is aborted
        directly; one of another replica is left to it (its runner sees the request), so that only the
        replica flying a dispatch ever writes its state."""
        dispatcher = self._flying.get(dispatch_id)
        if dispatcher is not None:
            self._loop.call_soon_threadsafe(dispatcher.request_abort)
            return
        with self.sessions() as session:
            owner = session.scalar(select(Dispatch.replica).where(Dispatch.id == dispatch_id))
        if owner == self.replica:
            asyncio.run_coroutine_threadsafe(self._run(dispatch_id, True), self._loop)

    def recover_on_start(self) -> list[int]:
        """Resume this replica's unfinished dispatches where their stored state says they stopped."""
        with self.sessions() as session:
            ids = list(
                session.scalars(
                    select(Dispatch.id).where(
                        Dispatch.replica == self.replica, Dispatch.status.in_(DISPATCH_ACTIVE)
                    )
                )
            )
        for dispatch_id in ids:
            self.start(dispatch_id)
        return ids

    def shutdown(self) -> None:
        """Stop following flights (their state stays stored, so the next start resumes them): the
        dispatch tasks are cancelled and awaited, so their vehicle links are closed, then the loop ends.
        Only the dispatch tasks are cancelled: a vehicle link's own MAVSDK calls must run to their end
        before it can close (`mission.vehicle.Vehicle.close`)."""

        async def cancel_all() -> None:
            tasks = list(self._tasks.values())
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)

        asyncio.run_coroutine_threadsafe(cancel_all(), self._loop).result(timeout=60)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10)


def flights(
    settings: Settings, sessions: sessionmaker[Session], weather: WeatherProvider | None
) -> InProcessDispatchRunner:
    """The dispatch runner the settings describe, in the service (job engine local) or in a dispatch
    worker; `weather` is the provider they name (`app.weather.make_provider`)."""
    limits = WeatherLimits(
        settings.weather_max_wind_mps, settings.weather_max_gust_mps, settings.weather_max_precipitation_mm_h
    )
    return InProcessDispatchRunner(
        sessions,
        settings.replica_name,
        settings.hangar_swap_s,
        settings.vehicle_connect_timeout_s,
        settings.telemetry_interval_s,
        weather=weather,
        weather_limits=limits,
        weather_poll_s=settings.weather_poll_s,
        weather_timeout_s=settings.weather_timeout_s,
        # a saved file is read again at every poll (an operator may have saved a newer one); the API is
        # asked at most once an hour per hangar
        weather_cache_s=0.0 if settings.weather_provider == "file" else 3600.0,
        link_timeout_s=settings.link_timeout_s,
        link_wait_s=settings.link_wait_s,
    )
