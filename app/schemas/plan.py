"""Plans: the request that queues a planning job, the plan-result JSON a job stores (typed: checked
when written and read), and the plan as the API shows it."""

from __future__ import annotations

from datetime import date, datetime
from enum import StrEnum
from typing import TYPE_CHECKING, Annotated, get_args

from pydantic import BaseModel, ConfigDict, Field, model_validator

from app.models.status import PlanStatus
from app.schemas.common import Id, Input, NotBool, Output, Page, Storable
from planner import objective
from planner.solve import SOLVERS

if TYPE_CHECKING:
    # mypy cannot enumerate members made at run time; the fields hold the plain values (`Input` has
    # `use_enum_values`), so statically a solver is a str and a risk term the planner's Literal
    Solver = str
    RiskTerm = objective.RiskTerm
else:
    # the allowed values, defined once: the planner's solver registry and its `RiskTerm` Literal; as
    # enums, OpenAPI lists them (components `Solver` and `RiskTerm`) and a 422 names them
    Solver = StrEnum("Solver", {name: name for name in SOLVERS})
    RiskTerm = StrEnum("RiskTerm", {term: term for term in get_args(objective.RiskTerm)})

Weight = Annotated[float, Field(ge=0, le=1000), NotBool]
HangarIds = Annotated[list[Id], Field(min_length=1, max_length=1000)]
NodeId = Annotated[str, Field(min_length=1, max_length=1_000_000), Storable]


class SolverSettings(Input):
    solver: Solver = "hgs"
    time_limit_s: Annotated[float, Field(gt=0, le=3600), NotBool] = 10.0
    max_iterations: Annotated[int, Field(ge=1, le=10_000_000), NotBool] | None = None
    seed: Annotated[int, Field(ge=0, le=2**31 - 1), NotBool] = 0


class WeightsIn(Input):
    alpha: Weight = 0.5
    beta: Weight = 0.5
    risk_term: RiskTerm = "ratio"

    @model_validator(mode="after")
    def _weights_not_both_zero(self) -> WeightsIn:
        if self.alpha == 0 and self.beta == 0:
            raise ValueError("alpha and beta: at least one weight must be > 0")
        return self


class WindIn(Input):
    """A constant wind over the line: speed and where it blows from (clockwise from north)."""

    speed_mps: Annotated[float, Field(ge=0, le=60), NotBool]
    from_deg: Annotated[float, Field(ge=0, lt=360), NotBool]


class PlanCreate(SolverSettings, WeightsIn):
    """Plan a line's towers from its active hangars (or the ones named) with one UAV profile, in calm
    air or in `wind` (headwind legs cost more: ground speeds from the wind triangle)."""

    line_id: Id
    uav_profile_id: Id
    start_hangar_id: Id | None = None
    hangar_ids: HangarIds | None = None
    wind: WindIn | None = None
    vehicle_id: Id | None = None
    """The vehicle that will fly it: the plan is priced at the PX4 parameters it last reported (its
    speed cap, climb and descent rates, landing profile) and starts where it stands by default (another
    `start_hangar_id` is planned with a warning: a dispatch is refused until it stands there)."""
    ferry: Annotated[bool, Field(strict=True)] = False
    """With `vehicle_id` and a `start_hangar_id` other than where it stands: the plan's first sortie
    flies the vehicle there, inspecting nothing (priced by the same flight model, in the plan's
    figures and sorties)."""
    after_dispatch_id: Id | None = None
    """Plan what a failed or aborted dispatch of the line left: only the towers it did not inspect,
    from the hangar its vehicle landed in (unless `start_hangar_id` names another)."""


class RouteEvaluate(WeightsIn):
    """A route to score against a line: tower numbers and hangar names, first and last a hangar,
    as a list or in the paper's printed form "I → 4 → 12 → … → II"."""

    route: Annotated[list[NodeId], Field(min_length=2, max_length=100_000)] | NodeId
    uav_profile_id: Id
    hangar_ids: HangarIds | None = None


