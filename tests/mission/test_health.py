"""`HealthWatch`: each change of the vehicle's health is said once, in words, with PX4's thresholds."""

from __future__ import annotations

from dataclasses import replace

from mission.flight import VehicleParams
from mission.health import HealthWatch
from mission.vehicle import Snapshot, VehicleText

GROUND = Snapshot(38.0, -3.0, 420.0, 1.0, "ON_GROUND", False, 0, 9, True, "HOLD")
AIR = replace(GROUND, landed_state="IN_AIR", armed=True, flight_mode="MISSION", mission_current=2)


def kinds(events: list[tuple[str, dict[str, object]]]) -> list[str]:
    return [kind for kind, _ in events]


def test_a_draining_battery_is_said_low_then_critical_once_each_per_flight() -> None:
    watch = HealthWatch(VehicleParams(BAT_LOW_THR=0.2, BAT_CRIT_THR=0.1, COM_LOW_BAT_ACT=2))
    seen = [watch.see(replace(AIR, battery_fraction=b)) for b in (0.5, 0.19, 0.18, 0.09, 0.05)]
    assert [kinds(e) for e in seen] == [[], ["battery low"], [], ["battery critical"], []]
    assert "below the vehicle's low level 20%; at 10% PX4 lands where it is" in str(seen[1][0][1]["words"])
    assert watch.see(GROUND) == []  # landed and disarmed: a swapped battery, a new flight
    assert kinds(watch.see(replace(AIR, battery_fraction=0.15))) == ["battery low"]


def test_an_unknown_battery_says_nothing() -> None:
    assert HealthWatch().see(replace(AIR, battery_fraction=float("nan"))) == []


def test_gps_and_rc_loss_and_return_are_said_on_each_change() -> None:
    watch = HealthWatch()
    steps = [AIR, replace(AIR, position_ok=False), replace(AIR, position_ok=False), AIR]
    assert [kinds(watch.see(s)) for s in steps] == [[], ["GPS lost"], [], ["GPS regained"]]
    assert kinds(watch.see(replace(AIR, rc_lost=True))) == ["RC lost"]
    assert kinds(watch.see(AIR)) == ["RC regained"]


def test_a_switch_out_of_the_mission_is_a_failsafe_with_what_the_vehicle_said() -> None:
    watch = HealthWatch()
    assert watch.see(GROUND) == [] and watch.see(AIR) == [] and watch.failsafe is None
    texts = [VehicleText(0.0, "INFO", "Takeoff detected"), VehicleText(1.0, "CRITICAL", "Critical battery")]
    (event,) = watch.see(replace(AIR, flight_mode="RETURN_TO_LAUNCH"), texts)
    assert event[0] == "vehicle failsafe"
    assert event[1]["words"] == "the vehicle returns to its launch hangar: it said 'Critical battery'"
    assert event[1]["was"] == "MISSION"
    assert watch.failsafe is not None and watch.failsafe.startswith("returns to its launch hangar")
    assert watch.see(replace(AIR, flight_mode="RETURN_TO_LAUNCH")) == []  # said once
    assert kinds(watch.see(replace(AIR, flight_mode="LAND"))) == ["vehicle failsafe"]


def test_modes_on_the_ground_and_the_mission_itself_are_no_failsafe() -> None:
    watch = HealthWatch()
    armed = replace(GROUND, armed=True, flight_mode="HOLD")
    for s in (GROUND, armed, replace(AIR, flight_mode="HOLD"), AIR, replace(AIR, landed_state="LANDING")):
        assert watch.see(s) == [], s
    assert watch.failsafe is None
