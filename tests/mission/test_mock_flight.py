"""The mock's kinematics and battery, stepped directly in simulated time (no network)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from mission.build import MissionOptions, build_plan
from mission.geodesy import distance_m
from mission.items import Land, RawItem, Takeoff, Waypoint, to_raw
from mission.mock.battery import Battery
from mission.mock.kinematics import (
    TAKEOFF_BELOW_HOME,
    Flight,
    FlightEvents,
    Profile,
    descent_time,
    landing_speed,
    trapezoid_time,
)
from mission.mock.params import PX4_FLOATS, PX4_INTS, Params, bytewise_to_int, int_to_bytewise
from mission.plan import MissionPlan

HOME = (38.0, -3.0, 100.0)


class Recorder:
    """A flight's events with their simulated times."""

    def __init__(self) -> None:
        self.flight: Flight | None = None
        self.reached: list[tuple[int, float]] = []
        self.status: list[tuple[int, str, float]] = []

    def events(self) -> FlightEvents:
        return FlightEvents(reached=self._reached, status=self._status)

    def _reached(self, seq: int) -> None:
        assert self.flight is not None
        self.reached.append((seq, self.flight.clock))

    def _status(self, severity: int, text: str) -> None:
        assert self.flight is not None
        self.status.append((severity, text, self.flight.clock))

    def time_of(self, seq: int) -> float:
        return next(t for s, t in self.reached if s == seq)


def make_flight(
    home: tuple[float, float, float] = HOME,
    params: dict[str, float] | None = None,
    endurance_s: float = 3600.0,
    factor: float = 1.0,
) -> tuple[Flight, Recorder]:
    rec = Recorder()
    f = Flight(home, Params(params), Battery(endurance_s, factor), rec.events())
    rec.flight = f
    return f, rec


def flight_at(plan: MissionPlan, sortie: int = 0, factor: float = 1.0) -> tuple[Flight, Recorder]:
    h = plan.sorties[sortie].from_hangar
    return make_flight((h.lat_deg, h.lon_deg, h.elevation_m), endurance_s=plan.uav.endurance_s, factor=factor)


def fly(f: Flight, dt: float, limit_s: float = 20_000.0) -> float:
    """Step until disarmed (or `limit_s`); the simulated time spent."""
    t = 0.0
    while f.armed and t < limit_s:
        f.step(dt)
        t += dt
    return t


def start(f: Flight, items: list[RawItem]) -> None:
    f.set_mission(items)
    assert f.arm() and f.set_mode("mission")


def speeds_while(f: Flight, dt: float, until: float) -> list[tuple[float, float, float]]:
    """(horizontal speed, climb rate, altitude) after each step, until the clock reaches `until`."""
    out = []
    while f.armed and f.clock < until:
        f.step(dt)
        vn, ve, vd = f.velocity_ned
        out.append((math.hypot(vn, ve), -vd, f.alt))
    return out


def mission(*items: object) -> list[RawItem]:
    return to_raw(items)  # type: ignore[arg-type]


def change_speed(mps: float) -> RawItem:
    return RawItem(
        0, mavlink.MAV_FRAME_MISSION, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1, mps, -1, 0, 0, 0, 0
    )


def renumber(items: list[RawItem]) -> list[RawItem]:
    from dataclasses import replace

    return [replace(r, seq=k, current=int(k == 0)) for k, r in enumerate(items)]


# --- the model the mock follows, written out: the ground-side estimator can model the same ---------


