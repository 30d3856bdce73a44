"""Terrain of a line: DEM rasters imported into the database (replicas share no disk) and the ground
elevations of the line's towers and hangars sampled from them (`app.dem`).

An import adds its rasters to those the line has (one of the same file name is replaced), and samples
every tower and hangar of the line from all of them, the new ones first. Elevations given by the tower
file or a request ("import", "manual") are kept unless `overwrite`; the others become "dem". Every raster
is checked, and every tower and hangar must lie on one, before anything is written: otherwise the import
is refused, naming each file or tower at fault, and nothing changes.

rasterio (GDAL) takes a while to import, so `app.dem` is imported when terrain is used: the CLI, which
imports the API, starts without paying for it."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session, undefer

from app.errors import InvalidInput, NotFound
from app.models import Hangar, TerrainRaster
from app.models.terrain import KEPT_SOURCES
from app.schemas.common import storable
from app.schemas.terrain import TerrainImport, TerrainRasterPublic
from app.services import crud, lines
from mission.checks import Limits
from planner import parse_instance

if TYPE_CHECKING:
    from app.dem import Dem, Raster

MAX_NAME = 255
# The range the tower and hangar schemas accept; a raster giving more is not elevations in metres.
LOWEST_M, HIGHEST_M = -500.0, 9000.0


def _name(raw: str | None, k: int) -> str:
    """A file's own name (a client may send a path), or `raster-K` when it has none."""
    name = (raw or "").replace("\\", "/").rsplit("/", 1)[-1].strip()
    return name or f"raster-{k + 1}"


def _refuse(problems: list[str], detail: str | None = None) -> InvalidInput:
    """One refusal naming every problem (the first five in its detail, up to 50 in its `errors`)."""
    if detail is None:
        detail = problems[0]
        if len(problems) > 1:
            detail = f"{len(problems)} problems: " + "; ".join(problems[:5])
            detail += f"; and {len(problems) - 5} more" if len(problems) > 5 else ""
    return InvalidInput(detail, "files", problems[:50])


def _refuse_points(found: list[tuple[str, str]]) -> InvalidInput:
    """A refusal for towers and hangars `(who, why)`: each named in `errors`; in the detail, those with
    the same why are said once (all off the rasters, say)."""
    groups: dict[str, list[str]] = {}
    for who, why in found:
        groups.setdefault(why, []).append(who)
    parts = []
    for why, whos in groups.items():
        part = f"{whos[0]} {why}"
        if len(whos) > 1:
            others = ", ".join(whos[1:5]) + (f" and {len(whos) - 5} more" if len(whos) > 5 else "")
            part += f"; so {'is' if len(whos) == 2 else 'are'} {others}"
        parts.append(part)
    prefix = f"{len(found)} towers or hangars: " if len(found) > 1 else ""
    return _refuse([f"{who} {why}" for who, why in found], prefix + "; ".join(parts[:3]))


def _read_all(files: Sequence[tuple[str | None, bytes]]) -> list[tuple[Raster, bytes]]:
    """Every file as a raster with its bytes, or `InvalidInput` naming each one that is no usable DEM."""
    from app.dem import DemError, read_raster

    if not files:
        raise InvalidInput("files: give at least one raster file (GeoTIFF or SRTM .hgt)", "files")
    problems: list[str] = []
    rasters: list[tuple[Raster, bytes]] = []
    seen: set[str] = set()
    for k, (raw_name, data) in enumerate(files):
        name = _name(raw_name, k)
        try:
            storable(name)
        except ValueError as exc:
            problems.append(f"file {k + 1}: its name {exc}")
            continue
        if len(name) > MAX_NAME:
            problems.append(f"{name[:40]}…: a file name of at most {MAX_NAME} characters")
        elif name in seen:
            problems.append(f"{name}: given twice")
        elif not data:
            problems.append(f"{name}: the file is empty")
        else:
            try:
                rasters.append((read_raster(name, data), data))
            except DemError as exc:
                problems.append(str(exc))
        seen.add(name)
    if problems:
        raise _refuse(problems)
    return rasters


def _stored(session: Session, line_id: int) -> list[TerrainRaster]:
    """The line's rasters with their bytes, newest first (the order in which they are consulted)."""
    stmt = (
        select(TerrainRaster)
        .where(TerrainRaster.line_id == line_id)
        .options(undefer(TerrainRaster.data))
        .order_by(TerrainRaster.id.desc())
    )
    return list(session.scalars(stmt))


