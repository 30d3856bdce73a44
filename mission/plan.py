"""The plain plan structure that `mission` flies: sorties of geo-referenced towers and hangars.

`mission` never sees the solver: it takes a `MissionPlan`. `from_evaluation` builds one from a planner
`Evaluation` of a WGS84 instance; `place_instance` puts a local-metre instance (such as paper20) at a real
place, so that it can be flown. Towers and hangars carry no heights in the planner's contract, so the
documented defaults apply: a 40 m tower on flat ground at elevation 0 m AMSL (or at the caller's value).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from planner import Evaluation, Instance, instance_to_dict, parse_instance
from planner.flight import Flight, wind_vector
from planner.geo import to_wgs84

DEFAULT_TOWER_HEIGHT_M = 40.0
GeoVia = tuple[tuple[float, float, float], ...]
"""A leg's via points, (lat, lon, altitude AMSL) in flying order."""


def _check_lat_lon(what: str, lat: float, lon: float) -> None:
    if not (math.isfinite(lat) and -90 <= lat <= 90 and math.isfinite(lon) and -180 <= lon <= 180):
        raise ValueError(f"{what}: latitude/longitude ({lat}, {lon}) out of range")


@dataclass(frozen=True)
class GeoTower:
    """A tower to inspect: where it stands, how tall it is, and how long to look at it."""

    id: str
    lat_deg: float
    lon_deg: float
    ground_elevation_m: float
    height_m: float
    inspect_s: float

    def __post_init__(self) -> None:
        _check_lat_lon(f"tower '{self.id}'", self.lat_deg, self.lon_deg)
        if not (math.isfinite(self.height_m) and self.height_m >= 0):
            raise ValueError(f"tower '{self.id}': height_m must be >= 0, got {self.height_m}")
        if not (math.isfinite(self.inspect_s) and self.inspect_s >= 0):
            raise ValueError(f"tower '{self.id}': inspect_s must be >= 0, got {self.inspect_s}")
        if not math.isfinite(self.ground_elevation_m):
            raise ValueError(f"tower '{self.id}': ground_elevation_m must be finite")

    @property
    def top_amsl_m(self) -> float:
        return self.ground_elevation_m + self.height_m


@dataclass(frozen=True)
class GeoHangar:
    """A hangar (dock) the UAV takes off from and lands in; `elevation_m` is its landing pad AMSL;
    `landing_target` whether it has a marker or beacon for precision landing."""

    id: str
    lat_deg: float
    lon_deg: float
    elevation_m: float
    landing_target: bool = False

    def __post_init__(self) -> None:
        _check_lat_lon(f"hangar '{self.id}'", self.lat_deg, self.lon_deg)
        if not math.isfinite(self.elevation_m):
            raise ValueError(f"hangar '{self.id}': elevation_m must be finite")


@dataclass(frozen=True)
class GeoSortie:
    """One battery: take off at `from_hangar`, inspect `towers` in order, land at `to_hangar`."""

    from_hangar: GeoHangar
    to_hangar: GeoHangar
    towers: tuple[GeoTower, ...]


