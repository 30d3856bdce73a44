"""The dispatch dashboard: its page and assets (served here, so it works offline), and the few reads it
needs beyond the resource routers: who the key is, a live stream of a dispatch, and mission files."""

from __future__ import annotations

import io
import json
import threading
import zipfile
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, Response, StreamingResponse
from pydantic import BaseModel
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.api.deps import IdPath, SessionDep, SettingsDep, StreamViewer, Viewer
from app.api.feeds import Feeds
from app.api.problems import READ_ERRORS
from app.errors import Conflict, NotFound
from app.models import DispatchEvent, Plan
from app.models.status import PlanStatus
from app.schemas.dispatch import DispatchEventPublic, DispatchPublic
from app.services import dispatches as dispatch_service
from app.services import plans as plan_service
from mission.build import MissionOptions, SortieMission, build_plan
from mission.export import to_qgc_plan, to_wpl
from mission.plan import MissionPlan

router = APIRouter(tags=["dashboard"])

ASSETS = Path(__file__).resolve().parents[1] / "dashboard"
MEDIA = {
    ".html": "text/html",
    ".js": "text/javascript",
    ".css": "text/css",
    ".svg": "image/svg+xml",
    ".json": "application/json",
    ".png": "image/png",
}
FILES = {p.relative_to(ASSETS).as_posix(): p for p in sorted(ASSETS.rglob("*")) if p.suffix in MEDIA}
"""Every file the page may load, by its path under the dashboard folder (`vendor/ol/ol.js`): a fixed set
made at import, so no other file on disk can be named."""
VENDOR_CACHE = "public, max-age=86400"  # vendored files change only with a release
POLL_S = 0.25
KEEPALIVE_S = 15.0


class Basemap(BaseModel):
    """An XYZ raster tile source: its URL template ({z}, {x}, {y}) and the credit its provider asks for."""

    url: str
    attribution: str


class DashboardConfig(BaseModel):
    """What the page needs of the service's settings before sign-in: the map's basemap (null: only the
    bundled world outlines, which need no network)."""

    basemap: Basemap | None


class Me(BaseModel):
    """The key a request was made with: its name and role (the dashboard shows what the role allows)."""

    id: int
    name: str
    role: str


@router.get("/", include_in_schema=False)
def index() -> FileResponse:
    return FileResponse(FILES["index.html"], media_type=MEDIA[".html"], headers={"Cache-Control": "no-cache"})


@router.get("/dashboard/config.json", response_model=DashboardConfig, include_in_schema=False)
def config(settings: SettingsDep) -> DashboardConfig:
    """The map's basemap from `TOWERPATROL_BASEMAP_URL` and `TOWERPATROL_BASEMAP_ATTRIBUTION`; no key is
    needed (the page draws the map before sign-in, and a tile URL is no secret from the browser)."""
    url = settings.basemap_url
    basemap = Basemap(url=url, attribution=settings.basemap_attribution) if url else None
    return DashboardConfig(basemap=basemap)


@router.get("/dashboard/{name:path}", include_in_schema=False)
def asset(name: str) -> FileResponse:
    """One of the dashboard's own files or its vendored libraries (a fixed set: nothing else on disk can
    be named); the vendored ones may be cached for a day."""
    path = FILES.get(name)
    if path is None:
        raise NotFound(f"dashboard asset '{name}' does not exist")
    cache = VENDOR_CACHE if name.startswith("vendor/") else "no-cache"
    return FileResponse(path, media_type=MEDIA[path.suffix], headers={"Cache-Control": cache})


@router.get("/me", response_model=Me, responses=READ_ERRORS)
def me(key: Viewer) -> Me:
    """The name and role of the API key sent."""
    return Me(id=key.id, name=key.name, role=key.role)


def _sse(event: str, data: Any) -> bytes:
    return f"event: {event}\ndata: {json.dumps(data, default=str)}\n\n".encode()


