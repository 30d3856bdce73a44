"""Dispatches: a done plan flown by a vehicle, and the events of the flight."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import StrictBool, model_validator

from app.models.status import DispatchStatus
from app.schemas.common import Id, Input, Output, Page


class DispatchCreate(Input):
    """A plan to fly on a vehicle. If the plan's latest dispatch failed or was aborted after finishing
    some sorties, the new one continues it (flies the rest) unless `from_start`."""

    plan_id: Id
    vehicle_id: Id
    from_start: StrictBool = False
    """Fly every sortie again, even those an earlier dispatch of the plan finished."""


class DispatchTelemetry(Output):
    """The vehicle's latest report while the dispatch flies: position (AMSL), battery, landed state,
    arming and mission progress, at most `telemetry_interval_s` old while the link lasts. Once the
    dispatch stops running it is the last report seen (`live` false), not where the vehicle is now."""

    sortie: int
    """1-based; 0 when no sortie is current (an abort's landing after the last one)."""
    time: datetime
    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float | None
    battery_fraction: float | None
    """0..1; null while the vehicle has not reported it."""
    landed_state: str
    armed: bool
    mission_current: int
    mission_total: int
    live: bool = False
    """True while the dispatch runs or is held (the service follows the vehicle); false once it is done,
    failed or aborted, or before a resumed dispatch runs."""


class DispatchPublic(Output):
    id: int
    plan_id: int
    vehicle_id: int
    status: DispatchStatus
    continues_id: int | None
    """The earlier dispatch of the plan this one continues (it flies the sorties that one left)."""
    state: dict[str, Any] | None
    """What the dispatch has flown: each sortie's step and the towers inspected (its status and error
    are the fields beside it)."""
    error: str | None
    telemetry: DispatchTelemetry | None
    abort_requested_at: datetime | None
    """When an abort was asked; the replica flying the dispatch lands the vehicle and ends it aborted."""
    pause_requested_at: datetime | None
    """When a pause was asked and not continued since; the dispatch reads paused once its vehicle holds."""
    created_at: datetime
    updated_at: datetime

    @model_validator(mode="after")
    def _live(self) -> DispatchPublic:
        if self.telemetry is not None:
            self.telemetry.live = self.status in (
                DispatchStatus.RUNNING,
                DispatchStatus.HELD,
                DispatchStatus.PAUSED,
            )
        return self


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
