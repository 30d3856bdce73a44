"""The status words of plans, siting runs, training runs, dispatches and vehicles, each defined once.

The columns are plain strings; these `StrEnum`s compare equal to them and are stored as their values.
A dispatch's states are the dispatcher's (`mission.store.Status`, with its `ACTIVE` and `FINAL` sets),
re-exported here under the service's names."""

from __future__ import annotations

from enum import StrEnum

from mission.store import ACTIVE as DISPATCH_ACTIVE
from mission.store import FINAL as DISPATCH_FINAL
from mission.store import Status as DispatchStatus

DISPATCH_STOPPED = tuple(s for s in DISPATCH_FINAL if s != DispatchStatus.DONE)
"""A dispatch that ended before its last sortie (failed or aborted): a new dispatch of its plan continues
it, and a failed one may be resumed."""

__all__ = [
    "DISPATCH_ACTIVE",
    "DISPATCH_FINAL",
    "DISPATCH_STOPPED",
    "PLAN_FINISHED",
    "DispatchStatus",
    "PlanStatus",
    "RunStatus",
    "VehicleState",
]


class PlanStatus(StrEnum):
    """A plan's job: QUEUED, RUNNING, or ended DONE, FAILED or CANCELLED."""

    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    CANCELLED = "cancelled"


PLAN_FINISHED = (PlanStatus.DONE, PlanStatus.FAILED, PlanStatus.CANCELLED)
"""The statuses of a plan whose job has ended: it can no longer be cancelled, and may be deleted."""


class RunStatus(StrEnum):
    """A siting or risk-training run's job: QUEUED, RUNNING, or ended DONE or FAILED."""

    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"


class VehicleState(StrEnum):
    """What a vehicle is doing: DOCKED in a hangar (ready to fly), FLYING a sortie, CHARGING (its hangar
    swaps or charges its battery between sorties), or UNAVAILABLE (out of service, its link lost, or
    stopped outside any hangar). Written only by `app.services.vehicle_state`."""

    DOCKED = "docked"
    FLYING = "flying"
    CHARGING = "charging"
    UNAVAILABLE = "unavailable"
