"""Dispatches (a plan flown by a vehicle) and the events seen while it flies.

`state` holds `mission.store.DispatchState` as JSON (steps per sortie, status, error), so a dispatch
resumes where it stopped after a restart; events are appended, one row each. `telemetry` is the vehicle's
latest report while the dispatch flies (`app.jobs.dispatching.TelemetryRecorder`), for the dashboard's
live position. A new dispatch of a plan whose latest dispatch ended before its last sortie
`continues_id` that one."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, Index, Integer, String, Text, text
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base, UTCDateTime, utcnow
from app.models.status import DISPATCH_ACTIVE, DispatchStatus

_ACTIVE_SQL = text("status IN ({})".format(", ".join(f"'{s}'" for s in DISPATCH_ACTIVE)))


class Dispatch(Base):
    __tablename__ = "dispatches"
    __table_args__ = (
        # one active dispatch per vehicle, whichever replica inserts it
        Index(
            "uq_dispatches_active_vehicle",
            "vehicle_id",
            unique=True,
            sqlite_where=_ACTIVE_SQL,
            postgresql_where=_ACTIVE_SQL,
        ),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    plan_id: Mapped[int] = mapped_column(ForeignKey("plans.id", ondelete="RESTRICT"), index=True)
    vehicle_id: Mapped[int] = mapped_column(ForeignKey("vehicles.id", ondelete="RESTRICT"), index=True)
    status: Mapped[str] = mapped_column(String(20), default=DispatchStatus.PENDING, index=True)
    state: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    error: Mapped[str | None] = mapped_column(Text)
    telemetry: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    replica: Mapped[str] = mapped_column(String(200))
    """The replica (`TOWERPATROL_REPLICA_NAME`) that flies the dispatch (the one that accepted or resumed
    it)."""
    continues_id: Mapped[int | None] = mapped_column(
        ForeignKey("dispatches.id", ondelete="RESTRICT"), unique=True, index=True
    )
    """The earlier dispatch of the plan this one continues: it flies only the sorties that one did not
    finish (one continuation each)."""
    abort_requested_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    """When an abort was asked (of any replica): the one flying the dispatch sees it and lands."""
    pause_requested_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    """When an operator paused the dispatch (None: not paused, or continued since): the replica flying
    it holds the vehicle while it is set."""
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, onupdate=utcnow)


class DispatchEvent(Base):
    __tablename__ = "dispatch_events"

    id: Mapped[int] = mapped_column(primary_key=True)
    dispatch_id: Mapped[int] = mapped_column(ForeignKey("dispatches.id", ondelete="CASCADE"), index=True)
    time: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    kind: Mapped[str] = mapped_column(String(50))
    sortie: Mapped[int | None] = mapped_column(Integer)
    detail: Mapped[dict[str, Any]] = mapped_column(JSON)
