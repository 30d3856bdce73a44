"""Terrain rasters (DEMs) imported for a line, stored in the database itself: the service runs on several
replicas with no shared disk, and every replica must sample the same ground."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import Float, ForeignKey, Integer, LargeBinary, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base, UTCDateTime, utcnow

# Where an elevation came from (`towers.ground_elevation_source`, `hangars.elevation_source`); NULL: none
# recorded (the default 0 m, or a value set before sources were recorded).
ELEVATION_SOURCES = (
    "import",  # the tower file's own column (CSV `ground_elevation_m`, a GeoJSON Point's third coordinate)
    "manual",  # given in a create or update request
    "dem",  # sampled from the line's terrain rasters
    "interpolated",  # inverse-distance from the nearest towers' elevations (the demo's sited hangars)
)
# A terrain import leaves these alone unless told to overwrite them.
KEPT_SOURCES = frozenset({"import", "manual"})


class TerrainRaster(Base):
    """One raster file as imported (`data`, its bytes; deferred, so listing does not load them); `crs` as
    the raster gives it; `west`…`north` its footprint in WGS84 degrees. A line has one raster of a name."""

    __tablename__ = "terrain_rasters"
    __table_args__ = (UniqueConstraint("line_id", "name"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    line_id: Mapped[int] = mapped_column(ForeignKey("lines.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(255))
    data: Mapped[bytes] = mapped_column(LargeBinary, deferred=True)
    size_bytes: Mapped[int] = mapped_column(Integer)
    crs: Mapped[str] = mapped_column(Text)
    west: Mapped[float] = mapped_column(Float)
    south: Mapped[float] = mapped_column(Float)
    east: Mapped[float] = mapped_column(Float)
    north: Mapped[float] = mapped_column(Float)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
