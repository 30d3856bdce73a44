"""`towerpatrol terrain import`: DEM rasters into a line's terrain, setting its towers' and hangars' ground
elevations, against the configured database (no request size limit, unlike the API).

rasterio (GDAL) takes a while to import, so it is imported when the command runs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.cli.db import migrated_engine
from app.cli.exits import fail
from app.db import session_factory
from app.errors import DomainError
from app.models import Line
from app.settings import Settings

group = typer.Typer(help="Terrain: DEM rasters (GeoTIFF, SRTM .hgt) for a line's ground elevations.")


def _line_id(session: Session, line: str) -> int:
    """The line named `line`, or of that id when it is a number and no line has that name."""
    found = session.scalar(select(Line.id).where(Line.name == line))
    if found is None and line.isdigit():
        found = session.scalar(select(Line.id).where(Line.id == int(line)))
    if found is None:
        raise fail(f"--line: no line named or numbered '{line}' (GET /lines lists them)")
    return found


@group.command("import")
def import_cmd(
    files: Annotated[
        list[Path],
        typer.Argument(
            help="rasters: GeoTIFF, or SRTM .hgt named after its tile", exists=True, dir_okay=False
        ),
    ],
    line: Annotated[str, typer.Option("--line", help="the line's name or id")],
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="also replace elevations the tower file or a request gave")
    ] = False,
) -> None:
    """Store the rasters for the line and set its towers' and hangars' elevations from them; nothing is
    written when a file is no usable raster or a tower or hangar lies off the rasters (exit 2)."""
    from app.services import terrain

    engine = migrated_engine(Settings().database_url)
    try:
        with session_factory(engine).begin() as session:
            line_id = _line_id(session, line)
            uploads = [(path.name, path.read_bytes()) for path in files]
            try:
                done = terrain.import_terrain(session, line_id, uploads, overwrite)
            except DomainError as exc:
                raise fail(exc.detail) from None
    finally:
        engine.dispose()
    names = ", ".join(r.name for r in done.rasters)
    typer.echo(f"line {done.line_id}: stored {len(done.rasters)} raster(s) ({names})")
    typer.echo(
        f"  towers: {done.towers_updated} set from the DEM, {done.towers_kept} kept; "
        f"hangars: {done.hangars_updated} set, {done.hangars_kept} kept"
    )
    if done.min_elevation_m is not None:
        typer.echo(f"  ground {done.min_elevation_m:.1f} to {done.max_elevation_m:.1f} m")


def register(cli: typer.Typer) -> None:
    cli.add_typer(group, name="terrain")
