"""PX4's battery and position-loss failsafes, as the mock's flight runs them (PX4 v1.14+ failsafe framework).

- Battery: below BAT_LOW_THR PX4 warns; below BAT_CRIT_THR and BAT_EMERGEN_THR it acts as
  COM_LOW_BAT_ACT says (0 warns only, 1 returns at both, 2 lands at critical, 3 returns at critical and
  lands at emergency; other values warn only). An action first holds for COM_FAIL_ACT_T s (PX4's
  failsafe delay, in which a ground station may switch mode to take over), unless a battery action is
  already flying; an action the vehicle already flies (RTL in RTL, RTL while landing) only warns. Each
  level counts once until the charge is above it again (a swapped pack).
- GNSS loss: the estimator dead-reckons for EKF2_NOAID_TOUT, then has no position; every auto mode then
  falls back past Return and Land (both need a position) to Descend: straight down at MPC_LAND_SPEED,
  reported as Land. When the GNSS returns in the air the vehicle goes back to the mode it flew (PX4's
  mode fallback clears), e.g. the mission.

The mock speaks no events protocol, so PX4's event messages are sent as STATUSTEXT, with the events'
severity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink

from mission.mock.params import Params

if TYPE_CHECKING:
    from mission.mock.kinematics import Flight

LOW, CRITICAL, EMERGENCY = 1, 2, 3
THRESHOLDS = {LOW: "BAT_LOW_THR", CRITICAL: "BAT_CRIT_THR", EMERGENCY: "BAT_EMERGEN_THR"}
CAUSES = {LOW: "Low battery level", CRITICAL: "Critical battery level", EMERGENCY: "Emergency battery level"}
WARNINGS = {
    LOW: (mavlink.MAV_SEVERITY_WARNING, "Low battery level, return advised"),
    CRITICAL: (mavlink.MAV_SEVERITY_CRITICAL, "Critical battery level, land now"),
    EMERGENCY: (mavlink.MAV_SEVERITY_EMERGENCY, "Emergency battery level, land immediately"),
}
"""What PX4 says when a battery level only warns (commander's failsafe notifications)."""
ACTIONS = {
    1: {CRITICAL: "rtl", EMERGENCY: "rtl"},
    2: {CRITICAL: "land", EMERGENCY: "land"},
    3: {CRITICAL: "rtl", EMERGENCY: "land"},
}
"""COM_LOW_BAT_ACT -> the flight mode each level switches to."""
ACTION_WORDS = {"rtl": "RTL", "land": "land"}
GNSS_STOPPED = "GNSS data fusion stopped"
GNSS_STARTED = "GNSS data fusion started"
DESCEND = "Failsafe activated: Autopilot disengaged, switching to Descend"
_EPS = 1e-9


def battery_level(remaining: float, params: Params) -> int:
    """0, LOW, CRITICAL or EMERGENCY: the worst threshold `remaining` is at or below."""
    for level in (EMERGENCY, CRITICAL, LOW):
        if remaining <= params[THRESHOLDS[level]] + _EPS:
            return level
    return 0


@dataclass
class Failsafes:
    """The failsafe state of one vehicle; `Flight.step` calls `check` at every pass and cuts its passes
    at `horizon`, so that each failsafe acts at its simulated time, whatever the speed-up."""

    battery_seen: int = 0
    """The worst battery level already acted on (kept until the charge is above it: a new pack)."""
    engaged: str | None = None
    """The mode a battery action switched to this flight."""
    pending: tuple[float, str, str] | None = None
    """(due clock, mode, cause) of a battery action in its COM_FAIL_ACT_T hold."""
    gps_lost_at: float | None = None
    """The clock when the GNSS signal was lost, None while it is there."""
    position_invalid: bool = False
    """The estimator gave up dead-reckoning (EKF2_NOAID_TOUT after the loss)."""
    resume: str | None = None
    """The mode flown before Descend took over, to go back to when the position returns."""

    @property
    def gps_lost(self) -> bool:
        return self.gps_lost_at is not None

    def lose_gps(self, f: Flight) -> None:
        """The GNSS signal is gone (the estimator stops fusing it at once)."""
        if self.gps_lost_at is None:
            self.gps_lost_at = f.clock
            if f.armed:
                f.events.status(mavlink.MAV_SEVERITY_ERROR, GNSS_STOPPED)

    def regain_gps(self, f: Flight) -> None:
        """The GNSS signal is back: a valid position again, and in the air the mode Descend replaced."""
        if self.gps_lost_at is None:
            return
        self.gps_lost_at = None
        invalid, self.position_invalid = self.position_invalid, False
        if f.armed:
            f.events.status(mavlink.MAV_SEVERITY_INFO, GNSS_STARTED)
        if invalid and not f.on_ground and f.sinking and self.resume is not None:
            f.set_mode(self.resume)
        self.resume = None

    def horizon(self, f: Flight) -> float:
        """Simulated seconds until the next failsafe event could happen."""
        times = [math.inf]
        if not f.on_ground:
            for level in (LOW, CRITICAL, EMERGENCY):
                if level > self.battery_seen:
                    times.append(f.battery.time_to(f.params[THRESHOLDS[level]]))
        if self.pending is not None:
            times.append(self.pending[0] - f.clock)
        if self.gps_lost_at is not None and not self.position_invalid:
            times.append(self._dead_reckoned_until(f) - f.clock)
        return max(0.0, min(times))

    def check(self, f: Flight) -> None:
        """Act on what is due now."""
        p = f.params
        level = battery_level(f.battery.remaining, p)
        if level < self.battery_seen:  # a fresh pack
            self.battery_seen = level
        if self.gps_lost_at is not None and f.clock >= self._dead_reckoned_until(f) - _EPS:
            self.position_invalid = True
        if f.on_ground:
            self.engaged = self.pending = None
            return
        if self.position_invalid and not f.sinking:
            self.resume = self.resume or f.mode
            self.pending = None
            f.events.status(mavlink.MAV_SEVERITY_CRITICAL, DESCEND)
            f.descend_in_place()
        if level > self.battery_seen:
            self.battery_seen = level
            self._battery(f, level)
        if self.pending is not None:
            due, mode, cause = self.pending
            if f.mode != "hold":  # the ground station switched mode: it took over
                self.pending = None
            elif f.clock >= due - _EPS:
                self.pending = None
                self._engage(f, mode, cause)

    def _dead_reckoned_until(self, f: Flight) -> float:
        assert self.gps_lost_at is not None
        return self.gps_lost_at + f.params["EKF2_NOAID_TOUT"] / 1e6

    def _battery(self, f: Flight, level: int) -> None:
        mode = ACTIONS.get(int(f.params["COM_LOW_BAT_ACT"]), {}).get(level)
        if self.position_invalid or mode == f.mode or (mode == "rtl" and f.mode == "land"):
            mode = None  # descending already, or already flying what the action would
        if mode is not None and self.pending is not None:  # in the failsafe hold: it now ends in `mode`
            self.pending = (self.pending[0], mode, CAUSES[level])
            mode = None
        if mode is None:
            f.events.status(*WARNINGS[level])
            return
        cause, delay = CAUSES[level], f.params["COM_FAIL_ACT_T"]
        if delay > 0.1 and self.engaged != f.mode:
            self.pending = (f.clock + delay, mode, cause)
            words = f"{cause}: switching to {ACTION_WORDS[mode]} in {round(delay)} seconds"
            f.events.status(mavlink.MAV_SEVERITY_CRITICAL, words)
            f.set_mode("hold")
        else:
            self.pending = None
            self._engage(f, mode, cause)

    def _engage(self, f: Flight, mode: str, cause: str) -> None:
        f.events.status(mavlink.MAV_SEVERITY_CRITICAL, f"{cause}: switching to {ACTION_WORDS[mode]}")
        f.set_mode(mode)
        self.engaged = mode
