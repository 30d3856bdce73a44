"""Typed dependencies the routes take: a database session, the job queue, pages, and role checks."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Path, Query, Request, Security
from fastapi.security import APIKeyHeader
from sqlalchemy.orm import Session

from app.jobs.queue import JobQueue
from app.models import ApiKey
from app.schemas.common import storable
from app.services import access
from app.settings import Settings

MAX_ID = 2**31 - 1


def get_session(request: Request) -> Iterator[Session]:
    with request.app.state.sessions() as session:
        yield session


def get_queue(request: Request) -> JobQueue:
    queue: JobQueue = request.app.state.queue
    return queue


def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


SessionDep = Annotated[Session, Depends(get_session)]
QueueDep = Annotated[JobQueue, Depends(get_queue)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
IdPath = Annotated[int, Path(ge=1, le=MAX_ID)]
IdFilter = Annotated[int | None, Query(ge=1, le=MAX_ID)]


def _text_filter(value: str | None = Query(None, alias="name", max_length=200)) -> str | None:
    return storable(value) if value is not None else None


NameFilter = Annotated[str | None, Depends(_text_filter)]


@dataclass
class PageParams:
    offset: Annotated[int, Query(ge=0, le=MAX_ID)] = 0
    limit: Annotated[int, Query(ge=1, le=1000)] = 100


PageDep = Annotated[PageParams, Depends()]

api_key_header = APIKeyHeader(
    name="X-API-Key", auto_error=False, description="an API key (towerpatrol apikey)"
)


def _role(role: str) -> Callable[..., ApiKey]:
    def check(request: Request, session: SessionDep, secret: str | None = Security(api_key_header)) -> ApiKey:
        key = access.authenticate(session, secret)
        request.state.actor = (key.id, key.name)
        access.require_role(key, role)
        return key

    return check


Viewer = Annotated[ApiKey, Depends(_role("viewer"))]
Planner = Annotated[ApiKey, Depends(_role("planner"))]
Dispatcher = Annotated[ApiKey, Depends(_role("dispatcher"))]
Admin = Annotated[ApiKey, Depends(_role("admin"))]