def expected_mission_s(items: list[RawItem], home: tuple[float, float, float], p: Params) -> float:
    """Take-off to touch-down, from the documented rules (items of AMSL frames, take-off first)."""
    lat, lon, alt = home
    speed = p["MPC_XY_CRUISE"]
    total = 0.0
    for r in items:
        c = r.command
        if c == mavlink.MAV_CMD_DO_CHANGE_SPEED and r.param2 > 0:
            speed = r.param2
        if c == mavlink.MAV_CMD_NAV_TAKEOFF:
            total += (r.z - alt) / p["MPC_TKO_SPEED"]
            alt = r.z
        elif c in (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_TIME, mavlink.MAV_CMD_NAV_LAND):
            to_alt = r.z if c != mavlink.MAV_CMD_NAV_LAND else alt
            d = distance_m(lat, lon, r.latitude_deg, r.longitude_deg)
            dz = to_alt - alt
            length = math.hypot(d, dz)
            cap = math.inf
            if d > 0:
                cap = min(speed, p["MPC_XY_VEL_MAX"]) * length / d
            if dz:
                cap = min(cap, (p["MPC_Z_V_AUTO_UP"] if dz > 0 else p["MPC_Z_V_AUTO_DN"]) * length / abs(dz))
            total += trapezoid_time(length, cap, p["MPC_ACC_HOR"])
            lat, lon, alt = r.latitude_deg, r.longitude_deg, to_alt
            if c == mavlink.MAV_CMD_NAV_LAND:
                total += (p["PLD_SRCH_TOUT"] if r.param2 else 0.0) + descent_time(alt - r.z, p)
            else:
                total += r.param1
    return total


# --- parameters ------------------------------------------------------------------------------------


def test_params_have_px4_defaults_and_overrides() -> None:
    """The table holds PX4's defaults in a fixed order; overrides and sets change a value; unknown
    names are refused; ints travel bytewise."""
    p = Params({"MPC_XY_VEL_MAX": 20.0})
    assert p["MPC_XY_VEL_MAX"] == 20.0 and p["MPC_XY_CRUISE"] == PX4_FLOATS["MPC_XY_CRUISE"] == 5.0
    assert len(p) == len(PX4_FLOATS) + len(PX4_INTS)
    assert p.name_at(p.index("NAV_DLL_ACT") or 0) == "NAV_DLL_ACT" and p.name_at(len(p)) is None
    assert p.is_int("COM_LOW_BAT_ACT") and p["COM_LOW_BAT_ACT"] == 3
    assert not p.set("NO_SUCH_PARAM", 1.0) and p.get("NO_SUCH_PARAM") is None
    assert p.set("RTL_TYPE", 2.4) and p["RTL_TYPE"] == 2
    assert p.set_from_mavlink("COM_DL_LOSS_T", int_to_bytewise(25), mavlink.MAV_PARAM_TYPE_INT32)
    assert p["COM_DL_LOSS_T"] == 25 and bytewise_to_int(p.wire_value("COM_DL_LOSS_T")) == 25
    with pytest.raises(ValueError, match="NOPE"):
        Params({"NOPE": 1.0})


# --- profiles --------------------------------------------------------------------------------------


@given(length=st.floats(0.01, 5000), v0=st.floats(0, 20), vmax=st.floats(0.5, 20), accel=st.floats(0.5, 5))
def test_a_trapezoid_covers_its_leg_and_stops(length: float, v0: float, vmax: float, accel: float) -> None:
    """A profile ends at rest after exactly its length; from rest its time is the closed formula."""
    prof = Profile.trapezoid(length, v0, vmax, accel)
    s, v = prof.at(prof.duration)
    assert s == pytest.approx(length, rel=1e-9, abs=1e-9) and v == pytest.approx(0.0, abs=1e-9)
    assert prof.at(0.0)[1] == pytest.approx(v0)
    rest = Profile.trapezoid(length, 0.0, vmax, accel)
    assert rest.duration == pytest.approx(trapezoid_time(length, vmax, accel), rel=1e-9)
    assert max(prof.at(t * prof.duration / 50)[1] for t in range(51)) <= max(v0, vmax) + 1e-9


def test_the_landing_speed_profile() -> None:
    """MPC_Z_V_AUTO_DN above MPC_LAND_ALT1, MPC_LAND_SPEED below MPC_LAND_ALT2, linear between."""
    p = Params()
    assert landing_speed(30.0, p) == 1.5 and landing_speed(10.0, p) == 1.5
    assert landing_speed(7.5, p) == pytest.approx((1.5 + 0.7) / 2)
    assert landing_speed(5.0, p) == 0.7 and landing_speed(1.0, p) == 0.7
    between = math.log(1.5 / 0.7) * 5.0 / (1.5 - 0.7)
    assert descent_time(30.0, p) == pytest.approx(20.0 / 1.5 + between + 5.0 / 0.7)


