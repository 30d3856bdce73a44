"""Lines and towers as the API shows and takes them."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import Field, computed_field

from app.schemas.common import Id, Input, Lat, Lon, Name, NotBool, Output, Page, Patch, Storable

Text = Annotated[str, Field(max_length=500), Storable]
Number = Annotated[int, Field(ge=0, le=1_000_000), NotBool]
Metres = Annotated[float, Field(ge=-500, le=9000), NotBool]
Height = Annotated[float, Field(gt=0, le=500), NotBool]
Seconds = Annotated[float, Field(ge=0, le=86_400), NotBool]
ExternalId = Annotated[str, Field(max_length=100), Storable]
# Where an elevation came from (app/models/terrain.py); None: not recorded (the default 0 m).
ElevationSource = Literal["import", "manual", "dem", "interpolated"]


class LineCreate(Input):
    name: Name
    voltage_kv: Annotated[float, Field(gt=0, le=2000), NotBool] | None = None
    source: Text | None = None
    attribution: Text | None = None


class LineUpdate(Patch):
    nullable = frozenset({"voltage_kv", "source", "attribution"})

    name: Name | None = None
    voltage_kv: Annotated[float, Field(gt=0, le=2000), NotBool] | None = None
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

    line_id: Id
    number: Number
    name: Name | None = None
    external_id: ExternalId | None = None
    lat: Lat
    lon: Lon
    ground_elevation_m: Metres = 0.0
    height_m: Height = 40.0
    inspect_s: Seconds | None = None

    @computed_field  # type: ignore[prop-decorator]
    @property
    def ground_elevation_source(self) -> ElevationSource | None:
        """Where `ground_elevation_m` came from: "manual" when the request gave it (a client never sends
        this field)."""
        return "manual" if "ground_elevation_m" in self.model_fields_set else None


class TowerImported(TowerCreate):
    """A tower read from a tower file (`app.services.tower_import`)."""

    @computed_field  # type: ignore[prop-decorator]
    @property
    def ground_elevation_source(self) -> ElevationSource | None:
        """Marked "import" when the file's row gave `ground_elevation_m`; a terrain import keeps it."""
        return "import" if "ground_elevation_m" in self.model_fields_set else None


class TowerUpdate(Patch):
    """A change; a new `ground_elevation_m` is marked "manual"."""

    nullable = frozenset({"external_id", "inspect_s"})

    number: Number | None = None
    name: Name | None = None
    external_id: ExternalId | None = None
    lat: Lat | None = None
    lon: Lon | None = None
    ground_elevation_m: Metres | None = None
    height_m: Height | None = None
    inspect_s: Seconds | None = None

    def changes(self) -> dict[str, Any]:
        changes = super().changes()
        if "ground_elevation_m" in changes:
            changes["ground_elevation_source"] = "manual"
        return changes


class TowerPublic(Output):
    id: int
    line_id: int
    number: int
    name: str
    external_id: str | None
    lat: float
    lon: float
    ground_elevation_m: float
    ground_elevation_source: ElevationSource | None
    """where `ground_elevation_m` came from: "import" (the tower file), "manual" (a request), "dem" (the
    line's terrain rasters); null: not recorded (the default 0 m)"""
    height_m: float
    inspect_s: float | None


class TowersPublic(Page[TowerPublic]):
    pass


class TowerImport(Output):
    """What a bulk import did."""

    line_id: int
    imported: int
