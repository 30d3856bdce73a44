"""The REST API: one router module per resource, collected here."""

from fastapi import APIRouter, HTTPException, Request
from fastapi.routing import APIRoute

from app.api import (
    api_docs,
    campaigns,
    dashboard,
    dispatches,
    fleet_plans,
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

MODULES = (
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
    fleet_plans,
    campaigns,
    schedules,
    dispatches,
    keys,
    dashboard,
    api_docs,
)
router = APIRouter()
for module in MODULES:
    router.include_router(module.router)


HTTP_METHODS = {"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS", "TRACE"}
ROUTES = [r for module in MODULES for r in module.router.routes if isinstance(r, APIRoute)]


def _not_allowed(request: Request) -> None:
    """405 with every method of the path in `Allow` (Starlette names only those of the first route that
    matched the path, e.g. GET but not POST for /lines)."""
    path = request.scope["path"]
    allowed = {m for r in ROUTES if r.path_regex.match(path) for m in r.methods or ()}
    raise HTTPException(405, "Method Not Allowed", headers={"Allow": ", ".join(sorted(allowed))})


def _answer_other_methods(router: APIRouter) -> None:
    """Route each method a path lacks to `_not_allowed`, after every real route (hidden from OpenAPI)."""
    served: dict[str, set[str]] = {}
    for route in ROUTES:
        served.setdefault(route.path, set()).update(route.methods or ())
    for path, methods in served.items():
        router.add_api_route(
            path, _not_allowed, methods=sorted(HTTP_METHODS - methods), include_in_schema=False
        )


_answer_other_methods(router)
