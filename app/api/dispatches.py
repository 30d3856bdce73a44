"""/dispatches: fly a done plan on a vehicle, follow it, pause and continue it, abort it."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request, Response, status

from app.api.deps import Dispatcher, IdFilter, IdPath, PageDep, SessionDep, SettingsDep, Viewer
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.models.status import DispatchStatus
from app.schemas.dispatch import (
    DispatchCreate,
    DispatchesPublic,
    DispatchEventPublic,
    DispatchEventsPublic,
    DispatchPublic,
)
from app.services import dispatches as service

router = APIRouter(prefix="/dispatches", tags=["dispatches"])


def get_runner(request: Request) -> service.DispatchRunner:
    runner: service.DispatchRunner = request.app.state.dispatch_runner
    return runner


RunnerDep = Annotated[service.DispatchRunner, Depends(get_runner)]


@router.post("", response_model=DispatchPublic, status_code=status.HTTP_202_ACCEPTED, responses=WRITE_ERRORS)
def create_dispatch(
    request: Request,
    response: Response,
    session: SessionDep,
    runner: RunnerDep,
    settings: SettingsDep,
    _key: Dispatcher,
    body: DispatchCreate,
) -> DispatchPublic:
    """Upload and fly a done plan on a vehicle, sortie after sortie; poll the dispatch to follow it."""
    dispatch = service.create_dispatch(session, body, runner, settings.replica_name)
    response.headers["Location"] = str(request.url_for("get_dispatch", dispatch_id=dispatch.id))
    return DispatchPublic.model_validate(dispatch)


@router.get("", response_model=DispatchesPublic, responses=READ_ERRORS)
def list_dispatches(
    session: SessionDep,
    _key: Viewer,
    page: PageDep,
    plan_id: IdFilter = None,
    vehicle_id: IdFilter = None,
    status: DispatchStatus | None = None,
) -> DispatchesPublic:
    rows, count = service.list_dispatches(session, page.offset, page.limit, plan_id, vehicle_id, status)
    return DispatchesPublic(data=[DispatchPublic.model_validate(r) for r in rows], count=count)


@router.get("/{dispatch_id}", response_model=DispatchPublic, responses=READ_ERRORS)
def get_dispatch(session: SessionDep, _key: Viewer, dispatch_id: IdPath) -> DispatchPublic:
    """Status, each sortie's step, and the error if it failed."""
    return DispatchPublic.model_validate(service.get_dispatch(session, dispatch_id))


@router.get("/{dispatch_id}/events", response_model=DispatchEventsPublic, responses=READ_ERRORS)
def list_events(
    session: SessionDep, _key: Viewer, dispatch_id: IdPath, page: PageDep
) -> DispatchEventsPublic:
    rows, count = service.list_events(session, dispatch_id, page.offset, page.limit)
    return DispatchEventsPublic(data=[DispatchEventPublic.model_validate(r) for r in rows], count=count)


@router.post("/{dispatch_id}/abort", response_model=DispatchPublic, status_code=202, responses=WRITE_ERRORS)
def abort_dispatch(
    session: SessionDep, runner: RunnerDep, _key: Dispatcher, dispatch_id: IdPath
) -> DispatchPublic:
    """A flying vehicle lands at the nearest hangar of the plan; no further sortie starts."""
    return DispatchPublic.model_validate(service.abort_dispatch(session, dispatch_id, runner))


@router.post("/{dispatch_id}/pause", response_model=DispatchPublic, status_code=202, responses=WRITE_ERRORS)
def pause_dispatch(session: SessionDep, _key: Dispatcher, dispatch_id: IdPath) -> DispatchPublic:
    """Hold the flying vehicle where it is (PX4's Hold) until continued; its battery still drains and
    its failsafes still act (409 unless the vehicle is in the air on a sortie). The dispatch reads
    paused once the vehicle holds."""
    return DispatchPublic.model_validate(service.pause_dispatch(session, dispatch_id))


@router.post(
    "/{dispatch_id}/continue", response_model=DispatchPublic, status_code=202, responses=WRITE_ERRORS
)
def continue_dispatch(session: SessionDep, _key: Dispatcher, dispatch_id: IdPath) -> DispatchPublic:
    """Fly a paused dispatch's mission on from where it paused (409 unless it is paused)."""
    return DispatchPublic.model_validate(service.continue_dispatch(session, dispatch_id))


@router.post("/{dispatch_id}/resume", response_model=DispatchPublic, status_code=202, responses=WRITE_ERRORS)
def resume_dispatch(
    session: SessionDep, runner: RunnerDep, settings: SettingsDep, _key: Dispatcher, dispatch_id: IdPath
) -> DispatchPublic:
    """Fly what a failed dispatch left, from its first sortie not done (409 unless it failed, or while
    its vehicle flies another dispatch); the vehicle must stand where that sortie departs."""
    dispatch = service.resume_dispatch(session, dispatch_id, runner, settings.replica_name)
    return DispatchPublic.model_validate(dispatch)
