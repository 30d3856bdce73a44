"""`JobQueue` for one machine (`make run`, SQLite): every planning job runs in a planning process
(`app.jobs.plan_process`, a pool of `workers` processes), never in a thread of the API process, and a
sweep settles the plans a database outage or a dead process left behind."""

from __future__ import annotations

import logging
import multiprocessing
import os
import threading
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from functools import partial
from typing import Any

from sqlalchemy.orm import Session, sessionmaker

from app.db import database_unavailable
from app.jobs import plan_process, runs
from app.jobs.planning import (
    Outcome,
    OutcomeNotStored,
    SolveFn,
    fail_running,
    planner_solve,
    recover_plans,
    store_outcome,
)
from app.jobs.warmup import WarmUp
from app.models import SitingRun, TrainingRun
from app.models.status import PlanStatus
from app.settings import PLANNING_NICENESS

log = logging.getLogger(__name__)

SHUT_DOWN = "interrupted: the service shut down while this job was running"
DIED = (
    "interrupted: a planning process of this service ended while this job was running (killed, or out of "
    "memory). Post it again to re-run it."
)


def _pool(workers: int, database_url: str, niceness: int) -> ProcessPoolExecutor:
    # forkserver: a process is forked from a clean server that has imported the planner once, not from
    # the API process and its threads
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["app.jobs.plan_process"])
    return ProcessPoolExecutor(
        workers,
        mp_context=context,
        initializer=plan_process.start,
        initargs=(database_url, os.getpid(), niceness),
    )


class LocalJobQueue:
    """Jobs on `workers` planning processes. Once `recover_on_start` has run, a sweep every `sweep_s`
    seconds (None: never) stores the outcomes jobs could not store while the database was unavailable,
    fails this replica's running plans whose job is gone and submits its queued plans that have no job.
    A process that dies fails the plans running in the pool; the pool is made again."""

    def __init__(
        self,
        sessions: sessionmaker[Session],
        database_url: str,
        replica: str,
        workers: int = 1,
        solve: SolveFn = planner_solve,
        progress_interval_s: float = 0.5,
        sweep_s: float | None = 10.0,
        niceness: int = PLANNING_NICENESS,
    ):
        self.sessions, self.database_url, self.replica = sessions, database_url, replica
        self.workers, self.solve = workers, solve
        self.progress_interval_s, self.sweep_s = progress_interval_s, sweep_s
        self.niceness = niceness
        self._pool = _pool(workers, database_url, niceness)
        self._jobs: dict[int, Future[str]] = {}
        self._unstored: dict[int, Outcome] = {}
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._sweeper: threading.Thread | None = None

    def submit(self, plan_id: int) -> None:
        """Run the plan's job, unless one is already waiting or running for it."""
        with self._lock:
            if plan_id in self._jobs or self._closing.is_set():
                return
            job = self._in_pool(plan_process.plan, plan_id, self.solve, self.progress_interval_s)
            self._jobs[plan_id] = job
        job.add_done_callback(partial(self._ended, plan_id))

    def site(self, siting_id: int) -> None:
        """Run the siting run's job in a planning process; a process that dies fails the run."""
        self._run(plan_process.site, SitingRun, siting_id)

    def train(self, training_id: int) -> None:
        """Run the training run's job in a planning process; a process that dies fails the run."""
        self._run(plan_process.train, TrainingRun, training_id)

    def _run(self, job: Callable[[int], str], model: runs.RunModel, run_id: int) -> None:
        """Run a siting or training run's `job` in the pool; the run fails if its process dies."""
        with self._lock:
            if self._closing.is_set():
                return
            future = self._in_pool(job, run_id)
        future.add_done_callback(partial(self._run_ended, job, model, run_id))

    def _in_pool(self, job: Callable[..., str], *args: Any) -> Future[str]:
        """Submit `job(*args)` to the pool (the caller holds the lock), made again if a process died."""
        try:
            return self._pool.submit(job, *args)
        except BrokenProcessPool:
            self._pool = _pool(self.workers, self.database_url, self.niceness)
            return self._pool.submit(job, *args)

    def _run_ended(
        self, job: Callable[[int], str], model: runs.RunModel, run_id: int, future: Future[str]
    ) -> None:
        if future.cancelled():
            return
        try:
            future.result()
        except BrokenProcessPool:
            with self.sessions() as session:
                runs.fail_running(session, model, run_id, SHUT_DOWN if self._closing.is_set() else DIED)
                session.commit()
        except Exception:
            log.exception("the %s job of run %s failed", job.__name__, run_id)

    def _ended(self, plan_id: int, job: Future[str]) -> None:
        try:
            if job.cancelled():
                return
            status = job.result()
            if status == PlanStatus.QUEUED:
                log.warning("plan %s left queued, the database is unavailable; the sweep runs it", plan_id)
        except OutcomeNotStored as lost:
            log.warning("%s; it is stored when the database is back", lost)
            with self._lock:
                self._unstored[plan_id] = lost.write
        except BrokenProcessPool:
            self._fail(plan_id, SHUT_DOWN if self._closing.is_set() else DIED)
        except Exception:
            log.exception("the job of plan %s failed", plan_id)
        finally:
            with self._lock:
                self._jobs.pop(plan_id, None)

    def _fail(self, plan_id: int, reason: str) -> None:
        write = partial(fail_running, plan_id=plan_id, reason=reason)
        try:
            store_outcome(self.sessions, plan_id, write)
        except OutcomeNotStored:
            with self._lock:
                self._unstored[plan_id] = write

    def _alive(self) -> set[int]:
        """Plans with a job waiting or running, or an outcome still to store."""
        with self._lock:
            return set(self._jobs) | set(self._unstored)

    def cancel(self, plan_id: int) -> None:
        """Nothing to do here: the job reads the plan's `cancel_requested` at its next progress report."""

    def warmed(self, warm_up: WarmUp) -> float:
        """Load the planner kernels in a planning process; returns the seconds it took."""
        return self._pool.submit(plan_process.warm, warm_up).result()

    def recover_on_start(self) -> list[int]:
        with self.sessions() as session:
            queued = recover_plans(session, self.replica)
            sitings = runs.recover(session, SitingRun, self.replica)
            trainings = runs.recover(session, TrainingRun, self.replica)
            session.commit()
        for plan_id in queued:
            self.submit(plan_id)
        for siting_id in sitings:
            self.site(siting_id)
        for training_id in trainings:
            self.train(training_id)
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
            queued = recover_plans(session, self.replica, self._alive, at_restart=False)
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
        """Stop the sweep, end the planning processes and fail the plans they were running, saying so."""
        self._closing.set()
        if self._sweeper is not None:
            self._sweeper.join()
        processes = list((getattr(self._pool, "_processes", None) or {}).values())
        for process in processes:
            process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
