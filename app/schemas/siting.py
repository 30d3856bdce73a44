"""Hangar siting for a line: the request, and the run that compares the layouts."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from pydantic import Field

from app.models.status import RunStatus
from app.schemas.common import Id, Input, NotBool, Output

K = Annotated[int, Field(ge=1, le=200), NotBool]


class SitingRequest(Input):
    """Site hangars for a line with one UAV profile: k-means layouts for each k (paper section II),
    plus the fewest hangars that serve every tower (`fewest`); each layout is planned to compare them.
    With `apply`, the chosen layout (`choose_k`, default: the fewest hangars serving every tower)
    becomes hangars of the line with `battery_sets` each."""

    uav_profile_id: Id
    k: Annotated[list[K], Field(min_length=0, max_length=20, default_factory=lambda: [2, 3, 4, 5, 6])]
    fewest: bool = True
    time_limit_s: Annotated[float, Field(gt=0, le=60), NotBool] = 3.0
    seed: Annotated[int, Field(ge=0, le=2**31 - 1), NotBool] = 0
    max_departures: Annotated[int, Field(ge=1, le=100_000), NotBool] | None = None
    apply: bool = False
    choose_k: K | None = None
    battery_sets: Annotated[int, Field(ge=1, le=1000), NotBool] = 4


class SitingAccepted(Output):
    """The answer to `POST /lines/{id}/siting`: the queued run and where to poll it."""

    id: int
    status: RunStatus
    url: str


class SitingPublic(Output):
    """A siting run: its request and status; once done each layout as `planner.siting` reports it (its
    hangars also in WGS84), the chosen one, and the hangars created when applied."""

    id: int
    line_id: int
    request: dict[str, Any]
    status: RunStatus
    status_reason: str | None
    layouts: list[dict[str, Any]] | None
    chosen: int | None
    created_hangar_ids: list[int] | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
