"""Whole dispatches over real UDP: paper20 flown sortie after sortie, restart in the middle, abort."""

from __future__ import annotations

import asyncio
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mission.build import build_plan
from mission.checks import Limits
from mission.dispatch import Dispatcher, SimulatedHangar, fingerprint
from mission.geodesy import distance_m
from mission.items import same_mission
from mission.mock.faults import Faults
from mission.plan import MissionPlan
from mission.store import (
    DispatchEvent,
    DispatchState,
    DispatchStore,
    InMemoryStore,
    JsonFileStore,
    Status,
    Step,
)
from mission.vehicle import Vehicle
from tests.mission.conftest import EXTERNAL_URL, Endpoint, start_mock, url_of

FLIGHT_TIMEOUT_S = None if EXTERNAL_URL else 60.0


def dispatcher(plan: MissionPlan, url: str, store: DispatchStore, **kw: Any) -> Dispatcher:
    """A dispatcher with a quick simulated hangar and flight timeouts fit for the sped-up mock."""
    return Dispatcher(plan, url, store, SimulatedHangar(0.2), flight_timeout_s=FLIGHT_TIMEOUT_S, **kw)


def test_paper20_flies_every_sortie_to_done(flight: tuple[Endpoint, MissionPlan]) -> None:
    """paper20 flies all five sorties: every tower inspected, battery never under the reserve, done."""
    endpoint, plan = flight
    store = InMemoryStore()
    state = asyncio.run(dispatcher(plan, endpoint.url, store).run())
    assert state.status == Status.DONE, state.error
    assert state.steps == [Step.DONE] * len(plan.sorties)
    inspected = [e.detail["tower"] for e in store.events if e.kind == "tower inspected"]
    assert sorted(inspected) == sorted(t.id for t in plan.towers)
    landed = [e for e in store.events if e.kind == "landed"]
    assert [e.detail["hangar"] for e in landed] == [s.to_hangar.id for s in plan.sorties]
    assert all(e.detail["battery_min"] is not None for e in landed)  # battery was seen in the air
    assert min(e.detail["battery_min"] for e in landed) >= plan.uav.reserve_fraction
    if endpoint.mock is not None:
        log = endpoint.mock.log
        assert len(log.missions) == len(plan.sorties)
        assert log.min_battery_in_air >= plan.uav.reserve_fraction
        for mission, accepted in zip(build_plan(plan), log.missions, strict=True):
            assert same_mission(accepted, mission.raw())
        reached = {(item.x, item.y) for item, _ in log.reached}
        for mission in build_plan(plan):
            for ins in mission.inspections:
                item = mission.raw()[ins.item_index]
                assert (item.x, item.y) in reached, f"tower {ins.tower.id} not reached"


def test_restart_mid_flight_resumes_at_the_right_sortie(
    flight: tuple[Endpoint, MissionPlan], tmp_path: Path
) -> None:
    """Killed while sortie 3 is airborne, a new dispatcher follows sortie 3 without re-flying 1 to 3,
    and once done, running it again flies nothing."""
    endpoint, plan = flight
    store = JsonFileStore(tmp_path / "dispatch.json")

    async def first_run() -> None:
        task: asyncio.Task[object] | None = None

        def on_event(event: DispatchEvent) -> None:
            if event.kind == "airborne" and event.sortie == 3 and task is not None:
                task.cancel()

        task = asyncio.create_task(dispatcher(plan, endpoint.url, store, on_event=on_event).run())
        with pytest.raises(asyncio.CancelledError):
            await task

    asyncio.run(first_run())
    stored = store.load()
    assert stored is not None and stored.steps[:3] == [Step.DONE, Step.DONE, Step.AIRBORNE]
    state = asyncio.run(dispatcher(plan, endpoint.url, store).run())
    assert state.status == Status.DONE, state.error
    events = store.events()
    resumed = [k for k, e in enumerate(events) if e.kind == "dispatch resumed"]
    assert len(resumed) == 1 and events[resumed[0]].sortie == 3
    after = events[resumed[0] :]
    assert [e.sortie for e in after if e.kind == "uploaded"] == [4, 5]
    assert [e.sortie for e in after if e.kind == "landed"] == [3, 4, 5]
    if endpoint.mock is not None:
        assert len(endpoint.mock.log.missions) == len(plan.sorties)
    again = asyncio.run(dispatcher(plan, endpoint.url, store).run())
    assert again.status == Status.DONE
    assert store.events()[-1].kind == "dispatch done"  # nothing else happened: no "dispatch resumed"
    if endpoint.mock is not None:
        assert len(endpoint.mock.log.missions) == len(plan.sorties)


