"""The REST API: one router module per resource, collected here."""

from fastapi import APIRouter

from app.api import (
    dashboard,
    dispatches,
    hangars,
    health,
    keys,
    lines,
    plans,
    risk,
    schedules,
    siting,
    terrain,
    towers,
    uav_profiles,
    vehicles,
)

router = APIRouter()
for module in (
    health,
    lines,
    towers,
    terrain,
    hangars,
    uav_profiles,
    vehicles,
    risk,
    siting,
    plans,
    schedules,
    dispatches,
    keys,
    dashboard,
):
    router.include_router(module.router)