def _read(
    sessions: sessionmaker[Session], dispatch_id: int, after: int
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The dispatch and its events with id > `after`, in one short session."""
    with sessions() as session:
        dispatch = dispatch_service.get_dispatch(session, dispatch_id)
        rows = session.scalars(
            select(DispatchEvent)
            .where(DispatchEvent.dispatch_id == dispatch_id, DispatchEvent.id > after)
            .order_by(DispatchEvent.id)
        ).all()
        return (
            DispatchPublic.model_validate(dispatch).model_dump(mode="json"),
            [DispatchEventPublic.model_validate(r).model_dump(mode="json") for r in rows],
        )


_feeds_made = threading.Lock()


def _feeds(request: Request) -> Feeds:
    """The app's dispatch feeds, made on first use."""
    state = request.app.state
    with _feeds_made:
        if not hasattr(state, "feeds"):
            sessions = state.sessions
            state.feeds = Feeds(lambda dispatch_id, after: _read(sessions, dispatch_id, after), POLL_S)
    feeds: Feeds = state.feeds
    return feeds


@router.get(
    "/dispatches/{dispatch_id}/stream",
    responses=READ_ERRORS | {200: {"content": {"text/event-stream": {}}}},
    tags=["dispatches"],
)
def stream_dispatch(request: Request, _key: StreamViewer, dispatch_id: IdPath) -> StreamingResponse:
    """Server-sent events of a dispatch: `event` for each of its events (all of them from the first),
    `dispatch` whenever its status, state or the vehicle's telemetry changes (about once a second in
    flight); the stream ends once it is done, failed or aborted. It holds no database connection: one
    poller per dispatch reads for all its streams (`app.api.feeds`), the key's check is a session of
    its own."""
    with request.app.state.sessions() as session:  # 404 before the stream starts, in a session closed at once
        dispatch_service.get_dispatch(session, dispatch_id)
    feeds = _feeds(request)

    async def events() -> AsyncIterator[bytes]:
        sent, last_dispatch, version = 0, None, 0
        async with feeds.watch(dispatch_id) as feed:
            while not await request.is_disconnected():
                if not await feed.moved(version, KEEPALIVE_S):
                    yield b": keep-alive\n\n"
                    continue
                version = feed.version
                for e in feed.events[sent:]:
                    yield _sse("event", e)
                sent = len(feed.events)
                if feed.dispatch is not None:
                    seen = tuple(feed.dispatch[k] for k in ("status", "state", "error", "telemetry"))
                    if seen != last_dispatch:
                        last_dispatch = seen
                        yield _sse("dispatch", feed.dispatch)
                if feed.ended:
                    return

    return StreamingResponse(
        events(),
        media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )


MISSION_FILES: dict[int | str, dict[str, Any]] = {
    200: {
        "description": "the mission file: JSON for format=plan, text for format=wpl",
        "content": {
            "application/json": {"schema": {"type": "object"}},
            "text/plain": {"schema": {"type": "string"}},
        },
    }
}


MissionFormat = Annotated[Literal["plan", "wpl"], Query(description="plan (QGroundControl) or wpl (WPL 110)")]


def _missions(plan: Plan) -> tuple[MissionPlan, list[SortieMission]]:
    """A done plan's flyable plan and its missions: the ones a dispatch uploads."""
    flyable = dispatch_service.flyable(plan)
    return flyable, build_plan(flyable, MissionOptions())


def _mission_file(
    plan_id: int, sortie: int, mission: SortieMission, speed_mps: float, format: str
) -> tuple[str, str]:
    """One sortie's mission file: its name and text."""
    if format == "plan":
        return f"plan-{plan_id}-sortie-{sortie}.plan", json.dumps(to_qgc_plan(mission, speed_mps), indent=1)
    return f"plan-{plan_id}-sortie-{sortie}.waypoints", to_wpl(mission)


@router.get("/plans/{plan_id}/missions/{sortie}", responses=READ_ERRORS | MISSION_FILES, tags=["plans"])
def mission_file(
    session: SessionDep,
    _key: Viewer,
    plan_id: IdPath,
    sortie: Annotated[int, PathParam(ge=1, le=100_000)],
    format: MissionFormat = "plan",
) -> Response:
    """One sortie of a done plan as the mission file a dispatch would upload: QGroundControl `.plan` or
    WPL 110 `.waypoints`."""
    flyable, missions = _missions(plan_service.get_plan(session, plan_id))
    if sortie > len(missions):
        raise NotFound(f"plan {plan_id} has {len(missions)} sorties, not {sortie}")
    name, body = _mission_file(plan_id, sortie, missions[sortie - 1], flyable.uav.cruise_speed_mps, format)
    media = "application/json" if format == "plan" else "text/plain"
    return Response(body, media_type=media, headers={"Content-Disposition": f'attachment; filename="{name}"'})


MISSION_ZIP: dict[int | str, dict[str, Any]] = {
    200: {
        "description": "every sortie's mission file, one zip",
        "content": {"application/zip": {"schema": {"type": "string", "format": "binary"}}},
    }
}


@router.get("/plans/{plan_id}/missions.zip", responses=READ_ERRORS | MISSION_ZIP, tags=["plans"])
def mission_zip(
    session: SessionDep, _key: Viewer, plan_id: IdPath, format: MissionFormat = "plan"
) -> Response:
    """Every sortie of a done plan as mission files (`plan-{id}-sortie-{k}.plan` or `.waypoints`, as
    `/plans/{id}/missions/{k}` gives each) in one zip, built in memory: 404 for an unknown plan, 409 for a
    plan not done."""
    plan = plan_service.get_plan(session, plan_id)
    if plan.status != PlanStatus.DONE:
        raise Conflict(f"plan {plan_id} is {plan.status}: only a done plan has mission files")
    flyable, missions = _missions(plan)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for k, mission in enumerate(missions, start=1):
            archive.writestr(*_mission_file(plan_id, k, mission, flyable.uav.cruise_speed_mps, format))
    name = f"plan-{plan_id}-missions-{format}.zip"
    return Response(
        buffer.getvalue(),
        media_type="application/zip",
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )
