"""Hangars as the API shows and takes them."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from app.schemas.common import Id, Input, Lat, Lon, Name, Output, Page, Patch

HangarStatus = Literal["active", "maintenance", "offline"]
Elevation = Annotated[float, Field(ge=-500, le=9000)]
BatterySets = Annotated[int, Field(ge=1, le=1000)]


class HangarCreate(Input):
    name: Name
    line_id: Id | None = None
    lat: Lat
    lon: Lon
    elevation_m: Elevation = 0.0
    battery_sets: BatterySets = 4
    landing_target: bool = False
    """A precision-landing marker or beacon on the pad."""
    status: HangarStatus = "active"


class HangarUpdate(Patch):
    nullable = frozenset({"line_id"})

    name: Name | None = None
    line_id: Id | None = None
    lat: Lat | None = None
    lon: Lon | None = None
    elevation_m: Elevation | None = None
    battery_sets: BatterySets | None = None
    landing_target: bool | None = None
    status: HangarStatus | None = None


class HangarPublic(Output):
    id: int
    name: str
    line_id: int | None
    lat: float
    lon: float
    elevation_m: float
    battery_sets: int
    landing_target: bool
    status: str


class HangarsPublic(Page[HangarPublic]):
    pass
