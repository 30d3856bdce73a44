"""Short flights that run on the mock and on a real autopilot (PX4 SITL in CI, `-m vehicle`): a small
line laid around wherever the vehicle stands, two sorties of two towers each.

With TOWERPATROL_TEST_VEHICLE_URL set these fly that vehicle; `.ci/run` starts PX4 SITL for them. The
planned time of each sortie is the dispatcher's, from the vehicle's parameters; the flown time is the
vehicle's own clock (SYSTEM_TIME), so a simulator running faster than real time is timed right.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from mission.dispatch import Dispatcher, SimulatedHangar
from mission.geodesy import distance_m
from mission.items import Land, Takeoff, Waypoint, to_raw
from mission.mock.faults import Faults
from mission.plan import MissionPlan, from_evaluation, place_instance
from mission.store import DispatchEvent, DispatchState, InMemoryStore, JsonFileStore, Status, Step
from mission.vehicle import Snapshot, Vehicle, VehicleError
from planner import evaluate, parse_instance
from tests.mission.conftest import EXTERNAL_URL, LINARES_B1, start_mock, url_of

pytestmark = pytest.mark.vehicle
ROOT = Path(__file__).resolve().parents[2]
GROUND_M = 420.0  # the mock stands where CI's PX4 does: 420 m AMSL
ROUTE = ["A", "t1", "t2", "B", "t3", "t4", "A"]
LINE = {
    "name": "short-line",
    "crs": "local",
    "towers": [
        {"id": "t1", "x": 80.0, "y": 40.0, "risk": 0.9, "inspect_s": 10},
        {"id": "t2", "x": 170.0, "y": 30.0, "risk": 0.5, "inspect_s": 10},
        {"id": "t3", "x": 220.0, "y": -40.0, "risk": 0.7, "inspect_s": 10},
        {"id": "t4", "x": 120.0, "y": -50.0, "risk": 0.4, "inspect_s": 10},
    ],
    "hangars": [
        {"id": "A", "x": 0.0, "y": 0.0, "max_departures": 4},
        {"id": "B", "x": 260.0, "y": 0.0, "max_departures": 4},
    ],
    # 8 m/s: below PX4's MPC_XY_VEL_MAX (12) and what the SIH quadrotor reaches (about 10.4 m/s)
    "uav": {"cruise_speed_mps": 8.0, "endurance_s": 900, "reserve_fraction": 0.2},
    "start_hangar": "A",
}


def short_plan(at: tuple[float, float], ground_m: float) -> MissionPlan:
    inst = place_instance(parse_instance(LINE), at, anchor="A")
    return from_evaluation(inst, evaluate(inst, ROUTE), ground_elevation_m=ground_m)


async def _standing(url: str) -> tuple[float, float, float]:
    """Where the vehicle stands (lat, lon) and its home altitude: the line is laid there."""
    async with await Vehicle.connect(url) as v:
        s = await v.snapshot()
        _, _, alt = await v.home()
        return s.latitude_deg, s.longitude_deg, alt


class Site:
    """The vehicle the test flies (the mock unless TOWERPATROL_TEST_VEHICLE_URL names one) and the
    short line laid where it stands."""

    def __init__(
        self, speedup: float = 1000.0, faults: Faults | None = None, params: dict[str, float] | None = None
    ):
        self.mock = None
        if EXTERNAL_URL:
            self.url = EXTERNAL_URL
            lat, lon, alt = asyncio.run(_standing(self.url))
        else:
            lat, lon, alt = (*LINARES_B1, GROUND_M)
            probe = short_plan((lat, lon), alt)
            self.mock = start_mock((lat, lon, alt), probe, faults, speedup=speedup, swap_s=1.0, params=params)
            self.url = url_of(self.mock)
        self.at, self.ground_m = (lat, lon), alt
        self.plan = short_plan(self.at, alt)

    def close(self) -> None:
        if self.mock is not None:
            self.mock.stop()


@pytest.fixture()
def site() -> Iterator[Site]:
    s = Site()
    try:
        yield s
    finally:
        s.close()


def dispatcher(site: Site, store: InMemoryStore | JsonFileStore, **kw: object) -> Dispatcher:
    return Dispatcher(site.plan, site.url, store, SimulatedHangar(0.5), **kw)  # type: ignore[arg-type]


def test_two_sorties_fly_to_done_as_long_as_planned() -> None:
    """Both sorties fly to done, every tower is inspected, and each sortie's flown time (the vehicle's
    clock) is within 5 % of the time the dispatcher planned from the vehicle's parameters."""
    site = Site(speedup=20.0)  # the mock at 20x: the dispatcher samples every 0.1 s, 2 simulated s
    try:
        store = InMemoryStore()
        state = asyncio.run(dispatcher(site, store).run())
    finally:
        site.close()
    assert state.status == Status.DONE, state.error
    inspected = [e.detail["tower"] for e in store.events if e.kind == "tower inspected"]
    assert sorted(inspected) == ["t1", "t2", "t3", "t4"]
    params = next(e for e in store.events if e.kind == "vehicle parameters")
    assert params.detail["speed_mps"] == 8.0
    landed = [e for e in store.events if e.kind == "landed"]
    assert [e.detail["hangar"] for e in landed] == ["B", "A"]
    for e in landed:
        planned, flown = e.detail["planned_s"], e.detail["flown_s"]
        assert flown is not None and abs(flown - planned) / planned < 0.05, (e.sortie, planned, flown)
        assert e.detail["planned_battery"] == pytest.approx(planned / site.plan.uav.endurance_s, abs=1e-3)
    said = [e.detail["text"] for e in store.events if e.kind == "vehicle says"]
    assert said, "the vehicle's status texts reach the dispatch's events"


