"""`towerpatrol worker`: the nightly scheduler and its planning jobs without HTTP, for a deployment whose
API replicas run with TOWERPATROL_SCHEDULER_ENABLED=false (docker/compose.yaml)."""

from __future__ import annotations

import logging
import signal
import threading
from types import FrameType

import typer

from app import db
from app.cli.db import migrated_engine
from app.jobs.local import LocalJobQueue
from app.jobs.scheduler import Scheduler
from app.settings import Settings
from planner.warmup import ensure_compiled


def worker() -> None:
    """Run the schedules (and the plans they make) until SIGINT or SIGTERM.

    The planner kernels are loaded first, so that no job pays for their compilation."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    settings = Settings()
    engine = migrated_engine(settings.database_url)
    typer.echo("worker: loading the planner kernels", err=True)
    typer.echo(f"worker: planner kernels ready ({ensure_compiled():.1f} s)", err=True)
    sessions = db.session_factory(engine)
    queue = LocalJobQueue(
        sessions,
        settings.database_url,
        settings.replica_name,
        settings.job_workers,
        progress_interval_s=settings.progress_interval_s,
    )
    stop = threading.Event()

    def on_signal(_signum: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    queue.recover_on_start()
    scheduler = Scheduler(sessions, queue, settings.replica_name, settings.scheduler_tick_s)
    scheduler.start()
    typer.echo(
        f"worker {settings.replica_name}: schedules checked every {settings.scheduler_tick_s:g} s", err=True
    )
    try:
        stop.wait()
    finally:
        scheduler.stop()
        queue.shutdown()
        engine.dispose()


def register(cli: typer.Typer) -> None:
    cli.command("worker")(worker)
