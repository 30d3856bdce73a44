"""The vehicle's health in flight as dispatch events in plain words: GPS and remote control lost and
regained, the battery below PX4's low and critical levels, and a failsafe taking the vehicle out of its
mission (PX4 switching to return, land or hold on its own: low battery, lost position, lost RC or data
link), each said once when it changes, with what PX4 will do or what it said."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from mission.flight import VehicleParams
from mission.vehicle import Snapshot, VehicleText

RETURN_MODE = "RETURN_TO_LAUNCH"
"""PX4's return flight mode, as MAVSDK names it: the vehicle flies back to its launch hangar."""
FAILSAFE_MODES = {
    RETURN_MODE: "returns to its launch hangar",
    "LAND": "lands where it is",
    "HOLD": "holds its position",
}
"""The flight modes PX4's failsafes switch to, and what the vehicle then does."""
BATTERY_ACTIONS = {
    0: "only warns",
    1: "returns to its launch hangar",
    2: "lands where it is",
    3: "returns to its launch hangar",
}
"""PX4's COM_LOW_BAT_ACT at the critical level."""

Event = tuple[str, dict[str, object]]


def _percent(fraction: float) -> str:
    return f"{fraction:.0%}"


@dataclass
class HealthWatch:
    """Follows one vehicle's snapshots through a sortie; `see` returns the events of what changed."""

    params: VehicleParams = field(default_factory=VehicleParams)
    mode: str | None = None
    position_ok: bool = True
    rc_lost: bool = False
    battery_level: int = 0
    """0 above the low level, 1 below it, 2 below the critical level (once each per flight)."""
    failsafe: str | None = None
    """The failsafe seen this flight, in words ('returns to its launch hangar: ...'), else None."""
    warnings: list[str] = field(default_factory=list)
    """The vehicle's latest warnings this flight (at most 3): the why of a failsafe."""

    def see(self, s: Snapshot, said: Sequence[VehicleText] = ()) -> list[Event]:
        """The events snapshot `s` brings; `said` are the vehicle's texts since the last one."""
        events: list[Event] = []
        self.warnings = (self.warnings + [t.text for t in said if t.is_warning])[-3:]
        if s.on_ground and not s.armed:  # a new flight, a swapped battery
            self.battery_level, self.mode, self.warnings = 0, s.flight_mode, []
            return events
        if s.position_ok != self.position_ok:
            self.position_ok = s.position_ok
            if s.position_ok:
                events.append(("GPS regained", {"words": "the vehicle knows its global position again"}))
            else:
                events.append(("GPS lost", {"words": "the vehicle reports no global position"}))
        if s.rc_lost != self.rc_lost:
            self.rc_lost = s.rc_lost
            kind = "RC lost" if s.rc_lost else "RC regained"
            events.append(
                (kind, {"words": "the remote control signal is " + ("gone" if s.rc_lost else "back")})
            )
        if s.in_air:
            events += self._battery(s.battery_fraction)
            events += self._mode(s.flight_mode)
        return events

    def _battery(self, fraction: float) -> list[Event]:
        p = self.params
        level = 2 if fraction < p.BAT_CRIT_THR else 1 if fraction < p.BAT_LOW_THR else 0
        if not level > self.battery_level:  # NaN compares false: level 0
            return []
        self.battery_level = level
        action = BATTERY_ACTIONS.get(int(p.COM_LOW_BAT_ACT), f"takes action {p.COM_LOW_BAT_ACT:g}")
        if level == 1:
            return [
                (
                    "battery low",
                    {
                        "battery": round(fraction, 3),
                        "words": f"battery at {_percent(fraction)}, below the vehicle's low level "
                        f"{_percent(p.BAT_LOW_THR)}; at {_percent(p.BAT_CRIT_THR)} PX4 {action}",
                    },
                )
            ]
        return [
            (
                "battery critical",
                {
                    "battery": round(fraction, 3),
                    "words": f"battery at {_percent(fraction)}, below the vehicle's critical level "
                    f"{_percent(p.BAT_CRIT_THR)}: PX4 {action}",
                },
            )
        ]

    def _mode(self, mode: str) -> list[Event]:
        before, self.mode = self.mode, mode
        if mode == before or mode not in FAILSAFE_MODES:
            return []
        why = self.warnings
        words = FAILSAFE_MODES[mode] + (": it said " + "; ".join(f"'{w}'" for w in why) if why else "")
        self.failsafe = words
        return [("vehicle failsafe", {"mode": mode, "was": before, "words": f"the vehicle {words}"})]
