"""/health: liveness and the schema revision, without a key."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel

from app.api.deps import SessionDep
from app.db import session_revision

router = APIRouter(tags=["health"])


class Health(BaseModel):
    status: str
    schema_revision: str | None


@router.get("/health", response_model=Health)
def health(session: SessionDep) -> Health:
    return Health(status="ok", schema_revision=session_revision(session))