# --- missions --------------------------------------------------------------------------------------


@pytest.mark.parametrize("dt", [0.5, 7.0])
def test_a_sortie_is_flown_item_by_item_and_ends_disarmed_at_the_hangar(
    paper_plan: MissionPlan, dt: float
) -> None:
    """Every item is reached in order; the vehicle lands at the arrival hangar and disarms, at any step."""
    m = build_plan(paper_plan)[2]
    f, rec = flight_at(paper_plan, 2)
    start(f, m.raw())
    fly(f, dt)
    assert [s for s, _ in rec.reached] == list(range(len(m.items)))
    to = m.sortie.to_hangar
    assert distance_m(f.lat, f.lon, to.lat_deg, to.lon_deg) < 0.1 and f.on_ground and not f.armed
    assert f.photos >= sum(t.inspect_s for t in m.sortie.towers) / MissionOptions().photo_interval_s
    texts = [t for _, t, _ in rec.status]
    assert texts == ["Takeoff detected", "Landing detected", "Mission finished, landed"]


@settings(max_examples=12, deadline=None)
@given(sortie=st.integers(0, 4), dt=st.floats(0.2, 20.0))
def test_the_flight_time_follows_the_px4_rules(paper_plan: MissionPlan, sortie: int, dt: float) -> None:
    """Take-off to touch-down takes what the documented rules say, whatever the step; the battery drains
    by that time in the air."""
    m = build_plan(paper_plan)[sortie]
    f, rec = flight_at(paper_plan, sortie)
    start(f, m.raw())
    fly(f, dt)
    h = m.sortie.from_hangar
    expected = expected_mission_s(m.raw(), (h.lat_deg, h.lon_deg, h.elevation_m), f.params)
    landed = rec.time_of(len(m.items) - 1)
    assert landed == pytest.approx(expected, abs=1e-3)
    assert f.battery.in_air_s == pytest.approx(expected, abs=1e-3)


def test_speed_is_capped_at_mpc_xy_vel_max() -> None:
    """DO_CHANGE_SPEED 20 m/s flies at MPC_XY_VEL_MAX (12); raising the cap mid-leg speeds it up."""
    f, _ = make_flight()
    far = (38.05, -3.0)
    start(
        f,
        renumber([*mission(Takeoff(*HOME[:2], 130.0)), change_speed(20.0), *mission(Waypoint(*far, 130.0))]),
    )
    samples = speeds_while(f, 0.5, 100.0)
    assert max(v for v, _, _ in samples) == pytest.approx(12.0)
    assert f.params.set("MPC_XY_VEL_MAX", 15.0)
    samples = speeds_while(f, 0.5, 200.0)
    assert max(v for v, _, _ in samples) == pytest.approx(15.0)
    f2, _ = make_flight(params={"MPC_XY_VEL_MAX": 30.0})
    start(
        f2,
        renumber([*mission(Takeoff(*HOME[:2], 130.0)), change_speed(20.0), *mission(Waypoint(*far, 130.0))]),
    )
    assert max(v for v, _, _ in speeds_while(f2, 0.5, 200.0)) == pytest.approx(20.0)


