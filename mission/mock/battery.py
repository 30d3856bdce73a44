"""The mock's battery: drains with time in the air as the UAV profile says (energy is time in the air)."""

from __future__ import annotations

from dataclasses import dataclass

CELLS = 4
CELL_FULL_V = 4.2
CELL_EMPTY_V = 3.5


@dataclass
class Battery:
    """Remaining charge as a fraction of a full pack; `factor` > 1 simulates a failing pack."""

    endurance_s: float
    factor: float = 1.0
    remaining: float = 1.0
    in_air_s: float = 0.0

    def drain(self, airborne_s: float) -> None:
        """Spend `airborne_s` seconds of flight."""
        self.in_air_s += airborne_s
        self.remaining = max(0.0, self.remaining - self.factor * airborne_s / self.endurance_s)

    def time_to(self, fraction: float) -> float:
        """Seconds in the air until the charge is down to `fraction` (0 if it is already)."""
        return max(0.0, self.remaining - fraction) * self.endurance_s / self.factor

    def swap(self) -> None:
        """A full pack, as the hangar puts one in."""
        self.remaining = 1.0

    @property
    def voltage_v(self) -> float:
        return CELLS * (CELL_EMPTY_V + (CELL_FULL_V - CELL_EMPTY_V) * self.remaining)

    @property
    def percent(self) -> int:
        return round(100 * self.remaining)

    @property
    def time_remaining_s(self) -> float:
        return self.remaining * self.endurance_s / self.factor