def test_abort_lands_at_the_nearest_hangar(flight: tuple[Endpoint, MissionPlan]) -> None:
    """An abort during the first inspection lands the vehicle at the hangar nearest to it."""
    endpoint, plan = flight
    store = InMemoryStore()

    async def run() -> DispatchState:
        d = dispatcher(plan, endpoint.url, store)

        def on_event(event: DispatchEvent) -> None:
            if event.kind == "tower inspected":
                d.request_abort()

        d.on_event = on_event
        return await d.run()

    state = asyncio.run(run())
    assert state.status == Status.ABORTED
    diverted = [e for e in store.events if e.kind == "abort: landed"]
    assert len(diverted) == 1
    assert not any(e.kind == "uploaded" and e.sortie == 2 for e in store.events)
    if endpoint.mock is not None:
        lat, lon, _ = endpoint.mock.log.landings[-1]
        hangar = next(h for h in plan.hangars if h.id == diverted[0].detail["hangar"])
        assert distance_m(lat, lon, hangar.lat_deg, hangar.lon_deg) < 5.0  # the mock really landed there
    chosen = next(e for e in store.events if e.kind == "abort: landing at the nearest hangar")
    lat, lon = chosen.detail["from_lat_lon"]
    nearest = min(plan.hangars, key=lambda h: distance_m(lat, lon, h.lat_deg, h.lon_deg))
    assert chosen.detail["hangar"] == nearest.id == diverted[0].detail["hangar"]


class Walls:
    """Flat ground at 0 m with a wall 150 m high and 30 m thick around each hangar, 100 m out: every
    straight way down to a hangar from outside crosses one (`GroundProfile`, sampled every 5 m)."""

    def __init__(self, plan: MissionPlan):
        self.hangars = [(h.lat_deg, h.lon_deg) for h in plan.hangars]

    def z(self, lat: float, lon: float) -> float:
        near = min(distance_m(lat, lon, *h) for h in self.hangars)
        return 150.0 if 100.0 <= near <= 130.0 else 0.0

    def profile(self, lat1: float, lon1: float, lat2: float, lon2: float) -> np.ndarray:
        n = max(2, int(distance_m(lat1, lon1, lat2, lon2) / 5) + 2)
        return np.array(
            [self.z(lat1 + t * (lat2 - lat1), lon1 + t * (lon2 - lon1)) for t in np.linspace(0, 1, n)]
        )