def _decode(rows: Sequence[TerrainRaster]) -> list[Raster]:
    from app.dem import DemError, read_raster

    try:
        return [read_raster(r.name, r.data) for r in rows]
    except DemError as exc:
        raise InvalidInput(f"a stored raster of the line cannot be read any more: {exc}", "files") from None


def line_dem(session: Session, line_id: int) -> Dem | None:
    """The line's DEM (its stored rasters, newest first), or None when it has none: for sampling ground
    elevations and profiles when building missions and planner instances."""
    from app.dem import Dem

    rows = _stored(session, line_id)
    return Dem(_decode(rows)) if rows else None


def survey_instance(session: Session, line_id: int, data: dict[str, Any]) -> dict[str, Any]:
    """The planner instance `data` of a line with its legs surveyed over the line's DEM
    (`mission.terrain.survey`, with the clearance and height limit the mission check keeps), so the
    planner raises the legs over ridges and flies none it cannot clear; `data` itself where the line has
    no DEM or the instance flies flat."""
    from mission.terrain import survey

    dem = line_dem(session, line_id)
    if dem is None or "flight" not in data:
        return data
    instance = parse_instance(data)
    lat_lon = np.array([[p["lat"], p["lon"]] for p in (*data["towers"], *data["hangars"])], dtype=float)
    limits = Limits()
    legs = survey(
        instance, lat_lon, dem, clearance_m=limits.terrain_clearance_m, max_height_m=limits.max_height_m
    )
    return {**data, "terrain": {"legs": legs}}


def list_rasters(
    session: Session, line_id: int, offset: int, limit: int
) -> tuple[Sequence[TerrainRaster], int]:
    """The line's stored rasters, oldest first, without their bytes."""
    lines.get_line(session, line_id)
    stmt = select(TerrainRaster).where(TerrainRaster.line_id == line_id).order_by(TerrainRaster.id)
    return crud.page(session, stmt, offset, limit)


def import_terrain(
    session: Session, line_id: int, files: Sequence[tuple[str | None, bytes]], overwrite: bool = False
) -> TerrainImport:
    """Store the rasters `(file name, bytes)` for the line and set its towers' and hangars' elevations
    from them (see the module's docstring); one transaction, written only when all of it holds."""
    from app.dem import Dem, DemError

    line = lines.get_line(session, line_id)
    new = _read_all(files)
    new_names = {r.name for r, _ in new}
    stored = _stored(session, line.id)
    replaced = [r for r in stored if r.name in new_names]
    kept_rows = [r for r in stored if r.name not in new_names]
    dem = Dem([r for r, _ in new] + _decode(kept_rows))

    towers = list(lines.line_towers(session, line.id))
    hangars = list(session.scalars(select(Hangar).where(Hangar.line_id == line.id).order_by(Hangar.id)))
    labels = [f"tower {t.number}" + (f" '{t.name}'" if t.name != str(t.number) else "") for t in towers]
    labels += [f"hangar '{h.name}'" for h in hangars]
    lat = np.array([t.lat for t in towers] + [h.lat for h in hangars], float)
    lon = np.array([t.lon for t in towers] + [h.lon for h in hangars], float)
    try:
        ground = dem.elevations(lat, lon)
    except DemError as exc:
        raise _refuse_points(
            [(f"{labels[k]} ({lat[k]:.6f}, {lon[k]:.6f})", why) for k, why in exc.problems]
        ) from None
    odd = np.flatnonzero((ground < LOWEST_M) | (ground > HIGHEST_M)).tolist()
    if odd:
        raise _refuse_points(
            [
                (
                    f"{labels[k]} ({lat[k]:.6f}, {lon[k]:.6f})",
                    f"has {ground[k]:.0f} m in the rasters, outside {LOWEST_M:.0f}..{HIGHEST_M:.0f} m "
                    "(are they ground elevations in metres?)",
                )
                for k in odd
            ]
        )

    for row in replaced:
        session.delete(row)
    session.flush()
    rows = [
        TerrainRaster(
            line_id=line.id,
            name=r.name,
            data=data,
            size_bytes=len(data),
            crs=r.crs_string,
            west=r.bounds[0],
            south=r.bounds[1],
            east=r.bounds[2],
            north=r.bounds[3],
        )
        for r, data in new
    ]
    session.add_all(rows)
    elevation = [round(float(v), 2) for v in ground]
    towers_updated = hangars_updated = 0
    for t, z in zip(towers, elevation[: len(towers)], strict=True):
        if overwrite or t.ground_elevation_source not in KEPT_SOURCES:
            t.ground_elevation_m, t.ground_elevation_source = z, "dem"
            towers_updated += 1
    for h, z in zip(hangars, elevation[len(towers) :], strict=True):
        if overwrite or h.elevation_source not in KEPT_SOURCES:
            h.elevation_m, h.elevation_source = z, "dem"
            hangars_updated += 1
    crud.flush(session, f"the terrain of line {line.id} could not be stored (imported at the same time?)")
    return TerrainImport(
        line_id=line.id,
        rasters=[TerrainRasterPublic.model_validate(r) for r in rows],
        towers_updated=towers_updated,
        towers_kept=len(towers) - towers_updated,
        hangars_updated=hangars_updated,
        hangars_kept=len(hangars) - hangars_updated,
        min_elevation_m=min(elevation) if elevation else None,
        max_elevation_m=max(elevation) if elevation else None,
    )


