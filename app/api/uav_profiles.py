"""/uav-profiles: the performance figures of UAV types that plans use."""

from __future__ import annotations

from fastapi import APIRouter, status

from app.api.deps import Dispatcher, IdPath, PageDep, SessionDep, Viewer
from app.api.filters import NameFilter
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.schemas.fleet import UavProfileCreate, UavProfilePublic, UavProfilesPublic, UavProfileUpdate
from app.services import fleet as service

router = APIRouter(prefix="/uav-profiles", tags=["fleet"])


@router.get("", response_model=UavProfilesPublic, responses=READ_ERRORS)
def list_profiles(
    session: SessionDep, _key: Viewer, page: PageDep, name: NameFilter = None
) -> UavProfilesPublic:
    rows, count = service.list_profiles(session, page.offset, page.limit, name)
    return UavProfilesPublic(data=[UavProfilePublic.model_validate(r) for r in rows], count=count)


@router.post("", response_model=UavProfilePublic, status_code=status.HTTP_201_CREATED, responses=WRITE_ERRORS)
def create_profile(session: SessionDep, _key: Dispatcher, body: UavProfileCreate) -> UavProfilePublic:
    return UavProfilePublic.model_validate(service.create_profile(session, body))


@router.get("/{profile_id}", response_model=UavProfilePublic, responses=READ_ERRORS)
def get_profile(session: SessionDep, _key: Viewer, profile_id: IdPath) -> UavProfilePublic:
    return UavProfilePublic.model_validate(service.get_profile(session, profile_id))


@router.patch("/{profile_id}", response_model=UavProfilePublic, responses=WRITE_ERRORS)
def update_profile(
    session: SessionDep, _key: Dispatcher, profile_id: IdPath, body: UavProfileUpdate
) -> UavProfilePublic:
    return UavProfilePublic.model_validate(service.update_profile(session, profile_id, body))


@router.delete("/{profile_id}", status_code=status.HTTP_204_NO_CONTENT, responses=WRITE_ERRORS)
def delete_profile(session: SessionDep, _key: Dispatcher, profile_id: IdPath) -> None:
    service.delete_profile(session, profile_id)