def test_cruise_speed_and_accelerations_without_a_speed_command() -> None:
    """No DO_CHANGE_SPEED: MPC_XY_CRUISE (5 m/s), reached from 0 at MPC_ACC_HOR (3 m/s2), 0 at the item."""
    f, rec = make_flight()
    far = (38.01, -3.0)
    start(f, mission(Takeoff(*HOME[:2], 130.0), Waypoint(*far, 130.0)))
    climb = speeds_while(f, 0.25, 20.0)  # the take-off: 30 m at 1.5 m/s, straight up
    assert rec.time_of(0) == pytest.approx(20.0) and all(v == 0.0 for v, _, _ in climb)
    assert speeds_while(f, 0.25, 21.0)[-1][0] == pytest.approx(3.0)  # 1 s after leaving: 3 m/s
    assert max(v for v, _, _ in speeds_while(f, 0.25, 200.0)) == pytest.approx(5.0)
    fly(f, 0.25, 2000)
    d = distance_m(*HOME[:2], *far)
    assert rec.time_of(1) == pytest.approx(20.0 + d / 5.0 + 5.0 / 3.0, abs=1e-6)


def test_take_off_climbs_at_mpc_tko_speed() -> None:
    """A take-off item climbs vertically at MPC_TKO_SPEED: 60 m at 1.5 m/s in 40 s, and faster if set."""
    f, rec = make_flight()
    start(f, mission(Takeoff(*HOME[:2], 160.0)))
    samples = speeds_while(f, 1.0, 30.0)
    assert {round(c, 9) for _, c, _ in samples} == {1.5} and all(v == 0 for v, _, _ in samples)
    fly(f, 1.0, 100)
    assert rec.time_of(0) == pytest.approx(40.0)
    g, rec2 = make_flight(params={"MPC_TKO_SPEED": 2.5})
    start(g, mission(Takeoff(*HOME[:2], 160.0)))
    fly(g, 1.0, 100)
    assert rec2.time_of(0) == pytest.approx(24.0)


def test_the_landing_descends_as_px4_does() -> None:
    """A land item flies level to the point, then descends at 1.5, 1.5 -> 0.7 and 0.7 m/s, touches down on
    the item's ground and disarms COM_DISARM_LAND s later."""
    f, rec = make_flight()
    start(f, mission(Takeoff(*HOME[:2], 130.0), Land(*HOME[:2], 100.0, precision=False)))
    fly(f, 0.5, 20.0)
    rates = [(-c, a) for _, c, a in speeds_while(f, 0.25, 200.0) if c < 0]
    assert len(rates) > 50
    for rate, alt in rates:
        assert rate == pytest.approx(landing_speed(alt - 100.0, f.params), abs=0.06)
    assert rec.time_of(1) == pytest.approx(20.0 + descent_time(30.0, f.params), abs=1e-6)
    assert f.on_ground and f.alt == 100.0
    fly(f, 0.25, 10)
    assert not f.armed
    assert f.clock == pytest.approx(rec.time_of(1) + 2.0, abs=0.25)


def test_precision_landing_searches_pld_srch_tout_first() -> None:
    """With precision landing asked (and no target seen), the landing hovers PLD_SRCH_TOUT s first."""
    times = []
    for precision in (False, True):
        f, rec = make_flight(params={"PLD_SRCH_TOUT": 17.0})
        start(f, mission(Takeoff(*HOME[:2], 130.0), Land(38.0005, -3.0, 100.0, precision)))
        assert (f.mission[1].param2 != 0) == precision
        fly(f, 0.5)
        times.append(rec.time_of(1))
    assert times[1] - times[0] == pytest.approx(17.0)


def test_loiter_hovers_at_the_centre() -> None:
    """NAV_LOITER_TIME goes to its centre and hovers there for its time (the radius is ignored)."""
    f, rec = make_flight()
    c = (38.002, -3.0)
    loiter = RawItem(1, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_LOITER_TIME, 0, 1, 60.0, 0, 25.0, 0,
                     round(c[0] * 1e7), round(c[1] * 1e7), 130.0)  # fmt: skip
    start(f, [*mission(Takeoff(*HOME[:2], 130.0)), loiter])
    while f.armed and f.clock < 200 and not rec.reached[1:]:
        f.step(1.0)
        if rec.reached and f.clock > rec.time_of(0) + 60:
            assert distance_m(f.lat, f.lon, *c) < 0.05 and f.velocity_ned == (0.0, 0.0, 0.0)
    d = distance_m(*HOME[:2], *c)
    assert rec.time_of(1) == pytest.approx(20.0 + trapezoid_time(d, 5.0, 3.0) + 60.0, abs=1e-6)


