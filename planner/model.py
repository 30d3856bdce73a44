"""Immutable problem data for the planner: towers, hangars, one UAV, and their distance matrix.

Nodes are numbered towers first (0..n-1), then hangars (n..n+m-1), so that numba kernels can work on
plain arrays. Build an `Instance` from the JSON contract with `planner.schema.parse_instance`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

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
        for name in ("xy", "risk", "inspect_s", "max_departures"):
            getattr(self, name).setflags(write=False)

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
