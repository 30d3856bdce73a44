"""/health (liveness: the schema revision, whether the planner kernels are loaded and whether the
database answers) and /health/ready (readiness: 503 until the kernels are loaded and while the database
is unavailable), both without a key."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Request
from pydantic import BaseModel
from sqlalchemy.exc import SQLAlchemyError

from app.api.deps import SessionDep
from app.api.problems import NOT_READY
from app.db import database_unavailable, session_revision
from app.errors import DatabaseUnavailable, Unavailable
from app.jobs.warmup import KernelLoader

router = APIRouter(tags=["health"])


class Health(BaseModel):
    status: str
    schema_revision: str | None
    kernels_ready: bool
    database: Literal["up", "down"]


def _kernels(request: Request) -> KernelLoader:
    kernels: KernelLoader = request.app.state.kernels
    return kernels


@router.get("/health", response_model=Health)
def health(request: Request, session: SessionDep) -> Health:
    """Liveness: 200 while the service runs, the kernels loaded or not, the database up or down (then
    without a schema revision)."""
    kernels_ready = _kernels(request).ready
    try:
        revision = session_revision(session)
    except SQLAlchemyError as exc:
        if not database_unavailable(exc):
            raise
        return Health(status="ok", schema_revision=None, kernels_ready=kernels_ready, database="down")
    return Health(status="ok", schema_revision=revision, kernels_ready=kernels_ready, database="up")


@router.get("/health/ready", response_model=Health, responses=NOT_READY)
def ready(request: Request, session: SessionDep) -> Health:
    """Readiness: 200 once the planner kernels are loaded (a plan's time limit is then all search) and
    while the database answers, so that a load balancer sends no requests that could only fail."""
    kernels = _kernels(request)
    if not kernels.ready:
        raise Unavailable(kernels.not_ready_reason())
    live = health(request, session)
    if live.database == "down":
        raise DatabaseUnavailable()
    return live