def test_a_mission_below_the_vehicles_home_is_refused_before_upload(site: Site) -> None:
    """Elevations left at 0 m where the vehicle stands at 420 m: the pre-flight check names both
    altitudes and nothing is uploaded."""
    wrong = short_plan(site.at, site.ground_m - 420.0)
    store = InMemoryStore()
    state = asyncio.run(Dispatcher(wrong, site.url, store, SimulatedHangar(0.0)).run())
    assert state.status == Status.FAILED and state.error is not None
    assert "pre-flight" in state.error and "home altitude" in state.error, state.error
    assert not any(e.kind == "uploaded" for e in store.events)
    if site.mock is not None:
        assert site.mock.log.missions == []


def test_a_mission_the_vehicle_rejects_after_starting_is_reported_as_refused(site: Site) -> None:
    """PX4 acknowledges the start of a mission whose take-off altitude is below home, then rejects it:
    the flight fails at once with PX4's own words, not after the flight timeout."""
    lat, lon = site.at
    below = site.ground_m - 100.0
    items = [Takeoff(lat, lon, below), Waypoint(lat, lon, below), Land(lat, lon, below, False)]

    async def fly() -> str:
        async with await Vehicle.connect(site.url) as v:
            await v.upload(to_raw(items))
            await v.arm_and_start()
            with pytest.raises(VehicleError) as caught:
                await v.follow((lat, lon), timeout_s=600, takeoff_timeout_s=60)
            disarmed_since = None  # leave the vehicle disarmed (for 2 s running) for the next test
            for _ in range(300):
                now = time.monotonic()
                disarmed_since = None if (await v.snapshot()).armed else (disarmed_since or now)
                if disarmed_since is not None and now - disarmed_since > 2.0:
                    break
                await asyncio.sleep(0.1)
            return str(caught.value)

    error = asyncio.run(fly())
    assert error.startswith("take-off failed"), error
    assert "rejected" in error and "akeoff altitude" in error, error  # PX4: "... too low! Minimum: ..."


def test_abort_lands_at_the_nearest_hangar(site: Site) -> None:
    """An abort during the first inspection lands the vehicle at the nearest hangar of the line."""
    store = InMemoryStore()

    async def run() -> DispatchState:
        d = dispatcher(site, store)

        def on_event(event: DispatchEvent) -> None:
            if event.kind == "tower inspected":
                d.request_abort()

        d.on_event = on_event
        return await d.run()

    state = asyncio.run(run())
    assert state.status == Status.ABORTED, state.error
    chosen = next(e for e in store.events if e.kind == "abort: landing at the nearest hangar")
    lat, lon = chosen.detail["from_lat_lon"]
    nearest = min(site.plan.hangars, key=lambda h: distance_m(lat, lon, h.lat_deg, h.lon_deg))
    assert chosen.detail["hangar"] == nearest.id
    assert any(e.kind == "abort: landed" and e.detail["hangar"] == nearest.id for e in store.events)


def _fly_cli(site: Site, tmp_path: Path) -> subprocess.Popen[bytes]:
    line = tmp_path / "line.json"
    line.write_text(json.dumps(LINE))
    a = short_plan(site.at, site.ground_m).hangars[0]
    assert a.id == "A"
    cmd = [
        sys.executable,
        "-m",
        "app.cli",
        "fly",
        str(line),
        ",".join(ROUTE),
        "--vehicle",
        site.url,
        "--state",
        str(tmp_path / "state.json"),
        "--origin",
        f"{a.lat_deg},{a.lon_deg}",
        "--ground-elevation-m",
        str(site.ground_m),
        "--swap-s",
        "0.5",
    ]
    log = (tmp_path / "fly.log").open("ab")
    return subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, env={**os.environ})


