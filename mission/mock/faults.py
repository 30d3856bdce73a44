"""Faults the mock autopilot can inject, chosen by command-line flags: test-only hooks, on a mock only when
it is made with them."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Faults:
    """What goes wrong: message loss each way, a one-way delay, a refused mission item, a link that drops
    mid-upload or in flight for a while, a battery that drains faster than the UAV profile says, a GNSS
    signal lost in flight for a while."""

    loss_in: float = 0.0
    """Fraction of messages from the ground station that are lost."""
    loss_out: float = 0.0
    """Fraction of messages to the ground station that are lost."""
    delay_s: float = 0.0
    """Added to every message to the ground station (wall-clock seconds)."""
    refuse_item: int | None = None
    """Mission item seq the vehicle answers with MAV_MISSION_DENIED (every upload)."""
    refuse_starts: int = 0
    """The first this many starts of a mission on the ground are refused as PX4 refuses one for a passing
    reason (its checks not yet updated after an upload or a new link): the command is acknowledged, the
    mode stays, and a STATUSTEXT error says "Switching to mode 'Mission' is currently not possible"."""
    drop_link_at_item: int | None = None
    """In the first upload, the link goes dead after this item seq arrives ..."""
    drop_link_s: float = 10.0
    """... for this many wall-clock seconds."""
    cut_link_after_s: float | None = None
    """In flight `cut_link_flight` (1: the first), the link goes dead this many simulated seconds after
    take-off ..."""
    cut_link_s: float = 10.0
    """... for this many wall-clock seconds (the vehicle flies on by its failsafe, `NAV_DLL_ACT`)."""
    cut_link_flight: int = 1
    battery_factor: float = 1.0
    """The battery drains this many times faster than the profile's endurance."""
    gps_loss_after_s: float | None = None
    """In flight `gps_loss_flight` (1: the first), the GNSS signal is lost this many simulated seconds after
    take-off ..."""
    gps_loss_s: float = 10.0
    """... for this many wall-clock seconds, as `cut_link_s`, so that a ground station sees the loss for
    that long whatever the speed-up (the vehicle lives speed-up times as many simulated seconds without
    it; its failsafe, `mission.mock.failsafe`, acts after EKF2_NOAID_TOUT simulated)."""
    gps_loss_flight: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("loss_in", "loss_out"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"fault {name} must be in [0, 1), got {getattr(self, name)}")
        for name in ("delay_s", "drop_link_s", "cut_link_s", "gps_loss_s"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"fault {name} must be >= 0, got {getattr(self, name)}")
        for name in ("refuse_item", "drop_link_at_item"):
            value = getattr(self, name)
            if value is not None and value < 0:
                raise ValueError(f"fault {name} must be a mission item seq >= 0, got {value}")
        for name in ("cut_link_after_s", "gps_loss_after_s"):
            value = getattr(self, name)
            if value is not None and not value >= 0:
                raise ValueError(f"fault {name} must be >= 0, got {value}")
        if self.refuse_starts < 0:
            raise ValueError(f"fault refuse_starts must be >= 0, got {self.refuse_starts}")
        for name in ("cut_link_flight", "gps_loss_flight"):
            if getattr(self, name) < 1:
                raise ValueError(f"fault {name} must be >= 1, got {getattr(self, name)}")
        if not (math.isfinite(self.battery_factor) and self.battery_factor > 0):
            raise ValueError(f"fault battery_factor must be > 0, got {self.battery_factor}")
