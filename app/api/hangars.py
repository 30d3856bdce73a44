"""/hangars: hangars, filtered by line and status."""

from __future__ import annotations

from fastapi import APIRouter, status

from app.api.deps import Dispatcher, IdFilter, IdPath, PageDep, SessionDep, Viewer
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.schemas.hangar import HangarCreate, HangarPublic, HangarsPublic, HangarStatus, HangarUpdate
from app.services import hangars as service

router = APIRouter(prefix="/hangars", tags=["hangars"])


@router.get("", response_model=HangarsPublic, responses=READ_ERRORS)
def list_hangars(
    session: SessionDep,
    _key: Viewer,
    page: PageDep,
    line_id: IdFilter = None,
    status: HangarStatus | None = None,
) -> HangarsPublic:
    rows, count = service.list_hangars(session, page.offset, page.limit, line_id, status)
    return HangarsPublic(data=[HangarPublic.model_validate(r) for r in rows], count=count)


@router.post("", response_model=HangarPublic, status_code=status.HTTP_201_CREATED, responses=WRITE_ERRORS)
def create_hangar(session: SessionDep, _key: Dispatcher, body: HangarCreate) -> HangarPublic:
    return HangarPublic.model_validate(service.create_hangar(session, body))


@router.get("/{hangar_id}", response_model=HangarPublic, responses=READ_ERRORS)
def get_hangar(session: SessionDep, _key: Viewer, hangar_id: IdPath) -> HangarPublic:
    return HangarPublic.model_validate(service.get_hangar(session, hangar_id))


@router.patch("/{hangar_id}", response_model=HangarPublic, responses=WRITE_ERRORS)
def update_hangar(
    session: SessionDep, _key: Dispatcher, hangar_id: IdPath, body: HangarUpdate
) -> HangarPublic:
    return HangarPublic.model_validate(service.update_hangar(session, hangar_id, body))


@router.delete("/{hangar_id}", status_code=status.HTTP_204_NO_CONTENT, responses=WRITE_ERRORS)
def delete_hangar(session: SessionDep, _key: Dispatcher, hangar_id: IdPath) -> None:
    service.delete_hangar(session, hangar_id)