def test_kill_9_mid_sortie_then_restart_resumes_and_flies_each_sortie_once(tmp_path: Path) -> None:
    """`towerpatrol mission fly` killed with SIGKILL while sortie 1 is airborne; started again, it
    resumes sortie 1 in the air (the vehicle holds that very mission) and flies sortie 2 once."""
    site = Site(speedup=10.0)  # the mock at 10x, like CI's PX4: time to see sortie 1 airborne
    try:
        store = JsonFileStore(tmp_path / "state.json")
        proc = _fly_cli(site, tmp_path)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            s = store.load()
            if s is not None and s.steps[0] == Step.AIRBORNE:
                break
            assert proc.poll() is None, (tmp_path / "fly.log").read_text()
            time.sleep(0.05)
        else:
            pytest.fail("sortie 1 never airborne: " + (tmp_path / "fly.log").read_text())
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        again = _fly_cli(site, tmp_path)
        assert again.wait(600) == 0, (tmp_path / "fly.log").read_text()
        state = store.load()
        assert state is not None and state.status == Status.DONE
        events = store.events()
        resumed = [e for e in events if e.kind == "dispatch resumed"]
        assert len(resumed) == 1 and resumed[0].sortie == 1
        assert [e.sortie for e in events if e.kind == "uploaded"] == [1, 2]
        assert [e.sortie for e in events if e.kind == "landed"] == [1, 2]
        after = events[events.index(resumed[0]) :]
        assert any(e.kind == "airborne" and e.detail.get("resumed") for e in after), [
            (e.kind, e.sortie, e.detail) for e in after
        ]
        inspected = {e.detail["tower"] for e in events if e.kind == "tower inspected"}
        assert inspected == {"t1", "t2", "t3", "t4"}
        if site.mock is not None:
            assert len(site.mock.log.missions) == 2
    finally:
        site.close()


def _pause_at_t1(
    d: Dispatcher, then: Callable[[Dispatcher], None], after_s: float
) -> Callable[[DispatchEvent], None]:
    """An event hook that pauses `d` once tower t1 is inspected and calls `then(d)` `after_s` wall-clock
    seconds after the vehicle holds."""

    def on_event(event: DispatchEvent) -> None:
        if event.kind == "tower inspected" and event.detail["tower"] == "t1":
            d.request_pause()
        if event.kind == "paused":
            asyncio.get_running_loop().call_later(after_s, then, d)

    return on_event


def test_pause_holds_the_vehicle_where_it_is_and_continue_flies_the_mission_on() -> None:
    """A pause in flight holds the vehicle (status paused, it stays put while its battery drains); a
    continue flies the mission on from the item it paused in, to done, and neither is taken for a
    failsafe."""
    site = Site(speedup=20.0)
    store = InMemoryStore()
    held: list[tuple[float, float, float, float]] = []  # wall clock, lat, lon, battery while paused
    statuses: list[Status] = []

    async def run() -> DispatchState:
        d = dispatcher(site, store)
        d.on_event = _pause_at_t1(d, Dispatcher.request_continue, 3.0)

        def on_telemetry(sortie: int, s: Snapshot) -> None:
            if store.state is not None and store.state.status == Status.PAUSED:
                held.append((time.monotonic(), s.latitude_deg, s.longitude_deg, s.battery_fraction))
                statuses.append(store.state.status)

        d.on_telemetry = on_telemetry
        return await d.run()

    try:
        state = asyncio.run(run())
    finally:
        site.close()
    assert state.status == Status.DONE, state.error
    kinds = [e.kind for e in store.events]
    assert kinds.count("paused") == 1 and kinds.count("continued") == 1
    assert kinds.index("paused") < kinds.index("continued")
    assert "vehicle failsafe" not in kinds
    paused = next(e for e in store.events if e.kind == "paused")
    continued = next(e for e in store.events if e.kind == "continued")
    # on from where it paused, past t1's inspection (item 5), not from the start
    assert continued.detail["mission_current"] >= paused.detail["mission_current"] > 5
    assert continued.detail["paused_s"] > 0
    settled = [h for h in held if h[0] >= held[0][0] + 1.0]  # PX4 brakes first, then holds
    assert len(settled) > 5
    lat, lon = settled[0][1:3]
    assert max(distance_m(lat, lon, h[1], h[2]) for h in settled) < 3.0
    assert settled[-1][3] <= settled[0][3]  # never recharged in the air
    if site.mock is not None:  # PX4 SIH's battery stops draining at SIM_BAT_MIN_PCT (50 %), long since
        assert settled[-1][3] < settled[0][3]  # the battery drains while it holds
    inspected = sorted(e.detail["tower"] for e in store.events if e.kind == "tower inspected")
    assert inspected == ["t1", "t2", "t3", "t4"]


