"""The planner instance contract (JSON in DESIGN.md): parse, validate with messages that name the item.

`parse_instance` takes the decoded JSON, `read_instance` a file path; both return a `model.Instance` or
raise `InstanceError` listing every problem found, each naming the tower, hangar or field at fault. They
check structure only; `planner.bounds.infeasibility` says when the UAV cannot serve the towers at all.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import ErrorDetails

from planner.flight import Flight
from planner.geo import centroid, to_local
from planner.model import UAV, UNLIMITED_DEPARTURES, Instance
from planner.terrain import TerrainLegs, Via, leg_key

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
    ground_elevation_m: float = Field(default=0.0, ge=-500, le=9000)
    height_m: float = Field(default=0.0, ge=0, le=500)


class HangarIn(_Point):
    max_departures: int | None = Field(default=None, ge=1)
    elevation_m: float = Field(default=0.0, ge=-500, le=9000)
    landing_target: bool = False


class FlightIn(_Strict):
    """`planner.flight.Flight`: how the UAV flies in three dimensions; every field has a default."""

    climb_mps: float = Field(default=Flight.climb_mps, gt=0, le=20)
    descent_mps: float = Field(default=Flight.descent_mps, gt=0, le=20)
    acceleration_mps2: float = Field(default=Flight.acceleration_mps2, ge=0, le=50)
    accept_radius_m: float = Field(default=Flight.accept_radius_m, ge=0, le=100)
    takeoff_overhead_s: float = Field(default=Flight.takeoff_overhead_s, ge=0, le=600)
    land_alt1_m: float = Field(default=Flight.land_alt1_m, ge=0, le=500)
    land_alt2_m: float = Field(default=Flight.land_alt2_m, ge=0, le=500)
    land_speed_mps: float = Field(default=Flight.land_speed_mps, gt=0, le=20)
    land_detect_s: float = Field(default=Flight.land_detect_s, ge=0, le=600)
    precision_search_s: float = Field(default=Flight.precision_search_s, ge=0, le=600)
    transit_height_m: float = Field(default=Flight.transit_height_m, gt=0, le=500)
    clearance_m: float = Field(default=Flight.clearance_m, ge=0, le=500)
    standoff_m: float = Field(default=Flight.standoff_m, ge=0, le=500)
    standoff_bearing_deg: float = Field(default=Flight.standoff_bearing_deg, ge=0, lt=360)


class WindIn(_Strict):
    speed_mps: float = Field(ge=0, le=60)
    from_deg: float = Field(ge=0, lt=360)


class TerrainIn(_Strict):
    """`planner.terrain.TerrainLegs` by ids: each surveyed leg as [from, to, via], the via points flown
    from `from` to `to` as [lat, lon, altitude_m] (crs wgs84) or [x, y, altitude_m] (crs local), or null
    where the straight leg clears the ground; a leg not listed is not flown."""

    legs: list[tuple[str, str, list[tuple[float, float, float]] | None]]

    @model_validator(mode="after")
    def _altitudes_in_range(self) -> TerrainIn:
        bad = [leg[:2] for leg in self.legs if any(not -500 <= p[2] <= 9500 for p in leg[2] or ())]
        if bad:
            raise ValueError(f"legs {bad[:3]}: via altitudes must be within -500 and 9500 m AMSL")
        return self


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
    flight: FlightIn | None = None
    wind: WindIn | None = None
    terrain: TerrainIn | None = None
    origin: tuple[float, float] | None = None
    """[lat, lon] of the local plane's origin (crs wgs84; default the points' centroid): a part of a
    larger instance names the whole one's, so that its legs measure exactly the same."""


_KINDS = {"towers": "tower", "hangars": "hangar"}