def test_an_abort_over_terrain_flies_over_it_to_the_hangar(paper_plan: MissionPlan) -> None:
    """With a DEM, the way down from an abort keeps the terrain clearance: the landing mission flies via
    points 20 m over the wall around the nearest hangar, and the vehicle lands in that hangar."""
    if EXTERNAL_URL:
        pytest.skip("the walls are made up: only the mock flies through them")
    h = paper_plan.sorties[0].from_hangar
    mock = start_mock((h.lat_deg, h.lon_deg, h.elevation_m), paper_plan)
    store = InMemoryStore()

    async def run() -> DispatchState:
        d = dispatcher(paper_plan, url_of(mock), store)

        def on_event(event: DispatchEvent) -> None:
            if event.kind == "tower inspected":
                d.limits = Limits(terrain=Walls(paper_plan))  # the missions were checked without it
                d.request_abort()

        d.on_event = on_event
        return await d.run()

    try:
        state = asyncio.run(run())
    finally:
        mock.stop()
    assert state.status == Status.ABORTED, state.error
    chosen = next(e for e in store.events if e.kind == "abort: landing at the nearest hangar")
    via = chosen.detail["via"]
    assert isinstance(via, list) and via and all(alt >= 150.0 + 20.0 for _, _, alt in via)
    assert [it.z for it in mock.log.missions[-1][: len(via)]] == pytest.approx(
        [alt for *_, alt in via], abs=0.01
    )
    hangar = next(h for h in paper_plan.hangars if h.id == chosen.detail["hangar"])
    lat, lon, _ = mock.log.landings[-1]
    assert distance_m(lat, lon, hangar.lat_deg, hangar.lon_deg) < 5.0


def test_a_failing_check_sends_nothing(paper_plan: MissionPlan) -> None:
    """A plan whose missions break a limit fails before the vehicle is even contacted."""
    store = InMemoryStore()
    state = asyncio.run(
        dispatcher(paper_plan, "udpout://127.0.0.1:9", store, limits=Limits(max_height_m=30.0)).run()
    )
    assert state.status == Status.FAILED
    assert state.error is not None and "ceiling" in state.error
    assert not any(e.kind == "uploaded" for e in store.events)


def test_a_store_of_other_missions_is_refused(paper_plan: MissionPlan) -> None:
    """Resuming with a store that holds another plan's dispatch is an error that says so."""
    store = InMemoryStore()
    asyncio.run(dispatcher(paper_plan, "udpout://127.0.0.1:9", store, limits=Limits(max_height_m=30.0)).run())
    other = replace(paper_plan, sorties=paper_plan.sorties[::-1])
    with pytest.raises(ValueError, match="other missions"):
        asyncio.run(dispatcher(other, "udpout://127.0.0.1:9", store).run())


def test_an_unreachable_vehicle_fails_with_the_connect_step(paper_plan: MissionPlan) -> None:
    """No autopilot on the URL: the dispatch fails naming the connect step, and can be retried."""
    store = InMemoryStore()
    d = Dispatcher(paper_plan, "udpout://127.0.0.1:9", store, SimulatedHangar(0), connect_timeout_s=1.0)
    state = asyncio.run(d.run())
    assert state.status == Status.FAILED and state.error is not None
    assert state.error.startswith("connect failed")


def test_low_battery_after_landing_blocks_the_next_sortie(paper_plan: MissionPlan) -> None:
    """Without a swap the next sortie does not start: the pre-flight check names the battery."""
    if EXTERNAL_URL:
        pytest.skip("needs the mock's swap time")
    h = paper_plan.sorties[0].from_hangar
    mock = start_mock((h.lat_deg, h.lon_deg, h.elevation_m), paper_plan, swap_s=float("inf"))
    try:
        store = InMemoryStore()
        d = dispatcher(paper_plan, url_of(mock), store, battery_wait_s=1.0)
        state = asyncio.run(d.run())
    finally:
        mock.stop()
    assert state.status == Status.FAILED and state.error is not None
    assert "pre-flight" in state.error and "sortie 2 needs" in state.error
    assert state.steps[0] == Step.DONE and state.steps[1] == Step.PENDING


