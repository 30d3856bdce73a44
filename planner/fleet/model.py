"""A fleet on one line: M vehicles of the instance's UAV, where each stands, and what the hangars share.

Time runs in seconds from 0, when every vehicle stands disarmed on a pad of its start hangar with a
charged pack. The rules a fleet schedule keeps (`planner.fleet.check` verifies them):

- **Sorties.** A vehicle flies sorties one after another; each departs the hangar the previous one
  landed at and lands `energy_s` (its time in the air, priced by the instance's flight model) after it
  departs. Between landing and the next departure it spends at least `swap_s` on the pad.
- **Packs.** Hangar h stores `battery_sets[h]` spare packs, charged at 0; each vehicle's own pack is
  charged at 0 too and counts at its start hangar. A departure from h takes one charged pack there; a
  landing at h puts the drained pack on h's charger, charged `recharge_s[h]` after touch-down (every
  pack charges at once). So a dock that charges in place is a hangar with 0 spare packs: the vehicle
  waits `recharge_s` for its own pack.
- **Pads.** A vehicle occupies a pad of hangar h from the start of its landing (`land_s` minus the
  hangar's landing time `Instance.down_s`) until its next take-off has climbed away (that departure plus
  `Instance.up_s`), and from 0 at its start hangar, and after its last landing for good. At no time do
  more vehicles occupy h than it has `pads`.
- **Departures.** A hangar's `Instance.max_departures` caps the departures of all vehicles from it.

The makespan is when the last sortie lands: every tower inspected and every vehicle back on a pad (the
time until the last inspection plus the flight home, which a day's flight window must hold anyway).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.model import Instance


@dataclass(frozen=True)
class Fleet:
    """The vehicles (ids, start hangar indices) and, per hangar, its spare packs, their recharge time and
    its landing pads; `swap_s` is the least time on the pad between two sorties."""

    vehicle_ids: tuple[str, ...]
    starts: tuple[int, ...]
    battery_sets: np.ndarray
    recharge_s: np.ndarray
    pads: np.ndarray
    swap_s: float = 0.0

    def __post_init__(self) -> None:
        m = len(self.vehicle_ids)
        if m < 1:
            raise ValueError("a fleet needs at least one vehicle")
        if len(set(self.vehicle_ids)) != m:
            raise ValueError("fleet vehicle ids must be unique")
        if len(self.starts) != m:
            raise ValueError(f"a fleet of {m} vehicles needs {m} start hangars, got {len(self.starts)}")
        h = self.battery_sets.shape
        if self.recharge_s.shape != h or self.pads.shape != h or len(h) != 1:
            raise ValueError("battery_sets, recharge_s and pads need one value per hangar")
        if (self.battery_sets < 0).any() or (self.recharge_s < 0).any() or (self.pads < 1).any():
            raise ValueError("battery_sets and recharge_s must be >= 0 and pads >= 1")
        if not (np.isfinite(self.swap_s) and self.swap_s >= 0):
            raise ValueError("swap_s must be finite and >= 0")
        if any(not 0 <= s < h[0] for s in self.starts):
            raise ValueError(f"fleet starts must index hangars (0..{h[0] - 1}), got {list(self.starts)}")
        crowded = [j for j in set(self.starts) if self.starts.count(j) > self.pads[j]]
        if crowded:
            raise ValueError(
                f"hangar {crowded[0]} has {int(self.pads[crowded[0]])} pads but "
                f"{self.starts.count(crowded[0])} vehicles start there"
            )
        for name in ("battery_sets", "recharge_s", "pads"):
            getattr(self, name).setflags(write=False)

    @property
    def size(self) -> int:
        return len(self.vehicle_ids)

    @classmethod
    def uniform(
        cls,
        instance: Instance,
        starts: tuple[int, ...],
        battery_sets: int = 2,
        recharge_s: float = 3600.0,
        pads: int = 1,
        swap_s: float = 0.0,
        vehicle_ids: tuple[str, ...] | None = None,
    ) -> Fleet:
        """Every hangar alike (pads raised where more vehicles start): for tests and benchmarks."""
        m = instance.num_hangars
        pad = np.full(m, pads, np.int64)
        for s in set(starts):
            pad[s] = max(pad[s], starts.count(s))
        return cls(
            vehicle_ids=vehicle_ids or tuple(f"v{k + 1}" for k in range(len(starts))),
            starts=starts,
            battery_sets=np.full(m, battery_sets, np.int64),
            recharge_s=np.full(m, float(recharge_s)),
            pads=pad,
            swap_s=swap_s,
        )


@dataclass(frozen=True)
class TimedSortie:
    """One sortie of a vehicle in a fleet schedule: hangar ids, tower ids, and its times (s from 0)."""

    vehicle: str
    from_hangar: str
    to_hangar: str
    towers: tuple[str, ...]
    depart_s: float
    land_s: float
    distance_m: float
    energy_s: float

    def to_dict(self) -> dict[str, Any]:
        """JSON, hangars as `from` and `to` (as in the plan-result JSON's sorties)."""
        return {
            "vehicle": self.vehicle,
            "from": self.from_hangar,
            "to": self.to_hangar,
            "towers": list(self.towers),
            "depart_s": self.depart_s,
            "land_s": self.land_s,
            "distance_m": self.distance_m,
            "energy_s": self.energy_s,
        }


@dataclass(frozen=True)
class FleetSchedule:
    """Every vehicle's sorties, each vehicle's in the order it flies them."""

    sorties: tuple[TimedSortie, ...]

    def of(self, vehicle: str) -> list[TimedSortie]:
        return [s for s in self.sorties if s.vehicle == vehicle]

    @property
    def makespan_s(self) -> float:
        """When the last sortie lands (0 for an empty schedule)."""
        return max((s.land_s for s in self.sorties), default=0.0)

    @property
    def distance_m(self) -> float:
        return float(sum(s.distance_m for s in self.sorties))
