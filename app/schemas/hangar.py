"""Hangars as the API shows and takes them."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, computed_field

from app.schemas.common import Id, Input, Lat, Lon, Name, NotBool, Output, Page, Patch
from app.schemas.line import ElevationSource

HangarStatus = Literal["active", "maintenance", "offline"]
Elevation = Annotated[float, Field(ge=-500, le=9000), NotBool]
BatterySets = Annotated[int, Field(ge=1, le=1000), NotBool]
Recharge = Annotated[float, Field(gt=0, le=86_400), NotBool]
"""Seconds to charge one drained pack."""
Pads = Annotated[int, Field(ge=1, le=20), NotBool]


class HangarCreate(Input):
    name: Name
    line_id: Id | None = None
    lat: Lat
    lon: Lon
    elevation_m: Elevation = 0.0
    battery_sets: BatterySets = 4
    recharge_s: Recharge | None = None
    """Seconds to charge a drained pack (None: packs are not charged within a plan)."""
    pads: Pads = 1
    """Vehicles the hangar holds on the ground at once."""
    landing_target: bool = False
    """A precision-landing marker or beacon on the pad."""
    status: HangarStatus = "active"

    @computed_field  # type: ignore[prop-decorator]
    @property
    def elevation_source(self) -> ElevationSource | None:
        """Where `elevation_m` came from: "manual" when the request gave it (a client never sends this
        field)."""
        return "manual" if "elevation_m" in self.model_fields_set else None


class HangarUpdate(Patch):
    """A change; a new `elevation_m` is marked "manual"."""

    nullable = frozenset({"line_id", "recharge_s"})

    name: Name | None = None
    line_id: Id | None = None
    lat: Lat | None = None
    lon: Lon | None = None
    elevation_m: Elevation | None = None
    battery_sets: BatterySets | None = None
    recharge_s: Recharge | None = None
    pads: Pads | None = None
    landing_target: bool | None = None
    status: HangarStatus | None = None

    def changes(self) -> dict[str, Any]:
        changes = super().changes()
        if "elevation_m" in changes:
            changes["elevation_source"] = "manual"
        return changes


class HangarPublic(Output):
    id: int
    name: str
    line_id: int | None
    lat: float
    lon: float
    elevation_m: float
    elevation_source: ElevationSource | None
    """where `elevation_m` came from: "manual" (a request), "dem" (the line's terrain rasters),
    "interpolated" (from the nearest towers' elevations); null: not recorded (the default 0 m)"""
    battery_sets: int
    recharge_s: float | None
    pads: int
    landing_target: bool
    status: str


class HangarsPublic(Page[HangarPublic]):
    pass