class Stored(BaseModel):
    """The plan-result JSON as the planner writes it: exactly its fields, checked both ways."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True, serialize_by_alias=True)


class SortieResult(Stored):
    """One sortie: take off at `from`, inspect `towers` in order, land at `to`; its length, its energy
    (seconds of flight) and the reserve left at landing."""

    from_hangar: str = Field(alias="from")
    to_hangar: str = Field(alias="to")
    towers: list[str]
    distance_m: float
    energy_s: float
    reserve_left_s: float
    vehicle: str | None = None
    """A fleet plan's sortie: the vehicle that flies it, the day (0 the first) and when it departs and
    lands, seconds from that day's start (the plan's start, or a campaign day's window opening)."""
    day: int | None = None
    depart_s: float | None = None
    land_s: float | None = None


class HistoryPoint(Stored):
    time_s: float
    iteration: int
    objective: float


class FleetVehiclePart(Stored):
    """One vehicle of a fleet plan: where it starts, its plan of the first day, and its share."""

    vehicle_id: int
    vehicle: str
    start: str
    plan_id: int | None
    sorties: int
    towers: int
    distance_m: float
    last_landing_s: float | None


class FleetPart(Stored):
    """A fleet plan's figures: the makespan (when the last sortie lands, on the last day), how soon the
    search found a feasible schedule, each vehicle's share, the days (a campaign's) and the towers no
    day could hold."""

    makespan_s: float | None
    first_feasible_s: float | None
    vehicles: list[FleetVehiclePart]
    days: list[str] = []
    """A campaign's dates (the line's local dates), one per day index of the sorties."""
    left: list[str] = []


class PlanResult(Stored):
    """The plan-result JSON of DESIGN.md: the route and its sorties, its scores (null when no route was
    found; `violations` then says why), and how the search went."""

    route: list[str]
    sorties: list[SortieResult]
    distance_m: float | None
    risk_ratio_sum: float | None
    risk_latency: float | None
    objective: float | None
    alpha: float | None = None
    beta: float | None = None
    risk_term: str | None = None
    feasible: bool
    violations: list[str]
    proven_infeasible: bool = False
    lower_bound_m: float | None = None
    gap: float | None = None
    solver: str
    seed: int
    runtime_s: float
    search_s: float | None = None
    iterations: int | None = None
    cancelled: bool = False
    history: list[HistoryPoint] = []
    fleet: FleetPart | None = None
    """A fleet plan's schedule (`route` is then empty: each vehicle's route is its own plan's)."""


class SortiePublic(SortieResult):
    """A sortie of a plan, numbered from 1."""

    seq: int


class PlanMetrics(Output):
    """A plan's headline figures, read from its stored result (null until it has one), with the count of
    its towers that had no risk assessment and the dispatch whose leftover towers it plans, if any."""

    distance_m: float | None = None
    risk_ratio_sum: float | None = None
    risk_latency: float | None = None
    objective: float | None = None
    feasible: bool | None = None
    proven_infeasible: bool | None = None
    lower_bound_m: float | None = None
    gap: float | None = None
    runtime_s: float | None = None
    search_s: float | None = None
    sorties: int | None = None
    towers: int | None = None
    unassessed_towers: int | None = None
    after_dispatch_id: int | None = None


class PlanSummary(Output):
    """A plan in a list: its request, status and headline metrics; the route is in `PlanPublic`."""

    id: int
    line_id: int
    uav_profile_id: int
    start_hangar_id: int
    alpha: float
    beta: float
    risk_term: str
    solver: str
    time_limit_s: float
    max_iterations: int | None
    seed: int
    status: PlanStatus
    status_reason: str | None
    progress: float
    best_objective: float | None
    cancel_requested: bool
    warnings: list[str]
    """What to know before flying it (a vehicle standing elsewhere than its start); stored in the plan's
    request."""
    fleet: bool
    """A fleet plan (`POST /fleet-plans`): no route of its own, its vehicles' plans have theirs."""
    vehicle_id: int | None
    """The vehicle it was planned for (`PlanCreate.vehicle_id`, or its share of a fleet plan), if any."""
    fleet_plan_id: int | None
    """The fleet plan it is one vehicle's part of."""
    campaign_id: int | None
    campaign_day: date | None
    """The campaign (and its day) a fleet plan, or a fleet plan's part, was planned for."""
    metrics: PlanMetrics
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None


class PlanPublic(PlanSummary):
    """A plan with its result (the plan-result JSON of DESIGN.md) once done."""

    result: PlanResult | None


class PlansPublic(Page[PlanSummary]):
    pass


class PlanAccepted(Output):
    """The answer to `POST /plans`: the queued plan and where to poll it."""

    id: int
    status: PlanStatus
    url: str
    warnings: list[str]