def test_abort_while_paused_lands_at_the_nearest_hangar() -> None:
    """An abort of a paused dispatch flies the holding vehicle to the nearest hangar and lands it."""
    site = Site(speedup=20.0)
    store = InMemoryStore()

    async def run() -> DispatchState:
        d = dispatcher(site, store)
        d.on_event = _pause_at_t1(d, Dispatcher.request_abort, 0.5)
        return await d.run()

    try:
        state = asyncio.run(run())
    finally:
        site.close()
    assert state.status == Status.ABORTED, state.error
    kinds = [e.kind for e in store.events]
    assert "paused" in kinds and "continued" not in kinds
    landing = kinds.index("abort: landing at the nearest hangar")
    assert kinds.index("paused") < landing < kinds.index("abort: landed")


def _fly_paused_at_t1(site: Site) -> tuple[DispatchState, InMemoryStore]:
    """Dispatch the short line on `site`, pause it once t1 is inspected and never continue it."""
    store = InMemoryStore()

    async def run() -> DispatchState:
        d = dispatcher(site, store)
        d.on_event = _pause_at_t1(d, lambda _: None, 0.0)
        return await d.run()

    try:
        return asyncio.run(run()), store
    finally:
        site.close()


@pytest.mark.skipif(bool(EXTERNAL_URL), reason="drains a battery in the air: the mock only")
def test_a_vehicle_paused_and_never_continued_is_diverted_by_the_battery_check() -> None:
    """While paused the battery drains and the dispatcher's battery check still acts: a pause nobody
    continues ends with the vehicle diverted to the nearest hangar once the battery no longer covers
    the rest of the sortie with the reserve (before PX4's own levels), failed, not held until empty."""
    site = Site(speedup=200.0)
    state, store = _fly_paused_at_t1(site)
    assert state.status == Status.FAILED and state.error is not None
    assert "battery" in state.error and "nearest hangar" in state.error, state.error
    kinds = [e.kind for e in store.events]
    assert "continued" not in kinds and "vehicle failsafe" not in kinds
    assert kinds.index("paused") < kinds.index("diverted: landing at the nearest hangar")
    assert kinds.index("diverted: landing at the nearest hangar") < kinds.index("diverted: landed")
    assert site.mock is not None and site.mock.flight.on_ground
    assert site.mock.log.min_battery_in_air > 0.05  # never near empty (at 200x the way down costs some)


@pytest.mark.skipif(
    bool(EXTERNAL_URL), reason="sets PX4's battery levels and drains a battery: the mock only"
)
def test_a_critical_battery_while_paused_is_met_by_px4s_failsafe() -> None:
    """PX4's battery failsafe acts on a paused vehicle as on one in its mission: with its critical level
    at 60 % (above what the dispatcher's check waits for) and COM_LOW_BAT_ACT 3, the holding vehicle
    returns to its launch hangar; the dispatch fails saying PX4's failsafe took over, with the sortie to
    be flown again."""
    levels = {"BAT_LOW_THR": 0.7, "BAT_CRIT_THR": 0.6, "BAT_EMERGEN_THR": 0.05, "COM_LOW_BAT_ACT": 3}
    site = Site(speedup=200.0, params=levels)
    state, store = _fly_paused_at_t1(site)
    assert state.status == Status.FAILED and state.error is not None
    assert "failsafe took over" in state.error and "departure hangar 'A'" in state.error, state.error
    assert state.steps[0] == Step.PENDING
    kinds = [e.kind for e in store.events]
    assert "continued" not in kinds and "diverted: landing at the nearest hangar" not in kinds
    failsafe = next(e for e in store.events if e.kind == "vehicle failsafe")
    assert failsafe.detail["mode"] == "RETURN_TO_LAUNCH" and failsafe.detail["was"] == "HOLD"
    assert kinds.index("paused") < kinds.index("vehicle failsafe")
    said = [e.detail["text"] for e in store.events if e.kind == "vehicle says"]
    assert "Critical battery level: switching to RTL" in said
    assert site.mock is not None and site.mock.flight.on_ground
    assert distance_m(site.mock.flight.lat, site.mock.flight.lon, *site.at) < 2.0