def test_a_new_dispatch_continues_after_the_sorties_an_earlier_one_finished(paper_plan: MissionPlan) -> None:
    """The first dispatch stops before sortie 2 (no battery swap); a new one of the same plan, with an
    empty store and `continues` the first's state, flies sorties 2.. only: sortie 1 is not uploaded
    again, its towers count as inspected without a second event, the dispatch ends done."""
    if EXTERNAL_URL:
        pytest.skip("needs the mock's swap time")
    h = paper_plan.sorties[0].from_hangar
    mock = start_mock((h.lat_deg, h.lon_deg, h.elevation_m), paper_plan, swap_s=float("inf"))
    try:
        first = asyncio.run(dispatcher(paper_plan, url_of(mock), InMemoryStore(), battery_wait_s=1.0).run())
        assert first.status == Status.FAILED and first.steps[:2] == [Step.DONE, Step.PENDING]
        mock.locked(lambda m: setattr(m, "swap_s", 0.0))
        store = InMemoryStore()
        state = asyncio.run(dispatcher(paper_plan, url_of(mock), store, continues=first).run())
    finally:
        mock.stop()
    assert state.status == Status.DONE, state.error
    assert len(mock.log.missions) == len(paper_plan.sorties)  # sortie 1 once, by the first dispatch
    started = next(e for e in store.events if e.kind == "dispatch started")
    assert started.detail == {"flown_before": [1]} and started.sortie == 2
    towers = [str(e.detail["tower"]) for e in store.events if e.kind == "tower inspected"]
    first_towers = [t.id for t in paper_plan.sorties[0].towers]
    assert sorted(towers + first_towers) == sorted(t.id for t in paper_plan.towers)
    assert sorted(state.inspected) == sorted(t.id for t in paper_plan.towers)


def test_a_dispatch_of_other_missions_is_not_continued(paper_plan: MissionPlan) -> None:
    earlier = DispatchState("plan 1", "0123456789abcdef", [Step.DONE] * len(paper_plan.sorties))
    d = dispatcher(paper_plan, "udpout://127.0.0.1:9", InMemoryStore(), continues=earlier)
    with pytest.raises(ValueError, match="flew other missions"):
        asyncio.run(d.run())


def test_abort_after_a_restart_lands_the_flying_vehicle(flight: tuple[Endpoint, MissionPlan]) -> None:
    """With the dispatcher gone mid-flight, `abort` from a new one lands the vehicle at the nearest hangar."""
    endpoint, plan = flight
    if endpoint.mock is not None:  # at 1000x the sortie could end before the new dispatcher connects
        endpoint.mock.speedup = 100.0
    store = InMemoryStore()
    samples: list[tuple[int, float]] = []

    async def crash_in_flight() -> None:
        task: asyncio.Task[object] | None = None

        def on_event(event: DispatchEvent) -> None:
            if event.kind == "tower inspected" and task is not None:
                task.cancel()

        d = dispatcher(plan, endpoint.url, store, on_event=on_event)
        d.on_telemetry = lambda sortie, s: samples.append((sortie, s.battery_fraction))
        task = asyncio.create_task(d.run())
        with pytest.raises(asyncio.CancelledError):
            await task

    asyncio.run(crash_in_flight())
    assert samples and {k for k, _ in samples} == {1}
    state = asyncio.run(dispatcher(plan, endpoint.url, store).abort())
    assert state.status == Status.ABORTED, state.error
    landed = [e for e in store.events if e.kind == "abort: landed"]
    assert len(landed) == 1
    if endpoint.mock is not None:
        hangar = next(h for h in plan.hangars if h.id == landed[0].detail["hangar"])
        lat, lon, _ = endpoint.mock.log.landings[-1]
        assert distance_m(lat, lon, hangar.lat_deg, hangar.lon_deg) < 5.0
        assert len(endpoint.mock.log.missions) == 2  # the sortie, then the landing mission