def _items(data: Mapping[str, Any], key: str) -> list[tuple[str, Mapping[str, Any]]]:
    """The objects of list `key` in the raw JSON, each with the label messages name it by."""
    value = data.get(key)
    if not isinstance(value, list):
        return []
    kind = _KINDS[key]
    out = []
    for k, item in enumerate(value):
        if isinstance(item, Mapping):
            ident = item.get("id")
            out.append((f"{kind} '{ident}'" if isinstance(ident, str) else f"{kind} #{k}", item))
    return out


def relation_problems(data: Any, towers_only: bool = False) -> list[str]:
    """The problems between items of the raw instance JSON (coordinates against `crs`, duplicate and shared
    ids, the start hangar, terrain legs), found beside each item's own so that a bad risk does not hide a
    duplicate id. `towers_only` checks the towers alone (siting's input, whose hangars are replaced)."""
    kinds = ("towers",) if towers_only else ("towers", "hangars")
    if not isinstance(data, Mapping):
        return []
    problems: list[str] = []
    crs = data.get("crs", "local")
    if crs in ("local", "wgs84"):
        want, other = (("x", "y"), ("lat", "lon")) if crs == "local" else (("lat", "lon"), ("x", "y"))
        for key in kinds:
            for label, item in _items(data, key):
                missing = [k for k in want if item.get(k) is None]
                extra = [k for k in other if item.get(k) is not None]
                if missing:
                    problems.append(f"{label}: missing {', '.join(missing)} (crs is {crs})")
                if extra:
                    problems.append(f"{label}: {', '.join(extra)} not allowed with crs {crs}")
    ids: dict[str, set[str]] = {}
    for key in kinds:
        seen = ids.setdefault(key, set())
        for label, item in _items(data, key):
            ident = item.get("id")
            if isinstance(ident, str):
                if ident in seen:
                    problems.append(f"{label}: duplicate id")
                seen.add(ident)
    shared = ids["towers"] & ids.get("hangars", set())
    problems += [f"id '{i}' is used by a tower and a hangar" for i in sorted(shared)]
    if towers_only:
        return problems
    hangar_ids, first = ids["hangars"], data.get("start_hangar")
    if isinstance(first, str) and isinstance(data.get("hangars"), list) and first not in hangar_ids:
        problems.append(f"start_hangar '{first}' is not a hangar of this instance")
    if data.get("terrain") is not None:
        problems += _terrain_problems(data, ids["towers"] | hangar_ids)
    return problems


def _terrain_problems(data: Mapping[str, Any], known: set[str]) -> list[str]:
    """The terrain legs' problems between nodes (their shape is each leg's own, checked by `TerrainIn`)."""
    if data.get("flight") is None:
        return ["terrain: needs a flight model (the flat model flies no altitudes)"]
    terrain = data["terrain"]
    legs = terrain.get("legs") if isinstance(terrain, Mapping) else None
    problems: list[str] = []
    seen: set[frozenset[str]] = set()
    for leg in legs if isinstance(legs, list) else []:
        if not (isinstance(leg, list | tuple) and len(leg) == 3):
            continue
        a, b, via = leg
        if not (isinstance(a, str) and isinstance(b, str)):
            continue
        points = via if isinstance(via, list) else []
        if data.get("crs") == "wgs84" and any(
            isinstance(p, list | tuple)
            and len(p) == 3
            and all(isinstance(c, int | float) for c in p)
            and not (-90 <= p[0] <= 90 and -180 <= p[1] <= 180)
            for p in points
        ):
            problems.append(f"terrain leg {a} → {b}: a via point is not a position (lat, lon)")
        unknown = [x for x in (a, b) if x not in known]
        if unknown:
            problems.append(f"terrain leg {a} → {b}: '{unknown[0]}' is no tower or hangar here")
        elif a == b:
            problems.append(f"terrain leg {a} → {b}: a leg joins two different nodes")
        elif frozenset((a, b)) in seen:
            problems.append(f"terrain leg {a} → {b}: listed twice (a leg is surveyed both ways at once)")
        seen.add(frozenset((a, b)))
    return problems[:20]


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
    related = relation_problems(data)
    try:
        spec = InstanceIn.model_validate(data)
    except ValidationError as exc:
        raise InstanceError([*(_describe(e, data) for e in exc.errors()), *related]) from None
    if related:
        raise InstanceError(related)
    points = [*spec.towers, *spec.hangars]
    origin = None
    if spec.crs == "local":
        xy = np.array([[p.x, p.y] for p in points], dtype=float)
    else:
        lat = np.array([p.lat for p in points], dtype=float)
        lon = np.array([p.lon for p in points], dtype=float)
        origin = spec.origin or centroid(lat, lon)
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
        flight=None if spec.flight is None else Flight(**spec.flight.model_dump()),
        elevation_m=np.array(
            [t.ground_elevation_m for t in spec.towers] + [h.elevation_m for h in spec.hangars], dtype=float
        ),
        height_m=np.array([t.height_m for t in spec.towers], dtype=float),
        landing_target=np.array([h.landing_target for h in spec.hangars], dtype=np.bool_),
        wind_speed_mps=0.0 if spec.wind is None else spec.wind.speed_mps,
        wind_from_deg=0.0 if spec.wind is None else spec.wind.from_deg,
        terrain=None if spec.terrain is None else _terrain(spec.terrain, points, origin),
    )


