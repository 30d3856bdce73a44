"""The mock's kinematics and battery, stepped directly in simulated time (no network)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.build import MissionOptions, build_plan, build_sortie, land_at
from mission.energy import mission_legs
from mission.geodesy import distance_m
from mission.items import to_raw
from mission.mock.battery import Battery
from mission.mock.kinematics import DISARM_AFTER_LAND_S, EMERGENCY_BATTERY, Flight, FlightEvents
from mission.plan import MissionPlan, UavProfile


def flight_at(plan: MissionPlan, sortie: int = 0, factor: float = 1.0) -> tuple[Flight, list[int]]:
    h = plan.sorties[sortie].from_hangar
    reached: list[int] = []
    f = Flight(
        (h.lat_deg, h.lon_deg, h.elevation_m),
        plan.uav,
        Battery(plan.uav.endurance_s, factor),
        FlightEvents(reached=reached.append),
    )
    return f, reached


def fly(f: Flight, dt: float, limit_s: float = 10_000.0) -> float:
    """Step until disarmed (or `limit_s`); the simulated time spent."""
    t = 0.0
    while f.armed and t < limit_s:
        f.step(dt)
        t += dt
    return t


@pytest.mark.parametrize("dt", [0.5, 7.0])
def test_a_sortie_is_flown_item_by_item_and_ends_disarmed_at_the_hangar(
    paper_plan: MissionPlan, dt: float
) -> None:
    """Every item is reached in order; the vehicle lands at the arrival hangar and disarms, at any step."""
    m = build_plan(paper_plan)[2]
    f, reached = flight_at(paper_plan, 2)
    f.set_mission(m.raw())
    assert f.arm() and f.set_mode("mission")
    fly(f, dt)
    assert reached == list(range(len(m.items)))
    to = m.sortie.to_hangar
    assert distance_m(f.lat, f.lon, to.lat_deg, to.lon_deg) < 0.1 and f.on_ground and not f.armed
    assert f.photos >= sum(t.inspect_s for t in m.sortie.towers) / MissionOptions().photo_interval_s


@settings(max_examples=15, deadline=None)
@given(sortie=st.integers(0, 4), inspect=st.sampled_from(["hold", "orbit"]), dt=st.floats(0.2, 20.0))
def test_the_mission_check_bounds_what_the_mock_spends(
    paper_plan: MissionPlan, sortie: int, inspect: str, dt: float
) -> None:
    """The energy the checks estimate is never less than the battery the mock actually drains."""
    m = build_sortie(paper_plan.sorties[sortie], paper_plan.uav, MissionOptions(inspect=inspect))  # type: ignore[arg-type]
    f, _ = flight_at(paper_plan, sortie)
    f.set_mission(m.raw())
    f.arm()
    f.set_mode("mission")
    fly(f, dt)
    h = m.sortie.from_hangar
    estimate = mission_legs(m.items, (h.lat_deg, h.lon_deg, h.elevation_m), paper_plan.uav)[-1].cumulative_s
    spent = (1 - f.battery.remaining) * paper_plan.uav.endurance_s
    assert 0.9 * estimate <= spent <= estimate + 1e-6


def test_a_failing_battery_lands_the_vehicle_early(paper_plan: MissionPlan) -> None:
    """A pack draining 3x faster triggers the emergency landing before the mission's end."""
    m = build_plan(paper_plan)[0]
    f, reached = flight_at(paper_plan, 0, factor=3.0)
    f.set_mission(m.raw())
    f.arm()
    f.set_mode("mission")
    fly(f, 1.0)
    assert f.on_ground and not f.armed
    assert f.battery.remaining <= EMERGENCY_BATTERY + 0.01
    assert len(reached) < len(m.items)


def test_rtl_flies_home_and_lands(paper_plan: MissionPlan) -> None:
    """RTL in flight climbs, flies back to where it armed, lands and disarms."""
    m = build_plan(paper_plan)[0]
    f, _ = flight_at(paper_plan)
    home = f.home
    f.set_mission(m.raw())
    f.arm()
    f.set_mode("mission")
    for _ in range(60):
        f.step(1.0)
    assert not f.on_ground and distance_m(f.lat, f.lon, home[0], home[1]) > 20
    assert f.set_mode("rtl")
    fly(f, 1.0)
    assert distance_m(f.lat, f.lon, home[0], home[1]) < 0.1 and f.alt == home[2] and not f.armed


def test_commands_refused_as_px4_would(paper_plan: MissionPlan) -> None:
    """No mission mode without a mission, no disarm in the air, no arming on an empty battery."""
    f, _ = flight_at(paper_plan)
    assert not f.set_mode("mission")
    assert f.arm() and f.takeoff(None)
    f.step(5.0)
    assert (not f.on_ground and not f.disarm() and not f.arm()) or f.armed
    assert f.disarm(force=True) and not f.armed
    empty, _ = flight_at(paper_plan)
    empty.battery.remaining = 0.01
    assert not empty.arm()


def test_landing_on_a_higher_hangar_ends_on_its_pad() -> None:
    """A landing item at a pad at 400 m AMSL, flown from the ground at 100 m, lifts off, flies over
    and sets down at 400 m."""
    uav = UavProfile(10.0, 1800.0, 0.2)
    f = Flight((38.0, -3.0, 100.0), uav, Battery(uav.endurance_s))
    f.set_mission(to_raw(land_at(38.0, -2.999, 400.0, 450.0)[1:]))  # the landing item alone
    f.arm()
    f.set_mode("mission")
    fly(f, 1.0)
    assert f.alt == 400.0 and f.on_ground and not f.armed
    assert f.velocity_ned == (0.0, 0.0, 0.0)
    assert DISARM_AFTER_LAND_S > 0
