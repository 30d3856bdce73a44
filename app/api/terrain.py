"""/lines/{id}/terrain: DEM rasters of a line, and ground elevations of its towers and hangars from them."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Query, Response, UploadFile, status

from app.api.deps import Dispatcher, IdPath, PageDep, SessionDep, Viewer
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.schemas.terrain import TerrainImport, TerrainRasterPublic, TerrainRastersPublic
from app.services import terrain as service

router = APIRouter(prefix="/lines", tags=["terrain"])


@router.post(
    "/{line_id}/terrain",
    response_model=TerrainImport,
    status_code=status.HTTP_201_CREATED,
    responses=WRITE_ERRORS,
)
def import_terrain(
    session: SessionDep,
    _key: Dispatcher,
    line_id: IdPath,
    files: Annotated[
        list[UploadFile],
        File(description="one or more rasters: GeoTIFF, or SRTM .hgt named after its tile (N36W119.hgt)"),
    ],
    overwrite: Annotated[
        bool, Query(description="also replace elevations the tower file or a request gave")
    ] = False,
) -> TerrainImport:
    """Store DEM rasters for the line and set its towers' and hangars' ground elevations from them
    (bilinear; the new rasters first where they overlap stored ones; a raster of the same file name is
    replaced). Elevations from the tower file or a request are kept unless `overwrite`. Every tower and
    hangar of the line must lie on the rasters; otherwise, or for a file that is no usable raster, nothing
    is stored and each one at fault is named."""
    uploads = [(f.filename, f.file.read()) for f in files]
    return service.import_terrain(session, line_id, uploads, overwrite)


@router.get("/{line_id}/terrain", response_model=TerrainRastersPublic, responses=READ_ERRORS)
def list_terrain(session: SessionDep, _key: Viewer, line_id: IdPath, page: PageDep) -> TerrainRastersPublic:
    """The line's stored rasters (name, size, CRS, WGS84 footprint), without their bytes."""
    rows, count = service.list_rasters(session, line_id, page.offset, page.limit)
    return TerrainRastersPublic(data=[TerrainRasterPublic.model_validate(r) for r in rows], count=count)


@router.get(
    "/{line_id}/terrain/hillshade",
    response_class=Response,
    responses={
        **READ_ERRORS,
        200: {
            "content": {"image/png": {}},
            "description": "the hillshade; `X-Extent` gives its WGS84 extent: west,south,east,north",
        },
    },
)
def get_hillshade(session: SessionDep, _key: Viewer, line_id: IdPath) -> Response:
    """The line's terrain as a grey PNG lit from the north-west (azimuth 315°, altitude 45°), transparent
    where the rasters have no data, over its towers and hangars with a margin, in WGS84 (EPSG:4326)
    squares, at most 1024 px on the long side; `X-Extent` gives its extent (degrees: west,south,east,north).
    404 when the line has no terrain."""
    made = service.hillshade(session, line_id)
    return Response(
        made.png,
        media_type="image/png",
        headers={"X-Extent": ",".join(f"{v:.7f}" for v in made.extent), "Cache-Control": "no-cache"},
    )
