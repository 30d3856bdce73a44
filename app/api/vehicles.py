"""/vehicles: the UAVs that fly plans, with their connection URL, profile and home hangar."""

from __future__ import annotations

from fastapi import APIRouter, status

from app.api.deps import Dispatcher, IdFilter, IdPath, PageDep, SessionDep, Viewer
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.schemas.fleet import VehicleCreate, VehiclePublic, VehiclesPublic, VehicleUpdate
from app.services import fleet as service

router = APIRouter(prefix="/vehicles", tags=["fleet"])


@router.get("", response_model=VehiclesPublic, responses=READ_ERRORS)
def list_vehicles(
    session: SessionDep,
    _key: Viewer,
    page: PageDep,
    uav_profile_id: IdFilter = None,
    home_hangar_id: IdFilter = None,
) -> VehiclesPublic:
    rows, count = service.list_vehicles(session, page.offset, page.limit, uav_profile_id, home_hangar_id)
    return VehiclesPublic(data=[VehiclePublic.model_validate(r) for r in rows], count=count)


@router.post("", response_model=VehiclePublic, status_code=status.HTTP_201_CREATED, responses=WRITE_ERRORS)
def create_vehicle(session: SessionDep, _key: Dispatcher, body: VehicleCreate) -> VehiclePublic:
    return VehiclePublic.model_validate(service.create_vehicle(session, body))


@router.get("/{vehicle_id}", response_model=VehiclePublic, responses=READ_ERRORS)
def get_vehicle(session: SessionDep, _key: Viewer, vehicle_id: IdPath) -> VehiclePublic:
    return VehiclePublic.model_validate(service.get_vehicle(session, vehicle_id))


@router.patch("/{vehicle_id}", response_model=VehiclePublic, responses=WRITE_ERRORS)
def update_vehicle(
    session: SessionDep, _key: Dispatcher, vehicle_id: IdPath, body: VehicleUpdate
) -> VehiclePublic:
    return VehiclePublic.model_validate(service.update_vehicle(session, vehicle_id, body))


@router.delete("/{vehicle_id}", status_code=status.HTTP_204_NO_CONTENT, responses=WRITE_ERRORS)
def delete_vehicle(session: SessionDep, _key: Dispatcher, vehicle_id: IdPath) -> None:
    service.delete_vehicle(session, vehicle_id)
