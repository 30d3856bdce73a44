"""/lines/{id}/siting: where to put a line's hangars."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import IdPath, Planner, SessionDep
from app.api.problems import WRITE_ERRORS
from app.schemas.siting import SitingRequest, SitingResult
from app.services import access
from app.services import siting as service

router = APIRouter(tags=["siting"])


@router.post("/lines/{line_id}/siting", response_model=SitingResult, responses=WRITE_ERRORS)
def site_hangars(session: SessionDep, key: Planner, line_id: IdPath, body: SitingRequest) -> SitingResult:
    """Compare hangar layouts for the line by planning each (runs the planner: seconds per layout);
    with `apply`, store the chosen layout as the line's hangars, which changes hangars: a dispatcher's."""
    if body.apply:
        access.require_role(key, "dispatcher")
    layouts, chosen, created = service.site_line(session, line_id, body)
    return SitingResult(line_id=line_id, layouts=layouts, chosen=chosen, created_hangar_ids=created)