def test_a_battery_draining_faster_than_planned_diverts_to_the_nearest_hangar(
    paper_plan: MissionPlan,
) -> None:
    """A pack draining twice as fast: once the rest of sortie 1 no longer fits the battery above the
    reserve, the vehicle is turned to the nearest hangar before the battery fails it and lands there
    (no emergency landing in the field); the dispatch fails saying why, where it landed and which
    towers were not inspected, each named in a "towers skipped" event."""
    if EXTERNAL_URL:
        pytest.skip("needs the mock's battery fault")
    h = paper_plan.sorties[0].from_hangar
    mock = start_mock((h.lat_deg, h.lon_deg, h.elevation_m), paper_plan, Faults(battery_factor=2.0))
    store = InMemoryStore()
    try:
        state = asyncio.run(dispatcher(paper_plan, url_of(mock), store).run())
    finally:
        mock.stop()
    assert state.status == Status.FAILED and state.error is not None
    assert (
        state.error.startswith("sortie 1: the battery is at ") and "drains faster than planned" in state.error
    )
    assert "landed at the nearest hangar" in state.error, state.error
    diverted = next(e for e in store.events if e.kind == "diverted: landing at the nearest hangar")
    hangar = next(x for x in paper_plan.hangars if x.id == diverted.detail["hangar"])
    lat, lon, _ = mock.log.landings[-1]
    assert distance_m(lat, lon, hangar.lat_deg, hangar.lon_deg) < 10.0  # landed in the hangar
    assert not any("Emergency battery" in text for _, _, text in mock.log.statustexts)
    inspected = {e.detail["tower"] for e in store.events if e.kind == "tower inspected"}
    skipped = next(e for e in store.events if e.kind == "towers skipped").detail["towers"]
    assert set(skipped) == {t.id for t in paper_plan.towers} - inspected and skipped


def test_a_sortie_that_landed_during_the_outage_is_not_flown_again(
    flight: tuple[Endpoint, MissionPlan],
) -> None:
    """Killed in flight, restarted after the vehicle landed: sortie 1 is recorded landed, not re-uploaded."""
    endpoint, plan = flight
    if endpoint.mock is None:
        pytest.skip("needs the mock's flight log to see the landing happen during the outage")
    mock = endpoint.mock
    store = InMemoryStore()
    last_tower = plan.sorties[0].towers[-1].id

    async def crash_in_flight() -> None:
        task: asyncio.Task[object] | None = None

        def on_event(event: DispatchEvent) -> None:
            if event.kind == "tower inspected" and event.detail["tower"] == last_tower and task is not None:
                task.cancel()

        task = asyncio.create_task(dispatcher(plan, endpoint.url, store, on_event=on_event).run())
        with pytest.raises(asyncio.CancelledError):
            await task

    asyncio.run(crash_in_flight())
    for _ in range(400):  # the vehicle lands while nobody watches (a few seconds at most)
        if mock.log.landings and not mock.flight.armed:
            break
        time.sleep(0.05)
    else:
        pytest.fail("the vehicle did not land on its own")
    assert store.load().steps[0] == Step.AIRBORNE  # type: ignore[union-attr]

    async def resume() -> DispatchState:
        d = dispatcher(plan, endpoint.url, store)
        d.on_event = lambda e: d.request_abort() if e.kind == "done" else None
        return await d.run()

    state = asyncio.run(resume())
    assert state.steps[0] == Step.DONE and state.status == Status.ABORTED
    landed = [e for e in store.events if e.kind == "landed"]
    assert len(landed) == 1 and landed[0].detail == {"resumed": True}
    assert len(mock.log.missions) == 1


class Killed(Exception):
    """The dispatching process died (raised by `DiesBeforeSavingStarted`)."""


class DiesBeforeSavingStarted(InMemoryStore):
    """A store whose process dies just after the vehicle was told to start sortie `sortie`, before
    that step is saved: the stored state still says UPLOADED while the vehicle takes off."""

    def __init__(self, sortie: int):
        super().__init__()
        self.sortie = sortie

    def save(self, state: DispatchState) -> None:
        k = self.sortie - 1
        if state.steps[k] == Step.STARTED and self.state is not None and self.state.steps[k] == Step.UPLOADED:
            raise Killed
        super().save(state)


