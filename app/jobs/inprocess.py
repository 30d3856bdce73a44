"""`JobQueue` that runs planning jobs on a thread pool in the service process, off the event loop, and
sweeps up the plans of jobs a database outage cut short."""

from __future__ import annotations

import logging
import threading
from concurrent.futures import ThreadPoolExecutor

from sqlalchemy.orm import Session, sessionmaker

from app.db import database_unavailable
from app.jobs.planning import (
    Outcome,
    OutcomeNotStored,
    SolveFn,
    planner_solve,
    recover_plans,
    run_plan,
    store_outcome,
)

log = logging.getLogger(__name__)


class StopSignal(threading.Event):
    """Set to stop a job; `reason` set means the service stopped it (the plan fails with that reason)."""

    reason: str | None = None


class InProcessJobQueue:
    """Jobs on `workers` threads. Once `recover_on_start` has run, a sweep every `sweep_s` seconds (None:
    never) stores the outcomes jobs could not store while the database was unavailable, fails this
    replica's running plans whose job is gone and submits its queued plans that have no job."""

    def __init__(
        self,
        sessions: sessionmaker[Session],
        runner: str,
        workers: int = 1,
        solve: SolveFn = planner_solve,
        progress_interval_s: float = 0.5,
        sweep_s: float | None = 10.0,
    ):
        self.sessions = sessions
        self.runner = runner
        self.solve = solve
        self.progress_interval_s = progress_interval_s
        self.sweep_s = sweep_s
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="plan-job")
        self._stops: dict[int, StopSignal] = {}
        self._unstored: dict[int, Outcome] = {}
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._sweeper: threading.Thread | None = None

    def submit(self, plan_id: int) -> None:
        """Run the plan's job, unless one is already waiting or running for it."""
        stop = StopSignal()
        with self._lock:
            if plan_id in self._stops:
                return
            self._stops[plan_id] = stop
        self._pool.submit(self._run, plan_id, stop)

    def _run(self, plan_id: int, stop: StopSignal) -> None:
        try:
            run_plan(self.sessions, plan_id, stop, self.solve, self.progress_interval_s)
        except OutcomeNotStored as lost:
            log.warning("%s; it is stored when the database is back", lost)
            with self._lock:
                self._unstored[plan_id] = lost.write
        except Exception:
            log.exception("the job of plan %s failed", plan_id)
        finally:
            with self._lock:
                self._stops.pop(plan_id, None)

    def _alive(self) -> set[int]:
        """Plans with a job waiting or running, or an outcome still to store."""
        with self._lock:
            return set(self._stops) | set(self._unstored)

    def cancel(self, plan_id: int) -> None:
        with self._lock:
            stop = self._stops.get(plan_id)
        if stop is not None:
            stop.set()

    def recover_on_start(self) -> list[int]:
        with self.sessions() as session:
            queued = recover_plans(session, self.runner)
            session.commit()
        for plan_id in queued:
            self.submit(plan_id)
        if self.sweep_s is not None and self._sweeper is None:
            self._sweeper = threading.Thread(
                target=self._sweep_every, args=(self.sweep_s,), name="plan-sweep", daemon=True
            )
            self._sweeper.start()
        return queued

    def sweep(self) -> list[int]:
        """Store the outcomes the database was unavailable for, then settle this replica's plans that have
        no job (`recover_plans`) and submit its queued ones; returns the ids submitted."""
        with self._lock:
            unstored = list(self._unstored.items())
        for plan_id, write in unstored:
            status = store_outcome(self.sessions, plan_id, write)
            log.info("plan %s: outcome stored now that the database is back (%s)", plan_id, status)
            with self._lock:
                self._unstored.pop(plan_id, None)
        with self.sessions() as session:
            queued = recover_plans(session, self.runner, self._alive, at_restart=False)
            session.commit()
        for plan_id in queued:
            self.submit(plan_id)
        return queued

    def _sweep_every(self, interval_s: float) -> None:
        while not self._closing.wait(interval_s):
            try:
                self.sweep()
            except Exception as exc:
                if isinstance(exc, OutcomeNotStored) or database_unavailable(exc):
                    log.warning("plan sweep: the database is still unavailable")
                else:
                    log.exception("the plan sweep failed")

    def shutdown(self) -> None:
        self._closing.set()
        if self._sweeper is not None:
            self._sweeper.join()
        with self._lock:
            stops = list(self._stops.values())
        for stop in stops:
            stop.reason = "interrupted: the service shut down while this job was running"
            stop.set()
        self._pool.shutdown(wait=True, cancel_futures=True)
