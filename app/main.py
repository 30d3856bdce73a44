"""The FastAPI application: routes, error mapping, middleware, the planner warm-up, the job queue and the
scheduler."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from functools import partial

from fastapi import FastAPI

from app.api import router
from app.api.middleware import AuditLog, BodyLimit
from app.api.problems import install
from app.db import check_schema, make_engine, session_factory
from app.jobs.dispatching import flights
from app.jobs.engine import EngineDispatchRunner, EngineJobQueue
from app.jobs.local import LocalJobQueue
from app.jobs.planning import SolveFn, planner_solve
from app.jobs.queue import JobQueue
from app.jobs.scheduler import Clock, Scheduler, system_clock
from app.jobs.warmup import KernelLoader, WarmUp
from app.services.dispatches import DispatchRunner
from app.settings import Settings
from app.weather import make_provider
from planner.warmup import ensure_compiled

DESCRIPTION = """Inspection planning for power-line towers from UAV hangars.

Send an API key in the `X-API-Key` header (`towerpatrol apikey create --role ROLE`). Roles, each allowed
what the ones before it are: **viewer** reads; **planner** plans, schedules, trains risk models and scores
towers, and compares hangar layouts; **dispatcher** also changes lines, towers, hangars (applying a siting
layout too), the risk records and the fleet, uploads files and dispatches flights; **admin** manages keys.
Errors are `application/problem+json`. Map data © OpenStreetMap contributors where a line says so."""


def create_app(
    settings: Settings | None = None,
    *,
    solve: SolveFn = planner_solve,
    clock: Clock = system_clock,
    warm_up: WarmUp | None = ensure_compiled,
) -> FastAPI:
    """Build the service. Each start (lifespan) checks the schema, makes the job queue (its planning
    processes load the planner kernels by `warm_up`, waited for in the background; None when `solve`
    needs none), the dispatch runner and the scheduler, and recovers what a previous run left; each stop
    ends them. The weather provider the settings name is made at once, so a missing weather file stops
    the service here."""
    settings = settings or Settings()
    engine = make_engine(settings.database_url)
    sessions = session_factory(engine)
    kernels = KernelLoader()
    weather = make_provider(settings.weather_provider, settings.weather_file, settings.weather_url)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        check_schema(engine)
        jobs: JobQueue
        if settings.job_engine == "procrastinate":
            jobs = EngineJobQueue(settings.database_url)
            kernels.start(None)  # the workers plan, not the service
        else:
            local = LocalJobQueue(
                sessions,
                settings.database_url,
                settings.replica_name,
                settings.job_workers,
                solve,
                settings.progress_interval_s,
                settings.job_sweep_s,
                settings.planning_niceness,
            )
            kernels.start(None if warm_up is None else partial(local.warmed, warm_up))
            jobs = local
        runner: DispatchRunner = (
            EngineDispatchRunner(settings.database_url, sessions)
            if settings.job_engine == "procrastinate"
            else flights(settings, sessions, weather)
        )
        app.state.queue, app.state.dispatch_runner = jobs, runner
        jobs.recover_on_start()
        runner.recover_on_start()
        scheduler = Scheduler(
            sessions, jobs, settings.replica_name, settings.scheduler_tick_s, clock, settings.hangar_swap_s
        )
        if settings.scheduler_enabled and settings.job_engine == "local":  # else the engine's tick
            scheduler.start()
        try:
            yield
        finally:
            scheduler.stop()
            jobs.shutdown()
            runner.shutdown()
            engine.dispose()

    app = FastAPI(
        title="towerpatrol",
        version="0.1.0",
        description=DESCRIPTION,
        lifespan=lifespan,
        # app.api.api_docs serves /docs from the package; ReDoc is CDN-only
        docs_url=None,
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.engine = engine
    app.state.sessions = sessions
    app.state.kernels = kernels
    install(app)
    app.include_router(router)
    app.add_middleware(AuditLog, sessions=sessions)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    return app
