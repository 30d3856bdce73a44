"""Immutable problem data for the planner: towers, hangars, one UAV, how it flies, and the legs' costs.

Nodes are numbered towers first (0..n-1), then hangars (n..n+m-1), so that numba kernels can work on
plain arrays. Build an `Instance` from the JSON contract with `planner.schema.parse_instance`.

Distances (the objective's) are between the nodes' positions; energy (time in the air) is priced by the
flight model (`planner.flight`) between the nodes' working points, which with a `Flight` lie in three
dimensions: over each hangar's pad, and at each tower's approach point above its top.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.flight import TERRAIN, Flight, flat_vector, node_leg_s, wind_vector
from planner.terrain import TerrainLegs

UNLIMITED_DEPARTURES = 1_000_000


@dataclass(frozen=True)
class UAV:
    """One multirotor: energy is time in the air, spent flying legs at cruise speed and inspecting."""

    cruise_speed_mps: float
    endurance_s: float
    reserve_fraction: float
    takeoff_s: float = 0.0
    landing_s: float = 0.0
    max_towers_per_sortie: int | None = None

    def __post_init__(self) -> None:
        if not self.cruise_speed_mps > 0:
            raise ValueError("uav.cruise_speed_mps must be > 0")
        if not self.endurance_s > 0:
            raise ValueError("uav.endurance_s must be > 0")
        if not 0 <= self.reserve_fraction < 1:
            raise ValueError("uav.reserve_fraction must be in [0, 1)")
        if self.takeoff_s < 0 or self.landing_s < 0:
            raise ValueError("uav.takeoff_s and uav.landing_s must be >= 0")
        if self.max_towers_per_sortie is not None and self.max_towers_per_sortie < 1:
            raise ValueError("uav.max_towers_per_sortie must be >= 1")

    @property
    def usable_s(self) -> float:
        """Time one battery may be spent in the air before the landing reserve is touched."""
        return self.endurance_s * (1.0 - self.reserve_fraction)

    @property
    def reserve_s(self) -> float:
        return self.endurance_s * self.reserve_fraction

    @property
    def fixed_s(self) -> float:
        """Energy every sortie spends regardless of its towers (take-off and landing)."""
        return self.takeoff_s + self.landing_s


@dataclass(frozen=True)
class Instance:
    """A line's towers and hangars on a local plane (metres), the UAV, and the start hangar."""

    name: str
    tower_ids: tuple[str, ...]
    hangar_ids: tuple[str, ...]
    xy: np.ndarray
    risk: np.ndarray
    inspect_s: np.ndarray
    max_departures: np.ndarray
    uav: UAV
    start: int
    crs: str = "local"
    origin_lat_lon: tuple[float, float] | None = None
    flight: Flight | None = None
    """None: the paper's flat model (level legs at cruise speed, fixed take-off and landing times)."""
    elevation_m: np.ndarray | None = None
    """Per node: each tower's ground and each hangar's pad elevation, metres AMSL (None: all 0)."""
    height_m: np.ndarray | None = None
    """Per tower: its height above the ground (None: all 0)."""
    landing_target: np.ndarray | None = None
    """Per hangar: whether it asks for a precision landing (None: none does)."""
    wind_speed_mps: float = 0.0
    wind_from_deg: float = 0.0
    """A constant wind over the line (where it blows from, clockwise from north)."""
    terrain: TerrainLegs | None = None
    """The legs surveyed against a DEM and their via points (None: every leg flies straight); needs a
    `flight`."""

    def __post_init__(self) -> None:
        n, m = len(self.tower_ids), len(self.hangar_ids)
        if n < 1 or m < 1:
            raise ValueError("an instance needs at least one tower and one hangar")
        if self.xy.shape != (n + m, 2):
            raise ValueError(f"xy must have shape ({n + m}, 2), got {self.xy.shape}")
        if self.risk.shape != (n,) or self.inspect_s.shape != (n,) or self.max_departures.shape != (m,):
            raise ValueError("risk and inspect_s need one value per tower, max_departures one per hangar")
        if not 0 <= self.start < m:
            raise ValueError(f"start must index a hangar, got {self.start}")
        if not (0 <= self.wind_speed_mps < np.inf and np.isfinite(self.wind_from_deg)):
            raise ValueError("wind: speed_mps must be finite and >= 0, from_deg finite")
        for name, size in (("elevation_m", n + m), ("height_m", n), ("landing_target", m)):
            value = getattr(self, name)
            if value is not None and value.shape != (size,):
                raise ValueError(f"{name} needs {size} values, got shape {value.shape}")
        if self.terrain is not None:
            if self.flight is None:
                raise ValueError("terrain needs a flight model (the flat model flies no altitudes)")
            bad = [k for k in self.terrain.paths if not (0 <= k[0] < k[1] < n + m)]
            if bad:
                raise ValueError(f"terrain: legs {bad[:3]} do not join two different nodes")
        arrays = ("xy", "risk", "inspect_s", "max_departures", "elevation_m", "height_m", "landing_target")
        for name in arrays:
            if getattr(self, name) is not None:
                getattr(self, name).setflags(write=False)

    @cached_property
    def fm(self) -> np.ndarray:
        """The flight model as the kernels take it (`planner.flight`)."""
        cruise, wind = self.uav.cruise_speed_mps, wind_vector(self.wind_speed_mps, self.wind_from_deg)
        fm = flat_vector(cruise, wind) if self.flight is None else self.flight.vector(cruise, wind)
        fm[TERRAIN] = 0.0 if self.terrain is None else 1.0
        return fm

    @cached_property
    def lift(self) -> np.ndarray:
        """The surveyed legs' times as the kernels take them (`TerrainLegs.table`; rows without entries
        without terrain)."""
        nodes = self.num_towers + self.num_hangars
        t = self.terrain
        out = np.zeros((nodes, 0, 2)) if t is None else t.table(self.fm, self.wxy, self.z)
        out.setflags(write=False)
        return out

    @cached_property
    def wxy(self) -> np.ndarray:
        """Each node's working point on the plane: a tower's approach point, a hangar's pad."""
        out = np.array(self.xy, dtype=np.float64)
        if self.flight is not None:
            out[: self.num_towers] += self.flight.standoff_xy()
        out.setflags(write=False)
        return out

    @cached_property
    def z(self) -> np.ndarray:
        """Each node's working altitude (AMSL): tower top plus clearance, hangar pad plus transit height;
        all 0 in the flat model."""
        n = self.num_towers
        out = np.zeros(n + self.num_hangars)
        if self.flight is not None:
            if self.elevation_m is not None:
                out += self.elevation_m
            if self.height_m is not None:
                out[:n] += self.height_m
            out[:n] += self.flight.clearance_m
            out[n:] += self.flight.transit_height_m
        out.setflags(write=False)
        return out

    @cached_property
    def wp(self) -> np.ndarray:
        """The working points as the kernels take them: rows of x, y (`wxy`) and altitude (`z`)."""
        out = np.ascontiguousarray(np.column_stack([self.wxy, self.z]), dtype=np.float64)
        out.setflags(write=False)
        return out

    @cached_property
    def up_s(self) -> np.ndarray:
        """Per hangar: arming to its working point (the take-off)."""
        extra = 0.0 if self.flight is None else self.flight.takeoff_s()
        out = np.full(self.num_hangars, self.uav.takeoff_s + extra)
        out.setflags(write=False)
        return out

    @cached_property
    def down_s(self) -> np.ndarray:
        """Per hangar: its working point to disarmed on the pad (the landing)."""
        m = self.num_hangars
        target = np.zeros(m, np.bool_) if self.landing_target is None else self.landing_target
        if self.flight is None:
            out = np.full(m, self.uav.landing_s)
        else:
            f = self.flight
            out = np.array([self.uav.landing_s + f.landing_s(bool(t)) for t in target])
        out.setflags(write=False)
        return out

    @property
    def fastest_mps(self) -> float:
        """The fastest ground speed of any leg (cruise air speed plus the wind): legs take at least their
        length over it (for bounds)."""
        return self.uav.cruise_speed_mps + self.wind_speed_mps

    @property
    def least_fixed_s(self) -> float:
        """The least any sortie spends taking off and landing (for bounds)."""
        return float(self.up_s.min() + self.down_s.min())

    def leg_s(self, p: int, q: int) -> float:
        """Time of the leg from node p's working point to node q's (flight model, over terrain)."""
        return float(node_leg_s(self.fm, self.wp, self.lift, p, q))

    @cached_property
    def dist(self) -> np.ndarray:
        """The dense distance matrix between all nodes, built on first use: for the small-instance tools
        (exact solver, baselines, siting); the planner's kernels measure legs from `xy` instead."""
        diff = self.xy[:, None, :] - self.xy[None, :, :]
        dist = np.sqrt((diff**2).sum(axis=2))
        dist.setflags(write=False)
        return dist

    def leg_m(self, p: int, q: int) -> float:
        """Straight-line length in metres between nodes p and q."""
        return float(np.hypot(*(self.xy[p] - self.xy[q])))

    @property
    def num_towers(self) -> int:
        return len(self.tower_ids)

    @property
    def num_hangars(self) -> int:
        return len(self.hangar_ids)

    @property
    def start_node(self) -> int:
        """Node number of the start hangar."""
        return self.num_towers + self.start

    def node_id(self, node: int) -> str:
        n = self.num_towers
        return self.tower_ids[node] if node < n else self.hangar_ids[node - n]

    def node_index(self) -> dict[str, int]:
        """Map from every tower and hangar id to its node number."""
        index = {tid: i for i, tid in enumerate(self.tower_ids)}
        index.update({hid: self.num_towers + j for j, hid in enumerate(self.hangar_ids)})
        return index
