"""Lines and towers as the API shows and takes them."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from pydantic import Field

from app.schemas.common import Input, Lat, Lon, Name, Output, Page, Patch, Storable

Text = Annotated[str, Field(max_length=500), Storable]
Number = Annotated[int, Field(ge=0, le=1_000_000)]
Metres = Annotated[float, Field(ge=-500, le=9000)]
Height = Annotated[float, Field(gt=0, le=500)]
Seconds = Annotated[float, Field(ge=0, le=86_400)]
ExternalId = Annotated[str, Field(max_length=100), Storable]


class LineCreate(Input):
    name: Name
    voltage_kv: Annotated[float, Field(gt=0, le=2000)] | None = None
    source: Text | None = None
    attribution: Text | None = None


class LineUpdate(Patch):
    nullable = frozenset({"voltage_kv", "source", "attribution"})

    name: Name | None = None
    voltage_kv: Annotated[float, Field(gt=0, le=2000)] | None = None
    source: Text | None = None
    attribution: Text | None = None


class LinePublic(Output):
    id: int
    name: str
    voltage_kv: float | None
    source: str | None
    attribution: str | None
    created_at: datetime
    tower_count: int = 0


class LinesPublic(Page[LinePublic]):
    pass


class TowerCreate(Input):
    """A tower; heights default to a 40 m tower on ground at 0 m when the source gives none."""

    line_id: Annotated[int, Field(ge=1, le=2**31 - 1)]
    number: Number
    name: Name | None = None
    external_id: ExternalId | None = None
    lat: Lat
    lon: Lon
    ground_elevation_m: Metres = 0.0
    height_m: Height = 40.0
    inspect_s: Seconds | None = None


class TowerUpdate(Patch):
    nullable = frozenset({"external_id", "inspect_s"})

    number: Number | None = None
    name: Name | None = None
    external_id: ExternalId | None = None
    lat: Lat | None = None
    lon: Lon | None = None
    ground_elevation_m: Metres | None = None
    height_m: Height | None = None
    inspect_s: Seconds | None = None


class TowerPublic(Output):
    id: int
    line_id: int
    number: int
    name: str
    external_id: str | None
    lat: float
    lon: float
    ground_elevation_m: float
    height_m: float
    inspect_s: float | None


class TowersPublic(Page[TowerPublic]):
    pass


class TowerImport(Output):
    """What a bulk import did."""

    line_id: int
    imported: int
