"""/fleet-plans: plan a line for several vehicles at once (202, polled as a plan), and dispatch every
vehicle's part of it together."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response, status

from app.api.deps import Dispatcher, IdPath, Planner, QueueDep, SessionDep, SettingsDep
from app.api.dispatches import RunnerDep
from app.api.problems import WRITE_ERRORS
from app.models.status import PlanStatus
from app.schemas.dispatch import DispatchPublic
from app.schemas.fleet_plan import FleetDispatchPublic, FleetPlanCreate
from app.schemas.plan import PlanAccepted
from app.services import fleet_plans as service

router = APIRouter(prefix="/fleet-plans", tags=["plans"])


@router.post("", response_model=PlanAccepted, status_code=status.HTTP_202_ACCEPTED, responses=WRITE_ERRORS)
def create_fleet_plan(
    request: Request,
    response: Response,
    session: SessionDep,
    queue: QueueDep,
    settings: SettingsDep,
    _key: Planner,
    body: FleetPlanCreate,
) -> PlanAccepted:
    """Queue a plan of the line for the vehicles named, each from the hangar it stands in; poll it at
    /plans/{id}: once done its result's `fleet` lists each vehicle's plan."""
    plan = service.create_fleet_plan(session, body, queue, settings.replica_name, settings.hangar_swap_s)
    url = str(request.url_for("get_plan", plan_id=plan.id))
    response.headers["Location"] = url
    return PlanAccepted(id=plan.id, status=PlanStatus.QUEUED, url=url, warnings=[])


@router.post(
    "/{plan_id}/dispatches",
    response_model=FleetDispatchPublic,
    status_code=status.HTTP_202_ACCEPTED,
    responses=WRITE_ERRORS,
)
def dispatch_fleet(
    session: SessionDep, runner: RunnerDep, settings: SettingsDep, _key: Dispatcher, plan_id: IdPath
) -> FleetDispatchPublic:
    """Fly every vehicle's plan of a done fleet plan at once, one dispatch each: all or none."""
    rows = service.dispatch_fleet(session, plan_id, runner, settings.replica_name)
    return FleetDispatchPublic(plan_id=plan_id, dispatches=[DispatchPublic.model_validate(d) for d in rows])
