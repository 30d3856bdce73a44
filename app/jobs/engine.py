"""The job engine on PostgreSQL: Procrastinate's tasks and queues for the workers (`towerpatrol worker`),
and the `JobQueue` the API and the scheduler use to defer to them.

Queues: `planning` (the plan, siting and training jobs, CPU-bound: a worker process runs one job at a time,
so several planning workers, on any machines, plan several plans at once) and `schedule` (the tick). The
tick is a periodic task (`tick_cron`, every minute by default; Procrastinate defers each tick once
whichever workers run). Each tick
- retries the jobs of workers whose heartbeat stopped (`stalled_after_s`): a plan (or a siting or training
  run) is queued again and re-run by any planning worker, or failed saying why once it has been tried
  `plan_attempts` times; a dispatch is resumed by another dispatch worker from its stored state (no
  finished sortie flies again);
- defers a job for each plan still queued without one (a service that stopped between storing a plan
  and deferring it);
- plans the schedules' due slots (`app.jobs.scheduler.run_due`; the claim in `schedule_runs` runs each
  slot once).

A cancel reaches a running plan through its row (`cancel_requested`), and an abort a flight through its
row (`abort_requested_at`), whichever worker runs it. A dispatch worker stopped by a signal hands its
flights on: their jobs are retried at once (the vehicles fly on meanwhile, as on a lost link)."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
import time
from asyncio import CancelledError
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from procrastinate import App, PsycopgConnector, RetryStrategy, SyncPsycopgConnector
from procrastinate.exceptions import AlreadyEnqueued
from procrastinate.jobs import Job, Status
from sqlalchemy import select, update
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

from app.jobs.dispatching import InProcessDispatchRunner
from app.jobs.planning import (
    OutcomeNotStored,
    SolveFn,
    planner_solve,
    run_plan,
    store_outcome,
)
from app.jobs.scheduler import run_due
from app.jobs.siting import run_siting
from app.jobs.training import run_training
from app.models import Dispatch, Plan, SitingRun, TrainingRun
from app.models.base import utcnow
from app.models.status import DISPATCH_ACTIVE, PlanStatus, RunStatus
from app.services.dispatch_store import backoff

log = logging.getLogger(__name__)

PLANNING, SCHEDULE, DISPATCH = "planning", "schedule", "dispatch"
QUEUES = (PLANNING, SCHEDULE, DISPATCH)
# a dispatch worker stopped by a signal cancels its flights (the engine's shutdown): their jobs are
# retried at once, by another worker; nothing else retries a flight
HAND_ON = RetryStrategy(max_attempts=1000, retry_exceptions={CancelledError})  # type: ignore[arg-type]
# a plan queued this long without a job gets one (the service that stored it is given time to defer)
UNDEFERRED_AFTER_S = 30.0


def conninfo(database_url: str) -> str:
    """The libpq URL of a SQLAlchemy PostgreSQL URL (`postgresql+psycopg://...`)."""
    return make_url(database_url).set(drivername="postgresql").render_as_string(hide_password=False)


def _deferrer(database_url: str) -> App:
    """An open app that only defers jobs, from synchronous code (the API's routes, a worker's threads)."""
    app = App(connector=SyncPsycopgConnector(conninfo=conninfo(database_url), max_size=4))
    app.open()
    return app


class EngineJobQueue:
    """`JobQueue` that defers plan jobs to the planning workers; a plan has at most one job waiting
    (`queueing_lock` plan:<id>)."""

    def __init__(self, database_url: str):
        self.app = _deferrer(database_url)

    def submit(self, plan_id: int) -> None:
        task = self.app.configure_task("plan", queue=PLANNING, queueing_lock=f"plan:{plan_id}")
        with contextlib.suppress(AlreadyEnqueued):  # its job waits already
            task.defer(plan_id=plan_id)

    def site(self, siting_id: int) -> None:
        task = self.app.configure_task("site", queue=PLANNING, queueing_lock=f"site:{siting_id}")
        with contextlib.suppress(AlreadyEnqueued):  # its job waits already
            task.defer(siting_id=siting_id)

    def train(self, training_id: int) -> None:
        task = self.app.configure_task("train", queue=PLANNING, queueing_lock=f"train:{training_id}")
        with contextlib.suppress(AlreadyEnqueued):  # its job waits already
            task.defer(training_id=training_id)

    def cancel(self, plan_id: int) -> None:
        """Nothing to do here: the job reads the plan's `cancel_requested` at its next progress report."""

    def recover_on_start(self) -> list[int]:
        """Nothing belongs to this process: the tick settles what stopped workers left."""
        return []

    def shutdown(self) -> None:
        self.app.close()


class EngineDispatchRunner:
    """`DispatchRunner` that defers a fly job per dispatch to the dispatch workers."""

    def __init__(self, database_url: str, sessions: sessionmaker[Session]):
        self.sessions = sessions
        self.app = _deferrer(database_url)

    def start(self, dispatch_id: int) -> None:
        with self.sessions() as session:
            vehicle_id = session.scalar(select(Dispatch.vehicle_id).where(Dispatch.id == dispatch_id))
        task = self.app.configure_task(
            "fly", queue=DISPATCH, lock=f"vehicle:{vehicle_id}", queueing_lock=f"dispatch:{dispatch_id}"
        )
        with contextlib.suppress(AlreadyEnqueued):  # its job waits already
            task.defer(dispatch_id=dispatch_id)

    def abort(self, dispatch_id: int) -> None:
        """The abort is asked in the database already: the worker flying the dispatch sees it; a
        dispatch no worker flies now (its job waiting) is aborted by its job, deferred here if need be."""
        self.start(dispatch_id)

    def recover_on_start(self) -> list[int]:
        """Nothing belongs to this process: the tick retries the flights of stopped workers."""
        return []

    def shutdown(self) -> None:
        self.app.close()


