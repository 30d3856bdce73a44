"""/lines/{id}/siting and /siting/{id}: where to put a line's hangars, compared in a job."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response, status

from app.api.deps import IdPath, Planner, QueueDep, SessionDep, SettingsDep, Viewer
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.models.status import RunStatus
from app.schemas.siting import SitingAccepted, SitingPublic, SitingRequest
from app.services import access
from app.services import siting as service

router = APIRouter(tags=["siting"])


@router.post(
    "/lines/{line_id}/siting",
    response_model=SitingAccepted,
    status_code=status.HTTP_202_ACCEPTED,
    responses=WRITE_ERRORS,
)
def site_hangars(
    request: Request,
    response: Response,
    session: SessionDep,
    queue: QueueDep,
    settings: SettingsDep,
    key: Planner,
    line_id: IdPath,
    body: SitingRequest,
) -> SitingAccepted:
    """Queue a comparison of hangar layouts for the line, each planned (seconds per layout; poll the
    run); with `apply` the chosen layout becomes the line's hangars, which changes hangars: a
    dispatcher's. What needs no planning (the profile, the k's) is checked here, the rest by the job."""
    if body.apply:
        access.require_role(key, "dispatcher")
    run = service.create_siting(session, line_id, body, queue, settings.replica_name)
    url = str(request.url_for("get_siting", siting_id=run.id))
    response.headers["Location"] = url
    return SitingAccepted(id=run.id, status=RunStatus.QUEUED, url=url)


@router.get("/siting/{siting_id}", response_model=SitingPublic, responses=READ_ERRORS)
def get_siting(session: SessionDep, _key: Viewer, siting_id: IdPath) -> SitingPublic:
    """The run's status; once done, the compared layouts, the chosen one and the hangars created."""
    return SitingPublic.model_validate(service.get_siting(session, siting_id))
