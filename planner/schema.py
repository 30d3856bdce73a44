"""The planner instance contract (JSON in DESIGN.md): parse, validate with messages that name the item.

`parse_instance` takes the decoded JSON, `read_instance` a file path; both return a `model.Instance` or
raise `InstanceError` listing every problem found, each naming the tower, hangar or field at fault. They
check structure only; `planner.bounds.infeasibility` says when the UAV cannot serve the towers at all.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import ErrorDetails

from planner.geo import centroid, to_local
from planner.model import UAV, UNLIMITED_DEPARTURES, Instance

DEFAULT_INSPECT_S = 360.0


class InstanceError(ValueError):
    """An instance that breaks the contract; `problems` holds one message per offending item."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("invalid instance: " + "; ".join(problems))


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=False)


class _Point(_Strict):
    id: str = Field(min_length=1)
    x: float | None = None
    y: float | None = None
    lat: float | None = Field(default=None, ge=-90, le=90)
    lon: float | None = Field(default=None, ge=-180, le=180)


class TowerIn(_Point):
    risk: float = Field(gt=0, le=1)
    inspect_s: float = Field(default=DEFAULT_INSPECT_S, ge=0)


class HangarIn(_Point):
    max_departures: int | None = Field(default=None, ge=1)


class UAVIn(_Strict):
    cruise_speed_mps: float = Field(gt=0)
    endurance_s: float = Field(gt=0)
    reserve_fraction: float = Field(ge=0, lt=1)
    takeoff_s: float = Field(default=0.0, ge=0)
    landing_s: float = Field(default=0.0, ge=0)
    max_towers_per_sortie: int | None = Field(default=None, ge=1)


class InstanceIn(_Strict):
    name: str = "instance"
    crs: Literal["local", "wgs84"] = "local"
    towers: list[TowerIn] = Field(min_length=1)
    hangars: list[HangarIn] = Field(min_length=1)
    uav: UAVIn
    start_hangar: str

    @model_validator(mode="after")
    def _coordinates_match_crs(self) -> InstanceIn:
        problems: list[str] = []
        want, other = (("x", "y"), ("lat", "lon")) if self.crs == "local" else (("lat", "lon"), ("x", "y"))
        for kind, items in (("tower", self.towers), ("hangar", self.hangars)):
            for item in items:
                missing = [k for k in want if getattr(item, k) is None]
                extra = [k for k in other if getattr(item, k) is not None]
                if missing:
                    problems.append(f"{kind} '{item.id}': missing {', '.join(missing)} (crs is {self.crs})")
                if extra:
                    problems.append(f"{kind} '{item.id}': {', '.join(extra)} not allowed with crs {self.crs}")
        for kind, items in (("tower", self.towers), ("hangar", self.hangars)):
            seen: set[str] = set()
            for item in items:
                if item.id in seen:
                    problems.append(f"{kind} '{item.id}': duplicate id")
                seen.add(item.id)
        shared = {t.id for t in self.towers} & {h.id for h in self.hangars}
        problems += [f"id '{i}' is used by a tower and a hangar" for i in sorted(shared)]
        if self.start_hangar not in {h.id for h in self.hangars}:
            problems.append(f"start_hangar '{self.start_hangar}' is not a hangar of this instance")
        if problems:
            raise ValueError("; ".join(problems))
        return self


def _describe(error: ErrorDetails, data: Any) -> str:
    """One pydantic error as a message naming the tower or hangar by id where there is one."""
    loc = list(error["loc"])
    where = ".".join(str(p) for p in loc)
    if len(loc) >= 2 and loc[0] in ("towers", "hangars") and isinstance(loc[1], int):
        kind = "tower" if loc[0] == "towers" else "hangar"
        try:
            ident = data[loc[0]][loc[1]].get("id")
        except (AttributeError, IndexError, KeyError, TypeError):
            ident = None
        label = f"{kind} '{ident}'" if ident is not None else f"{kind} #{loc[1]}"
        field = ".".join(str(p) for p in loc[2:]) or "item"
        return f"{label}: {field}: {error['msg']}"
    msg = error["msg"].removeprefix("Value error, ")
    return f"{where}: {msg}" if where else msg


