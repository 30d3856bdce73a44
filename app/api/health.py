"""/health (liveness, the schema revision and whether the planner kernels are loaded) and /health/ready
(readiness: 503 until the kernels are loaded), both without a key."""

from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel

from app.api.deps import SessionDep
from app.api.problems import NOT_READY
from app.db import session_revision
from app.errors import Unavailable
from app.jobs.warmup import KernelLoader

router = APIRouter(tags=["health"])


class Health(BaseModel):
    status: str
    schema_revision: str | None
    kernels_ready: bool


def _kernels(request: Request) -> KernelLoader:
    kernels: KernelLoader = request.app.state.kernels
    return kernels


@router.get("/health", response_model=Health)
def health(request: Request, session: SessionDep) -> Health:
    """Liveness: 200 while the service runs, the kernels loaded or not."""
    revision = session_revision(session)
    return Health(status="ok", schema_revision=revision, kernels_ready=_kernels(request).ready)


@router.get("/health/ready", response_model=Health, responses=NOT_READY)
def ready(request: Request, session: SessionDep) -> Health:
    """Readiness: 200 once the planner kernels are loaded (a plan's time limit is then all search)."""
    kernels = _kernels(request)
    if not kernels.ready:
        raise Unavailable(kernels.not_ready_reason())
    return health(request, session)
