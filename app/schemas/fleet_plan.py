"""Fleet plans: one plan for several vehicles of a line, and the dispatch of all of them at once."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, field_validator

from app.schemas.common import Id, Output
from app.schemas.dispatch import DispatchPublic
from app.schemas.plan import HangarIds, SolverSettings, WeightsIn, WindIn

VehicleIds = Annotated[list[Id], Field(min_length=1, max_length=50)]


class FleetPlanCreate(SolverSettings, WeightsIn):
    """Plan a line's towers for several vehicles of one UAV profile, each from the hangar it stands in,
    minimising the makespan (when the last sortie lands); distance and risk weigh in second
    (`alpha`, `beta`). The hangars' packs, recharge times and pads are shared by every vehicle."""

    line_id: Id
    uav_profile_id: Id
    vehicle_ids: VehicleIds
    hangar_ids: HangarIds | None = None
    wind: WindIn | None = None

    @field_validator("vehicle_ids")
    @classmethod
    def _unique(cls, ids: list[int]) -> list[int]:
        if len(set(ids)) != len(ids):
            raise ValueError("a vehicle is named twice")
        return ids


class FleetDispatchPublic(Output):
    """The dispatches of a fleet plan's vehicles, started together."""

    plan_id: int
    dispatches: list[DispatchPublic]
