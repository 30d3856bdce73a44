"""/lines/{id}/terrain: DEM rasters of a line, and ground elevations of its towers and hangars from them."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Query, UploadFile, status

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
