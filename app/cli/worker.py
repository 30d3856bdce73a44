"""`towerpatrol worker`: the jobs without HTTP.

With TOWERPATROL_JOB_ENGINE=procrastinate (PostgreSQL) it is one of the engine's workers
(`app.jobs.engine`) on the queues `--queues` names, one job at a time: run as many as there should be
plans at once, on any machines. On SQLite (job engine local) it runs the nightly scheduler and its
planning processes, for a service started with TOWERPATROL_SCHEDULER_ENABLED=false."""

from __future__ import annotations

import asyncio
import logging
import os
import signal
import threading
from types import FrameType
from typing import Annotated, Any

import typer
from sqlalchemy.orm import Session, sessionmaker

from app import db
from app.cli.db import migrated_engine
from app.cli.exits import fail
from app.jobs.dispatching import flights
from app.jobs.engine import DISPATCH, PLANNING, QUEUES, SCHEDULE, EngineJobQueue, Work, worker_app
from app.jobs.local import LocalJobQueue
from app.jobs.scheduler import Scheduler
from app.settings import Settings
from app.weather import make_provider
from planner.warmup import ensure_compiled


def worker(
    queues: Annotated[
        str,
        typer.Option(
            help=f"the engine's queues this worker takes jobs from, comma-separated: {', '.join(QUEUES)}"
        ),
    ] = f"{PLANNING},{SCHEDULE}",
) -> None:
    """Run jobs until SIGINT or SIGTERM. The planner kernels are loaded first, so that no job pays for
    their compilation. A stopped engine worker lets its running job end first."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    settings = Settings()
    names = [q.strip() for q in queues.split(",") if q.strip()]
    unknown = sorted(set(names) - set(QUEUES)) or ([] if names else ["(none)"])
    if unknown:
        raise fail(f"unknown queue {', '.join(unknown)}; the queues are {', '.join(QUEUES)}")
    if PLANNING in names and DISPATCH in names:
        raise fail(
            "run the dispatch queue in a worker of its own: a planning worker runs one job at a time, and a "
            "flight takes hours"
        )
    engine = migrated_engine(settings.database_url)
    if PLANNING in names or settings.job_engine == "local":
        typer.echo("worker: loading the planner kernels", err=True)
        typer.echo(f"worker: planner kernels ready ({ensure_compiled():.1f} s)", err=True)
    sessions = db.session_factory(engine)
    try:
        if settings.job_engine == "procrastinate":
            asyncio.run(_engine_worker(settings, sessions, names))
        else:
            _local_worker(settings, sessions)
    finally:
        engine.dispose()


async def _engine_worker(settings: Settings, sessions: sessionmaker[Session], queues: list[str]) -> None:
    name = f"{settings.replica_name}/{os.getpid()}"
    queue = EngineJobQueue(settings.database_url)
    weather = make_provider(settings.weather_provider, settings.weather_file, settings.weather_url)
    work = Work(
        sessions,
        queue,
        name,
        flights=flights(settings, sessions, weather) if DISPATCH in queues else None,
        progress_interval_s=settings.progress_interval_s,
        stalled_after_s=settings.stalled_after_s,
        plan_attempts=settings.plan_attempts,
    )
    app = worker_app(settings.database_url, work, settings.tick_cron)
    concurrency = settings.dispatch_flights if work.flights is not None else 1
    typer.echo(f"worker {name}: queues {', '.join(queues)}, {concurrency} job(s) at a time", err=True)
    try:
        async with app.open_async():
            # a planning job is let end; flights are handed on to another worker (`HAND_ON`)
            grace: dict[str, Any] = {} if work.flights is None else {"shutdown_graceful_timeout": 2.0}
            await app.run_worker_async(
                queues=queues,
                concurrency=concurrency,
                name=name,
                update_heartbeat_interval=settings.heartbeat_s,
                stalled_worker_timeout=settings.stalled_after_s,
                **grace,
            )
    finally:
        queue.shutdown()
        if work.flights is not None:
            work.flights.shutdown()


def _local_worker(settings: Settings, sessions: sessionmaker[Session]) -> None:
    queue = LocalJobQueue(
        sessions,
        settings.database_url,
        settings.replica_name,
        settings.job_workers,
        progress_interval_s=settings.progress_interval_s,
        niceness=settings.planning_niceness,
    )
    stop = threading.Event()

    def on_signal(_signum: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    queue.recover_on_start()
    scheduler = Scheduler(
        sessions, queue, settings.replica_name, settings.scheduler_tick_s, swap_s=settings.hangar_swap_s
    )
    scheduler.start()
    typer.echo(
        f"worker {settings.replica_name}: schedules checked every {settings.scheduler_tick_s:g} s", err=True
    )
    try:
        stop.wait()
    finally:
        scheduler.stop()
        queue.shutdown()


def register(cli: typer.Typer) -> None:
    cli.command("worker")(worker)