# The hillshade's margin round the line's towers and hangars: this share of the box's larger side, and
# at least this many degrees (about 1 km).
HILLSHADE_MARGIN, HILLSHADE_MIN_MARGIN_DEG = 0.25, 0.01
HILLSHADE_CACHED = 16
_hillshades: OrderedDict[tuple[object, ...], Hillshade] = OrderedDict()
_hillshades_lock = threading.Lock()


@dataclass(frozen=True)
class Hillshade:
    """A PNG of the line's terrain lit from the north-west and its WGS84 extent (west, south, east,
    north)."""

    png: bytes
    extent: tuple[float, float, float, float]


def _hillshade_box(
    session: Session, line_id: int, rows: Sequence[TerrainRaster]
) -> tuple[float, float, float, float]:
    """The box of the line's towers and hangars with a margin, or of its rasters when it has neither."""
    towers = list(lines.line_towers(session, line_id))
    hangars = session.scalars(select(Hangar).where(Hangar.line_id == line_id))
    points = [(t.lon, t.lat) for t in towers] + [(h.lon, h.lat) for h in hangars]
    if not points:
        return (
            max(min(r.west for r in rows), -180.0),
            max(min(r.south for r in rows), -90.0),
            min(max(r.east for r in rows), 180.0),
            min(max(r.north for r in rows), 90.0),
        )
    lon, lat = [p[0] for p in points], [p[1] for p in points]
    margin = max(HILLSHADE_MARGIN * max(max(lon) - min(lon), max(lat) - min(lat)), HILLSHADE_MIN_MARGIN_DEG)
    return (
        max(min(lon) - margin, -180.0),
        max(min(lat) - margin, -90.0),
        min(max(lon) + margin, 180.0),
        min(max(lat) + margin, 90.0),
    )


def hillshade(session: Session, line_id: int) -> Hillshade:
    """The hillshade of the line's terrain over its towers and hangars (with a margin), at most
    `app.dem.HILLSHADE_MAX_PX` on its long side; `NotFound` naming the line when it has no rasters.
    Kept in memory for the same rasters and box (a few lines' worth), as it takes a while to make."""
    from app.dem import hillshade_grid, png, shade, warped

    line = lines.get_line(session, line_id)
    stmt = select(TerrainRaster).where(TerrainRaster.line_id == line.id).order_by(TerrainRaster.id.desc())
    rows = list(session.scalars(stmt))
    if not rows:
        raise NotFound(
            f"line {line.id} ('{line.name}') has no terrain: import a DEM with POST /lines/{line.id}/terrain"
        )
    box = _hillshade_box(session, line.id, rows)
    key = (line.id, box, *((r.id, r.size_bytes, r.created_at) for r in rows))
    with _hillshades_lock:
        if key in _hillshades:
            _hillshades.move_to_end(key)
            return _hillshades[key]
    rasters = _decode(_stored(session, line.id))
    transform, width, height, extent = hillshade_grid(rasters, box)
    made = Hillshade(png(shade(warped(rasters, transform, width, height), transform)), extent)
    with _hillshades_lock:
        _hillshades[key] = made
        while len(_hillshades) > HILLSHADE_CACHED:
            _hillshades.popitem(last=False)
    return made