def _die_before_saving_started(plan: MissionPlan, url: str, sortie: int) -> DiesBeforeSavingStarted:
    store = DiesBeforeSavingStarted(sortie)
    with pytest.raises(Killed):
        asyncio.run(dispatcher(plan, url, store).run())
    assert store.load().steps[sortie - 1] == Step.UPLOADED  # type: ignore[union-attr]
    return store


def test_a_sortie_started_but_not_saved_as_started_is_followed_not_flown_again(
    flight: tuple[Endpoint, MissionPlan],
) -> None:
    """Killed between starting sortie 2 and saving that: the resumed dispatch finds the vehicle taking
    off with sortie 2's mission, follows it, and flies every sortie once."""
    endpoint, plan = flight
    store = _die_before_saving_started(plan, endpoint.url, 2)
    resumed = InMemoryStore()
    resumed.state, resumed.events = store.state, store.events
    state = asyncio.run(dispatcher(plan, endpoint.url, resumed).run())
    assert state.status == Status.DONE, state.error
    assert [e.sortie for e in resumed.events if e.kind == "uploaded"] == [1, 2, 3, 4, 5]
    assert [e.sortie for e in resumed.events if e.kind == "landed"] == [1, 2, 3, 4, 5]
    if endpoint.mock is not None:
        assert len(endpoint.mock.log.missions) == len(plan.sorties)


def test_a_sortie_flown_while_the_dispatcher_was_dead_after_starting_it_is_not_flown_again(
    flight: tuple[Endpoint, MissionPlan],
) -> None:
    """Killed between starting sortie 1 and saving that, restarted after the vehicle landed at the
    arrival hangar: sortie 1 is recorded landed from what the vehicle shows, not re-uploaded."""
    endpoint, plan = flight
    if endpoint.mock is None:
        pytest.skip("needs the mock's flight log to see the landing happen during the outage")
    mock = endpoint.mock
    store = _die_before_saving_started(plan, endpoint.url, 1)
    for _ in range(400):
        if mock.log.landings and not mock.flight.armed:
            break
        time.sleep(0.05)
    else:
        pytest.fail("the vehicle did not land on its own")
    resumed = InMemoryStore()
    resumed.state, resumed.events = store.state, store.events

    async def resume() -> DispatchState:
        d = dispatcher(plan, endpoint.url, resumed)
        d.on_event = lambda e: d.request_abort() if e.kind == "done" else None
        return await d.run()

    state = asyncio.run(resume())
    assert state.steps[0] == Step.DONE and state.status == Status.ABORTED, state.error
    landed = [e for e in resumed.events if e.kind == "landed"]
    assert len(landed) == 1 and landed[0].detail == {"resumed": True}
    assert len(mock.log.missions) == 1


def test_a_sortie_armed_but_never_started_is_started_on_resume(flight: tuple[Endpoint, MissionPlan]) -> None:
    """The process died between arming and starting sortie 1: the vehicle stands armed at the hangar with
    the mission on board. The resumed dispatch starts it (no second upload) and flies the plan to done."""
    endpoint, plan = flight
    if endpoint.mock is None:
        pytest.skip("needs the mock's mission log to count uploads")
    items = build_plan(plan)[0].raw()

    async def arm_only() -> None:
        async with await Vehicle.connect(endpoint.url) as v:
            await v.upload(items)
            await v.action.arm()

    asyncio.run(arm_only())
    store = InMemoryStore()
    store.state = DispatchState(
        plan.name, fingerprint(build_plan(plan)), [Step.UPLOADED] + [Step.PENDING] * (len(plan.sorties) - 1)
    )
    state = asyncio.run(dispatcher(plan, endpoint.url, store).run())
    assert state.status == Status.DONE, state.error
    started = [e for e in store.events if e.kind == "started"]
    assert started[0].sortie == 1 and started[0].detail == {"resumed": True, "restarted": True}
    assert len(endpoint.mock.log.missions) == len(plan.sorties)  # sortie 1 was uploaded once, by arm_only
