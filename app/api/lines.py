"""/lines: lines, their GeoJSON, and bulk import of their towers from CSV or GeoJSON."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Query, UploadFile, status

from app.api.deps import Dispatcher, IdPath, PageDep, Planner, SessionDep, Viewer
from app.api.filters import NameFilter
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.schemas.common import GeoJSON
from app.schemas.line import LineCreate, LinePublic, LinesPublic, LineUpdate, TowerImport
from app.schemas.plan import RouteEvaluate
from app.services import geojson, tower_import
from app.services import lines as service
from app.services import plans as plan_service

router = APIRouter(prefix="/lines", tags=["lines"])


def _public(line: object, count: int) -> LinePublic:
    return LinePublic.model_validate(line).model_copy(update={"tower_count": count})


@router.get("", response_model=LinesPublic, responses=READ_ERRORS)
def list_lines(session: SessionDep, _key: Viewer, page: PageDep, name: NameFilter = None) -> LinesPublic:
    """Lines, filtered by a part of their name."""
    rows, count = service.list_lines(session, page.offset, page.limit, name)
    counts = service.tower_counts(session, [r.id for r in rows])
    return LinesPublic(data=[_public(r, counts.get(r.id, 0)) for r in rows], count=count)


@router.post("", response_model=LinePublic, status_code=status.HTTP_201_CREATED, responses=WRITE_ERRORS)
def create_line(session: SessionDep, _key: Dispatcher, body: LineCreate) -> LinePublic:
    return _public(service.create_line(session, body), 0)


@router.get("/{line_id}", response_model=LinePublic, responses=READ_ERRORS)
def get_line(session: SessionDep, _key: Viewer, line_id: IdPath) -> LinePublic:
    line = service.get_line(session, line_id)
    return _public(line, service.tower_counts(session, [line_id]).get(line_id, 0))


@router.patch("/{line_id}", response_model=LinePublic, responses=WRITE_ERRORS)
def update_line(session: SessionDep, _key: Dispatcher, line_id: IdPath, body: LineUpdate) -> LinePublic:
    line = service.update_line(session, line_id, body)
    return _public(line, service.tower_counts(session, [line_id]).get(line_id, 0))


@router.delete("/{line_id}", status_code=status.HTTP_204_NO_CONTENT, responses=WRITE_ERRORS)
def delete_line(session: SessionDep, _key: Dispatcher, line_id: IdPath) -> None:
    """Delete a line with its towers, their risk data and its plans."""
    service.delete_line(session, line_id)


@router.get("/{line_id}/geojson", response_model=GeoJSON, responses=READ_ERRORS)
def line_geojson(session: SessionDep, _key: Viewer, line_id: IdPath) -> dict[str, object]:
    """The line, its towers (with their latest risk) and its hangars as a GeoJSON FeatureCollection."""
    return geojson.line_geojson(session, line_id)


@router.post(
    "/{line_id}/towers/import",
    response_model=TowerImport,
    status_code=status.HTTP_201_CREATED,
    responses=WRITE_ERRORS,
)
def import_towers(
    session: SessionDep,
    _key: Dispatcher,
    line_id: IdPath,
    file: Annotated[
        UploadFile, File(description="towers as CSV (lat, lon, …) or a GeoJSON FeatureCollection")
    ],
    format: Annotated[
        tower_import.ImportFormat | None, Query(description="default: from the file name")
    ] = None,
) -> TowerImport:
    """Add many towers to a line in one transaction; every bad row is named in the answer."""
    line = service.get_line(session, line_id)
    fmt = format or tower_import.guess_format(file.filename, file.content_type)
    numbers = [t.number for t in service.line_towers(session, line.id)]
    towers = tower_import.parse_towers(file.file.read(), fmt, line.id, max(numbers, default=-1) + 1)
    return TowerImport(line_id=line.id, imported=service.add_towers(session, line.id, towers))


@router.post("/{line_id}/evaluate", responses=WRITE_ERRORS)
def evaluate_route(
    session: SessionDep, _key: Planner, line_id: IdPath, body: RouteEvaluate
) -> dict[str, object]:
    """Score any route against the line's towers, hangars and latest risk: sorties, energy and reserve,
    departures, distance, both risk terms, the objective, and every broken rule."""
    return plan_service.evaluate_route(session, line_id, body)