def parse_instance(data: Any) -> Instance:
    """Validate decoded instance JSON and build the `Instance`; raises `InstanceError`.

    Only the structure is checked: whether the UAV can serve the towers is `planner.bounds.infeasibility`."""
    try:
        spec = InstanceIn.model_validate(data)
    except ValidationError as exc:
        raise InstanceError([_describe(e, data) for e in exc.errors()]) from None
    points = [*spec.towers, *spec.hangars]
    origin = None
    if spec.crs == "local":
        xy = np.array([[p.x, p.y] for p in points], dtype=float)
    else:
        lat = np.array([p.lat for p in points], dtype=float)
        lon = np.array([p.lon for p in points], dtype=float)
        origin = centroid(lat, lon)
        xy = to_local(lat, lon, origin)
    u = spec.uav
    return Instance(
        name=spec.name,
        tower_ids=tuple(t.id for t in spec.towers),
        hangar_ids=tuple(h.id for h in spec.hangars),
        xy=xy,
        risk=np.array([t.risk for t in spec.towers], dtype=float),
        inspect_s=np.array([t.inspect_s for t in spec.towers], dtype=float),
        max_departures=np.array(
            [h.max_departures or UNLIMITED_DEPARTURES for h in spec.hangars], dtype=np.int64
        ),
        uav=UAV(
            cruise_speed_mps=u.cruise_speed_mps,
            endurance_s=u.endurance_s,
            reserve_fraction=u.reserve_fraction,
            takeoff_s=u.takeoff_s,
            landing_s=u.landing_s,
            max_towers_per_sortie=u.max_towers_per_sortie,
        ),
        start=[h.id for h in spec.hangars].index(spec.start_hangar),
        crs=spec.crs,
        origin_lat_lon=origin,
    )


def read_instance(path: str | Path) -> Instance:
    """Read an instance JSON file; a file that is not JSON is an `InstanceError` naming the file."""
    text = Path(path).read_text(encoding="utf-8")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InstanceError([f"{path}: not valid JSON: {exc}"]) from None
    return parse_instance(data)


def uav_to_dict(uav: UAV) -> dict[str, Any]:
    """The contract's `uav` object, leaving out optional fields at their defaults."""
    out: dict[str, Any] = {
        "cruise_speed_mps": uav.cruise_speed_mps,
        "endurance_s": uav.endurance_s,
        "reserve_fraction": uav.reserve_fraction,
    }
    if uav.takeoff_s:
        out["takeoff_s"] = uav.takeoff_s
    if uav.landing_s:
        out["landing_s"] = uav.landing_s
    if uav.max_towers_per_sortie is not None:
        out["max_towers_per_sortie"] = uav.max_towers_per_sortie
    return out


def instance_to_dict(instance: Instance) -> dict[str, Any]:
    """The JSON contract form of an instance (local coordinates), e.g. to write a sited instance."""
    n = instance.num_towers
    uav_out = uav_to_dict(instance.uav)
    hangars = []
    for j, hid in enumerate(instance.hangar_ids):
        h: dict[str, Any] = {"id": hid, "x": float(instance.xy[n + j, 0]), "y": float(instance.xy[n + j, 1])}
        if instance.max_departures[j] < UNLIMITED_DEPARTURES:
            h["max_departures"] = int(instance.max_departures[j])
        hangars.append(h)
    return {
        "name": instance.name,
        "crs": "local",
        "towers": [
            {
                "id": tid,
                "x": float(instance.xy[i, 0]),
                "y": float(instance.xy[i, 1]),
                "risk": float(instance.risk[i]),
                "inspect_s": float(instance.inspect_s[i]),
            }
            for i, tid in enumerate(instance.tower_ids)
        ],
        "hangars": hangars,
        "uav": uav_out,
        "start_hangar": instance.hangar_ids[instance.start],
    }