@dataclass(frozen=True)
class Work:
    """What a worker's tasks run with."""

    sessions: sessionmaker[Session]
    queue: EngineJobQueue
    worker: str
    flights: InProcessDispatchRunner | None = None  # a worker on the dispatch queue flies with it
    solve: SolveFn = planner_solve
    progress_interval_s: float = 0.5
    stalled_after_s: float = 30.0
    plan_attempts: int = 2


def worker_app(database_url: str, work: Work, tick_cron: str = "* * * * *") -> App:
    """The engine's app for a worker, with its tasks."""
    app = App(connector=PsycopgConnector(conninfo=conninfo(database_url)))

    @app.task(name="plan", queue=PLANNING)
    def plan(plan_id: int) -> str:
        """Plan one plan; an outcome the database is unavailable to store is stored once it is back."""
        try:
            return run_plan(work.sessions, plan_id, threading.Event(), work.solve, work.progress_interval_s)
        except OutcomeNotStored as lost:
            return _store_when_back(work.sessions, lost)

    @app.task(name="site", queue=PLANNING)
    def site(siting_id: int) -> str:
        """Plan the layouts of one siting run."""
        return run_siting(work.sessions, siting_id)

    @app.task(name="train", queue=PLANNING)
    def train(training_id: int) -> str:
        """Fit the risk model of one training run."""
        return run_training(work.sessions, training_id)

    @app.task(name="fly", queue=DISPATCH, retry=HAND_ON)
    async def fly(dispatch_id: int) -> str:
        """Fly (or abort, or resume) one dispatch to its end; returns its status."""
        assert work.flights is not None, "a worker on the dispatch queue flies with `Work.flights`"
        if await asyncio.to_thread(_status, work.sessions, dispatch_id) in DISPATCH_ACTIVE:
            await asyncio.wrap_future(work.flights.fly(dispatch_id))
        return await asyncio.to_thread(_status, work.sessions, dispatch_id)

    @app.periodic(cron=tick_cron, periodic_id="tick")
    @app.task(name="tick", queue=SCHEDULE)
    async def tick(timestamp: int) -> list[int]:
        """Retry stalled jobs, defer the jobs of plans without one, run the due schedule slots; returns
        the ids of the schedule runs made."""
        await _retry_stalled(app, work)
        await asyncio.to_thread(_defer_undeferred, work)
        now = datetime.fromtimestamp(timestamp, UTC)
        return await asyncio.to_thread(run_due, work.sessions, work.queue, now, work.worker)

    return app


def _status(sessions: sessionmaker[Session], dispatch_id: int) -> str:
    with sessions() as session:
        return session.scalar(select(Dispatch.status).where(Dispatch.id == dispatch_id)) or "deleted"


def _store_when_back(sessions: sessionmaker[Session], lost: OutcomeNotStored) -> str:
    log.warning("%s; trying again until it is back", lost)
    for wait in backoff():
        time.sleep(wait)
        try:
            return store_outcome(sessions, lost.plan_id, lost.write)
        except OutcomeNotStored:
            continue
    raise AssertionError("backoff() never ends")


async def _retry_stalled(app: App, work: Work) -> None:
    stalled = await app.job_manager.get_stalled_jobs(seconds_since_heartbeat=work.stalled_after_s)
    for job in stalled:
        if job.task_name in RUNS:
            again = job.attempts + 1 < work.plan_attempts
            await asyncio.to_thread(_settle_stalled, work, job, again)
            if not again:
                await app.job_manager.finish_job(job, Status.FAILED, delete_job=False)
                continue
        log.warning("job %s (%s): its worker stopped; retried", job.id, job.task_name)
        await app.job_manager.retry_job(job)


# the rows of the jobs that plan: a stalled one is queued again, or failed
RunModel = type[Plan] | type[SitingRun] | type[TrainingRun]
RunStatuses = type[PlanStatus] | type[RunStatus] | type[RunStatus]
RUNS: dict[str, tuple[RunModel, str, RunStatuses]] = {
    "plan": (Plan, "plan_id", PlanStatus),
    "site": (SitingRun, "siting_id", RunStatus),
    "train": (TrainingRun, "training_id", RunStatus),
}


def _settle_stalled(work: Work, job: Job, again: bool) -> None:
    model, key, statuses = RUNS[job.task_name]
    row_id = int(job.task_kwargs[key])  # type: ignore[arg-type]
    now = utcnow().isoformat(timespec="seconds")
    stopped = f"the worker planning it stopped (no heartbeat for {work.stalled_after_s:g} s)"
    if again:
        values: dict[str, object] = {"status": statuses.QUEUED, "started_at": None}
        values["status_reason"] = f"queued again at {now}: {stopped}"
    else:
        values = {"status": statuses.FAILED, "finished_at": utcnow()}
        values["status_reason"] = f"interrupted: {stopped}, {job.attempts + 1} times. Post it again."
    with work.sessions() as session:
        session.execute(
            update(model).where(model.id == row_id, model.status == statuses.RUNNING).values(**values)
        )
        session.commit()


def _defer_undeferred(work: Work) -> None:
    """Defer a job for each plan queued for a while: one whose job waits already is not deferred twice
    (`queueing_lock`), and a job of a plan that is no longer queued ends at once."""
    before = utcnow() - timedelta(seconds=UNDEFERRED_AFTER_S)
    with work.sessions() as session:
        queued = session.scalars(
            select(Plan.id)
            .where(Plan.status == PlanStatus.QUEUED, Plan.created_at < before)
            .order_by(Plan.id)
        ).all()
    for plan_id in queued:
        work.queue.submit(plan_id)
