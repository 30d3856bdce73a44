"""Terrain rasters (DEMs) of a line and what an import of them did, as the API shows them."""

from __future__ import annotations

from datetime import datetime

from app.schemas.common import Output, Page


class TerrainRasterPublic(Output):
    """A stored raster, without its bytes; `west`…`north`: its footprint in WGS84 degrees."""

    id: int
    line_id: int
    name: str
    size_bytes: int
    crs: str
    west: float
    south: float
    east: float
    north: float
    created_at: datetime


class TerrainRastersPublic(Page[TerrainRasterPublic]):
    pass


class TerrainImport(Output):
    """What a terrain import did: the rasters it stored, the elevations it set and those it kept (given
    by the tower file or a request), and the range of the ground under the line's towers and hangars."""

    line_id: int
    rasters: list[TerrainRasterPublic]
    towers_updated: int
    towers_kept: int
    hangars_updated: int
    hangars_kept: int
    min_elevation_m: float | None
    """the lowest ground the rasters give at the line's towers and hangars (kept ones included)"""
    max_elevation_m: float | None
    """the highest"""
