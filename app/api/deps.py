"""Typed dependencies the routes take: a database session, the job queue, pages, and role checks with
rate limits."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Query, Request, Security
from fastapi.security import APIKeyHeader
from limits import RateLimitItemPerMinute
from limits.storage import MemoryStorage
from limits.strategies import MovingWindowRateLimiter
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.errors import Conflict
from app.jobs.queue import JobQueue
from app.models import ApiKey
from app.services import access
from app.settings import Settings

MAX_ID = 2**31 - 1


def get_session(request: Request) -> Iterator[Session]:
    """The request's transaction: the services flush, and it is committed once the route has returned
    and its answer is made, before that answer is sent (`scope="function"`); an error rolls all of it
    back. Work handed on in it (`app.db.after_commit`) starts after the commit."""
    with request.app.state.sessions() as session:
        yield session
        try:
            session.commit()
        except IntegrityError as exc:
            raise Conflict("the change conflicts with another made at the same time; try again") from exc


def get_queue(request: Request) -> JobQueue:
    queue: JobQueue = request.app.state.queue
    return queue


def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


SessionDep = Annotated[Session, Depends(get_session, scope="function")]
QueueDep = Annotated[JobQueue, Depends(get_queue)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
IdPath = Annotated[int, Path(ge=1, le=MAX_ID)]
IdFilter = Annotated[int | None, Query(ge=1, le=MAX_ID)]


@dataclass
class PageParams:
    offset: Annotated[int, Query(ge=0, le=MAX_ID)] = 0
    limit: Annotated[int, Query(ge=1, le=1000)] = 100


PageDep = Annotated[PageParams, Depends()]

api_key_header = APIKeyHeader(
    name="X-API-Key", auto_error=False, description="an API key (towerpatrol apikey)"
)


class RateLimits:
    """At most `per_minute` requests in any minute from each API key and from each client address
    (0: no limit), counted in this process's memory by the `limits` library."""

    def __init__(self, per_minute: int):
        self.item = RateLimitItemPerMinute(per_minute) if per_minute else None
        self.limiter = MovingWindowRateLimiter(MemoryStorage())

    def hit(self, kind: str, who: str) -> None:
        """Count one request of `who`; over the limit, answer 429 with when to retry (Retry-After)."""
        if self.item is None or self.limiter.hit(self.item, kind, who):
            return
        reset = self.limiter.get_window_stats(self.item, kind, who).reset_time
        raise HTTPException(
            429, "Too many requests", headers={"Retry-After": str(max(1, math.ceil(reset - time.time())))}
        )


_limits_made = threading.Lock()


def get_rate_limits(request: Request) -> RateLimits:
    """The app's rate limits, made on first use from its settings."""
    state = request.app.state
    with _limits_made:
        if not hasattr(state, "rate_limits"):
            state.rate_limits = RateLimits(get_settings(request).rate_limit_per_minute)
    limits: RateLimits = state.rate_limits
    return limits


def _authorize(request: Request, session: Session, secret: str | None, role: str) -> ApiKey:
    """The key sent, counted against the rate limits (address first, then key), of at least `role`."""
    limits = get_rate_limits(request)
    limits.hit("address", request.client.host if request.client else "unknown")
    key = access.authenticate(session, secret)
    request.state.actor = (key.id, key.name)
    limits.hit("key", str(key.id))
    access.require_role(key, role)
    return key


def _role(role: str) -> Callable[..., ApiKey]:
    def check(request: Request, session: SessionDep, secret: str | None = Security(api_key_header)) -> ApiKey:
        return _authorize(request, session, secret, role)

    return check


def _role_at_once(role: str) -> Callable[..., ApiKey]:
    """As `_role`, in a session of its own that is closed at once: a stream's request lasts as long as the
    stream, and must hold no database connection meanwhile."""

    def check(request: Request, secret: str | None = Security(api_key_header)) -> ApiKey:
        with request.app.state.sessions() as session:
            return _authorize(request, session, secret, role)

    return check


Viewer = Annotated[ApiKey, Depends(_role("viewer"))]
Planner = Annotated[ApiKey, Depends(_role("planner"))]
Dispatcher = Annotated[ApiKey, Depends(_role("dispatcher"))]
Admin = Annotated[ApiKey, Depends(_role("admin"))]
StreamViewer = Annotated[ApiKey, Depends(_role_at_once("viewer"))]
