"""/plans: queue a planning job (202), poll it, cancel it, and fetch its route as GeoJSON."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response, status

from app.api.deps import IdFilter, IdPath, PageDep, Planner, QueueDep, SessionDep, SettingsDep, Viewer
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.models.status import PlanStatus
from app.schemas.common import GeoJSON
from app.schemas.plan import PlanAccepted, PlanCreate, PlanPublic, PlansPublic, SortiePublic
from app.services import geojson, plan_views
from app.services import lines as line_service
from app.services import plans as service
from app.services.dispatches import built

router = APIRouter(prefix="/plans", tags=["plans"])


@router.post("", response_model=PlanAccepted, status_code=status.HTTP_202_ACCEPTED, responses=WRITE_ERRORS)
def create_plan(
    request: Request,
    response: Response,
    session: SessionDep,
    queue: QueueDep,
    settings: SettingsDep,
    _key: Planner,
    body: PlanCreate,
) -> PlanAccepted:
    """Validate the request, store the plan with the planner input built from the database, queue it."""
    plan = service.create_plan(session, body, queue, settings.replica_name)
    url = str(request.url_for("get_plan", plan_id=plan.id))
    response.headers["Location"] = url
    return PlanAccepted(id=plan.id, status=PlanStatus.QUEUED, url=url, warnings=plan_views.warnings_of(plan))


@router.get("", response_model=PlansPublic, responses=READ_ERRORS)
def list_plans(
    session: SessionDep,
    _key: Viewer,
    page: PageDep,
    line_id: IdFilter = None,
    status: PlanStatus | None = None,
) -> PlansPublic:
    rows, count = service.list_plans(session, page.offset, page.limit, line_id, status)
    return PlansPublic(data=plan_views.summaries(rows), count=count)


@router.get("/{plan_id}", response_model=PlanPublic, responses=READ_ERRORS)
def get_plan(session: SessionDep, _key: Viewer, plan_id: IdPath) -> PlanPublic:
    """Status, progress (0..1), best objective so far, and when done the result."""
    return plan_views.public(service.get_plan(session, plan_id))


@router.get("/{plan_id}/sorties", response_model=list[SortiePublic], responses=READ_ERRORS)
def plan_sorties(session: SessionDep, _key: Viewer, plan_id: IdPath) -> list[SortiePublic]:
    return plan_views.sorties_of(service.get_plan(session, plan_id))


@router.get("/{plan_id}/instance", responses=READ_ERRORS)
def plan_instance(session: SessionDep, _key: Viewer, plan_id: IdPath) -> dict[str, object]:
    """The planner input the plan was made from (the instance JSON of DESIGN.md), to reproduce it; 409
    while its job has not built it."""
    return built(service.get_plan(session, plan_id))


@router.post("/{plan_id}/cancel", response_model=PlanPublic, responses=WRITE_ERRORS)
def cancel_plan(session: SessionDep, queue: QueueDep, _key: Planner, plan_id: IdPath) -> PlanPublic:
    return plan_views.public(service.cancel_plan(session, plan_id, queue))


@router.delete("/{plan_id}", status_code=status.HTTP_204_NO_CONTENT, responses=WRITE_ERRORS)
def delete_plan(session: SessionDep, _key: Planner, plan_id: IdPath) -> None:
    service.delete_plan(session, plan_id)


@router.get("/{plan_id}/geojson", response_model=GeoJSON, responses=READ_ERRORS)
def plan_geojson(session: SessionDep, _key: Viewer, plan_id: IdPath) -> dict[str, object]:
    """The plan's sorties as LineStrings and its towers and hangars as Points."""
    plan = service.get_plan(session, plan_id)
    return geojson.plan_geojson(session, plan, line_service.get_line(session, plan.line_id))