def _terrain(spec: TerrainIn, points: Sequence[_Point], origin: tuple[float, float] | None) -> TerrainLegs:
    """The survey on the instance's plane, each leg's via points from its lower-numbered node."""
    index = {p.id: k for k, p in enumerate(points)}
    paths: dict[tuple[int, int], Via] = {}
    for a, b, given in spec.legs:
        via = np.array(given or np.zeros((0, 3)), dtype=float).reshape(-1, 3)
        if origin is not None and len(via):
            via[:, :2] = to_local(via[:, 0], via[:, 1], origin)
        p, q = index[a], index[b]
        rows = [(float(x), float(y), float(alt)) for x, y, alt in via]
        paths[leg_key(p, q)] = tuple(rows if p < q else rows[::-1])
    return TerrainLegs(paths)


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
    elevation = instance.elevation_m
    hangars = []
    for j, hid in enumerate(instance.hangar_ids):
        h: dict[str, Any] = {"id": hid, "x": float(instance.xy[n + j, 0]), "y": float(instance.xy[n + j, 1])}
        if instance.max_departures[j] < UNLIMITED_DEPARTURES:
            h["max_departures"] = int(instance.max_departures[j])
        if elevation is not None and elevation[n + j]:
            h["elevation_m"] = float(elevation[n + j])
        if instance.landing_target is not None and instance.landing_target[j]:
            h["landing_target"] = True
        hangars.append(h)
    towers = []
    for i, tid in enumerate(instance.tower_ids):
        t: dict[str, Any] = {
            "id": tid,
            "x": float(instance.xy[i, 0]),
            "y": float(instance.xy[i, 1]),
            "risk": float(instance.risk[i]),
            "inspect_s": float(instance.inspect_s[i]),
        }
        if elevation is not None and elevation[i]:
            t["ground_elevation_m"] = float(elevation[i])
        if instance.height_m is not None and instance.height_m[i]:
            t["height_m"] = float(instance.height_m[i])
        towers.append(t)
    out: dict[str, Any] = {
        "name": instance.name,
        "crs": "local",
        "towers": towers,
        "hangars": hangars,
        "uav": uav_out,
        "start_hangar": instance.hangar_ids[instance.start],
    }
    if instance.flight is not None:
        out["flight"] = asdict(instance.flight)
    if instance.wind_speed_mps:
        out["wind"] = {"speed_mps": instance.wind_speed_mps, "from_deg": instance.wind_from_deg}
    if instance.terrain is not None:
        ident = instance.node_id
        legs = [
            [ident(p), ident(q), [list(v) for v in via] or None]
            for (p, q), via in instance.terrain.paths.items()
        ]
        out["terrain"] = {"legs": legs}
    return out
