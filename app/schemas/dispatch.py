"""Dispatches: a done plan flown by a vehicle, and the events of the flight."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from app.schemas.common import Id, Input, Output, Page

DispatchStatus = Literal["pending", "running", "done", "failed", "aborted"]


class DispatchCreate(Input):
    plan_id: Id
    vehicle_id: Id


class DispatchPublic(Output):
    id: int
    plan_id: int
    vehicle_id: int
    status: DispatchStatus
    state: dict[str, Any] | None
    error: str | None
    created_at: datetime
    updated_at: datetime


class DispatchesPublic(Page[DispatchPublic]):
    pass


class DispatchEventPublic(Output):
    id: int
    dispatch_id: int
    time: datetime
    kind: str
    sortie: int | None
    detail: dict[str, Any]


class DispatchEventsPublic(Page[DispatchEventPublic]):
    pass
