"""/towers: towers of all lines, filtered by line and name."""

from __future__ import annotations

from fastapi import APIRouter, status

from app.api.deps import Dispatcher, IdFilter, IdPath, PageDep, SessionDep, Viewer
from app.api.filters import NameFilter
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.schemas.line import TowerCreate, TowerPublic, TowersPublic, TowerUpdate
from app.services import lines as service

router = APIRouter(prefix="/towers", tags=["towers"])


@router.get("", response_model=TowersPublic, responses=READ_ERRORS)
def list_towers(
    session: SessionDep, _key: Viewer, page: PageDep, line_id: IdFilter = None, name: NameFilter = None
) -> TowersPublic:
    rows, count = service.list_towers(session, page.offset, page.limit, line_id, name)
    return TowersPublic(data=[TowerPublic.model_validate(r) for r in rows], count=count)


@router.post("", response_model=TowerPublic, status_code=status.HTTP_201_CREATED, responses=WRITE_ERRORS)
def create_tower(session: SessionDep, _key: Dispatcher, body: TowerCreate) -> TowerPublic:
    return TowerPublic.model_validate(service.create_tower(session, body))


@router.get("/{tower_id}", response_model=TowerPublic, responses=READ_ERRORS)
def get_tower(session: SessionDep, _key: Viewer, tower_id: IdPath) -> TowerPublic:
    return TowerPublic.model_validate(service.get_tower(session, tower_id))


@router.patch("/{tower_id}", response_model=TowerPublic, responses=WRITE_ERRORS)
def update_tower(session: SessionDep, _key: Dispatcher, tower_id: IdPath, body: TowerUpdate) -> TowerPublic:
    return TowerPublic.model_validate(service.update_tower(session, tower_id, body))


@router.delete("/{tower_id}", status_code=status.HTTP_204_NO_CONTENT, responses=WRITE_ERRORS)
def delete_tower(session: SessionDep, _key: Dispatcher, tower_id: IdPath) -> None:
    service.delete_tower(session, tower_id)