def test_a_take_off_below_home_is_rejected() -> None:
    """A take-off item below home: the mission is rejected (critical STATUSTEXT), the vehicle stays on the
    ground and disarms COM_DISARM_PRFLT s later."""
    f, rec = make_flight()
    start(f, mission(Takeoff(*HOME[:2], 90.0), Waypoint(38.001, -3.0, 130.0)))
    f.step(3.0)
    assert f.on_ground and f.armed and f.alt == HOME[2] and f.mission_rejected
    assert rec.status[0][:2] == (mavlink.MAV_SEVERITY_CRITICAL, TAKEOFF_BELOW_HOME)
    fly(f, 0.5, 30)
    assert not f.armed and f.on_ground and f.battery.remaining == 1.0
    assert f.clock == pytest.approx(10.0, abs=0.5) and rec.reached == []


def test_a_failing_battery_lands_the_vehicle_early(paper_plan: MissionPlan) -> None:
    """A pack draining 3x faster triggers the emergency landing before the mission's end."""
    m = build_plan(paper_plan)[0]
    f, rec = flight_at(paper_plan, 0, factor=3.0)
    start(f, m.raw())
    fly(f, 1.0)
    assert f.on_ground and not f.armed
    assert f.battery.remaining <= f.params["BAT_EMERGEN_THR"] + 0.01
    assert len(rec.reached) < len(m.items)


def test_rtl_flies_home_and_lands(paper_plan: MissionPlan) -> None:
    """RTL in flight climbs, flies back to where it armed, lands and disarms."""
    m = build_plan(paper_plan)[0]
    f, _ = flight_at(paper_plan)
    home = f.home
    start(f, m.raw())
    for _ in range(80):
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
    assert not f.on_ground and not f.disarm() and f.armed
    assert f.alt == pytest.approx(f.home[2] + 2.5)  # MIS_TAKEOFF_ALT
    assert f.disarm(force=True) and not f.armed
    empty, _ = flight_at(paper_plan)
    empty.battery.remaining = 0.01
    assert not empty.arm()


def test_landing_on_a_higher_hangar_ends_on_its_pad() -> None:
    """A landing item at a pad at 400 m AMSL, flown from the ground at 100 m, lifts off, flies over
    and sets down at 400 m."""
    f, _ = make_flight((38.0, -3.0, 100.0))
    start(f, mission(Land(38.0, -2.999, 400.0, True)))  # the landing item alone
    fly(f, 1.0)
    assert f.alt == 400.0 and f.on_ground and not f.armed
    assert f.velocity_ned == (0.0, 0.0, 0.0)


def test_landed_altitude_is_the_ground_after_sorties_between_hangars() -> None:
    """Hangar A at 40 m, hangar B at 0 m: A -> B, then B -> A, then an emergency landing near B: on the
    ground the altitude is always that pad's elevation (it once stayed at 40 m over a 0 m hangar)."""
    a, b = (38.0, -3.0, 40.0), (38.004, -3.0, 0.0)

    def sortie(frm: tuple[float, float, float], to: tuple[float, float, float]) -> list[RawItem]:
        top = max(frm[2], to[2]) + 60
        return mission(Takeoff(*frm[:2], top), Waypoint(*to[:2], top), Land(*to[:2], to[2], True))

    f, _ = make_flight(a)
    start(f, sortie(a, b))
    fly(f, 2.0)
    assert f.on_ground and f.alt == 0.0 and distance_m(f.lat, f.lon, *b[:2]) < 0.1
    start(f, sortie(b, a))
    fly(f, 2.0)
    assert f.on_ground and f.alt == 40.0
    start(f, sortie(a, b))
    while not (f.landing or f.current >= 2):
        f.step(1.0)
    f.battery.remaining = 0.04  # emergency during the landing at B: lands on B's ground, not A's
    fly(f, 1.0)
    assert f.on_ground and f.alt == 0.0 and not f.armed