@dataclass(frozen=True)
class UavProfile:
    """The UAV's speed and battery, as the plan assumed them; energy is time in the air (how it climbs,
    descends and lands is the plan's `Flight`)."""

    cruise_speed_mps: float
    endurance_s: float
    reserve_fraction: float

    def __post_init__(self) -> None:
        for name in ("cruise_speed_mps", "endurance_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"uav.{name} must be > 0, got {value}")
        if not 0 <= self.reserve_fraction < 1:
            raise ValueError(f"uav.reserve_fraction must be in [0, 1), got {self.reserve_fraction}")

    @property
    def reserve_s(self) -> float:
        return self.endurance_s * self.reserve_fraction

    @property
    def usable_s(self) -> float:
        return self.endurance_s - self.reserve_s


@dataclass(frozen=True)
class MissionPlan:
    """A plan ready to fly: its sorties in order, every hangar it may use, the UAV, and the flight model
    and wind (east, north, m/s) the planner priced its sorties with, so the missions are built and
    checked with them."""

    name: str
    sorties: tuple[GeoSortie, ...]
    hangars: tuple[GeoHangar, ...]
    uav: UavProfile
    flight: Flight = field(default_factory=Flight)
    wind: tuple[float, float] = (0.0, 0.0)
    terrain: Mapping[tuple[str, str], GeoVia] | None = None
    """The via points (lat, lon, altitude AMSL) of the legs the planner's terrain survey raised over the
    ground, keyed by the two ids in sorted order and flown from the first (`mission.terrain.leg_via`);
    None: no survey."""

    def __post_init__(self) -> None:
        if not self.sorties:
            raise ValueError(f"plan '{self.name}' has no sorties")
        known = {h.id for h in self.hangars}
        for k, s in enumerate(self.sorties, 1):
            for h in (s.from_hangar, s.to_hangar):
                if h.id not in known:
                    raise ValueError(f"plan '{self.name}' sortie {k}: hangar '{h.id}' is not in the plan")

    @property
    def towers(self) -> tuple[GeoTower, ...]:
        return tuple(t for s in self.sorties for t in s.towers)

    def to_dict(self) -> dict[str, Any]:
        """The plan as JSON (`from_dict` reads it back): each tower and hangar once, sorties by id."""
        towers = {t.id: asdict(t) for t in self.towers}
        return {
            "name": self.name,
            "hangars": [asdict(h) for h in self.hangars],
            "towers": list(towers.values()),
            "sorties": [
                {"from": s.from_hangar.id, "to": s.to_hangar.id, "towers": [t.id for t in s.towers]}
                for s in self.sorties
            ],
            "uav": asdict(self.uav),
            "flight": asdict(self.flight),
            "wind": list(self.wind),
            "terrain": None
            if self.terrain is None
            else [[a, b, [list(p) for p in via]] for (a, b), via in self.terrain.items()],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> MissionPlan:
        hangars = {h["id"]: GeoHangar(**h) for h in data["hangars"]}
        towers = {t["id"]: GeoTower(**t) for t in data["towers"]}
        sorties = tuple(
            GeoSortie(hangars[s["from"]], hangars[s["to"]], tuple(towers[t] for t in s["towers"]))
            for s in data["sorties"]
        )
        terrain = data.get("terrain")
        return cls(
            data["name"],
            sorties,
            tuple(hangars.values()),
            UavProfile(**data["uav"]),
            Flight(**data["flight"]),
            (float(data["wind"][0]), float(data["wind"][1])),
            None if terrain is None else terrain_by_ids(terrain),
        )


def place_instance(
    instance: Instance, origin_lat_lon: tuple[float, float], anchor: str | None = None
) -> Instance:
    """A local-metre instance laid out on the map as a WGS84 instance: its point (0, 0) at
    `origin_lat_lon`, or, given `anchor` (a tower or hangar id), that node there (e.g. a hangar at a
    vehicle's home position)."""
    if instance.crs != "local":
        raise ValueError(f"instance '{instance.name}' is already in crs {instance.crs}")
    _check_lat_lon("origin", *origin_lat_lon)
    xy = np.asarray(instance.xy, float)
    if anchor is not None:
        index = instance.node_index()
        if anchor not in index:
            raise ValueError(f"anchor '{anchor}' is not a tower or hangar of instance '{instance.name}'")
        xy = xy - xy[index[anchor]]
    data = instance_to_dict(instance)
    latlon = to_wgs84(xy, origin_lat_lon)
    for k, item in enumerate([*data["towers"], *data["hangars"]]):
        item.pop("x")
        item.pop("y")
        item["lat"], item["lon"] = float(latlon[k, 0]), float(latlon[k, 1])
    data["crs"] = "wgs84"
    return parse_instance(data)


def from_evaluation(
    instance: Instance,
    evaluation: Evaluation,
    *,
    tower_height_m: float = DEFAULT_TOWER_HEIGHT_M,
    ground_elevation_m: float = 0.0,
) -> MissionPlan:
    """The `MissionPlan` of a scored route on a WGS84 instance, flown with the instance's flight model
    and wind. Elevations, heights and landing targets come from the instance; an instance without a
    flight model (the paper's) knows none, so its towers are `tower_height_m` tall and everything stands
    at `ground_elevation_m` AMSL, flown with the default `Flight`."""
    if instance.crs != "wgs84" or instance.origin_lat_lon is None:
        raise ValueError(
            f"instance '{instance.name}' is in crs {instance.crs}; flying needs crs wgs84 "
            "(use mission.plan.place_instance for a local instance)"
        )
    if not evaluation.feasible:
        raise ValueError("the route is not feasible: " + "; ".join(evaluation.violations))
    latlon = to_wgs84(np.asarray(instance.xy, float), instance.origin_lat_lon)
    n, m = instance.num_towers, instance.num_hangars
    flat = instance.flight is None
    elevation = (
        np.full(n + m, ground_elevation_m)
        if flat or instance.elevation_m is None
        else np.asarray(instance.elevation_m)
    )
    height = (
        np.full(n, tower_height_m) if flat or instance.height_m is None else np.asarray(instance.height_m)
    )
    target = np.zeros(m, bool) if instance.landing_target is None else instance.landing_target
    towers = {
        tid: GeoTower(
            tid,
            float(latlon[i, 0]),
            float(latlon[i, 1]),
            float(elevation[i]),
            float(height[i]),
            float(instance.inspect_s[i]),
        )
        for i, tid in enumerate(instance.tower_ids)
    }
    hangars = {
        hid: GeoHangar(
            hid, float(latlon[n + j, 0]), float(latlon[n + j, 1]), float(elevation[n + j]), bool(target[j])
        )
        for j, hid in enumerate(instance.hangar_ids)
    }
    sorties = tuple(
        GeoSortie(hangars[s.from_hangar], hangars[s.to_hangar], tuple(towers[t] for t in s.towers))
        for s in evaluation.sorties
    )
    uav = UavProfile(instance.uav.cruise_speed_mps, instance.uav.endurance_s, instance.uav.reserve_fraction)
    wind = wind_vector(instance.wind_speed_mps, instance.wind_from_deg)
    return MissionPlan(
        instance.name, sorties, tuple(hangars.values()), uav, instance.flight or Flight(), wind,
        None if instance.terrain is None else _terrain_wgs84(instance),
    )  # fmt: skip


def terrain_by_ids(
    legs: Iterable[Sequence[Any]],
) -> dict[tuple[str, str], GeoVia]:
    """Surveyed legs `[from, to, via]` (the instance contract's `terrain.legs`, crs wgs84) keyed as
    `MissionPlan.terrain` keys them; straight legs are left out."""
    out = {}
    for a, b, via in legs:
        if via:
            points = tuple((float(lat), float(lon), float(alt)) for lat, lon, alt in via)
            out[(a, b) if a < b else (b, a)] = points if a < b else points[::-1]
    return out


def _terrain_wgs84(instance: Instance) -> dict[tuple[str, str], GeoVia]:
    """The instance's surveyed via points on the map, keyed as `MissionPlan.terrain` keys them."""
    assert instance.terrain is not None and instance.origin_lat_lon is not None
    legs = []
    for (p, q), via in instance.terrain.paths.items():
        if via:
            xy = np.array([v[:2] for v in via], dtype=float)
            latlon = to_wgs84(xy, instance.origin_lat_lon)
            points = [[float(la), float(lo), v[2]] for (la, lo), v in zip(latlon, via, strict=True)]
            legs.append([instance.node_id(p), instance.node_id(q), points])
    return terrain_by_ids(legs)
