"""Several mock vehicles in one process (`mission.mock.fleet`): each its own endpoint, system id, home
and battery, flying its own mission at the same time as the others."""

from __future__ import annotations

import asyncio
from datetime import datetime

import pytest

from mission.build import build_plan
from mission.dispatch import Dispatcher, SimulatedHangar
from mission.geodesy import distance_m
from mission.mock.fleet import MockFleet
from mission.plan import MissionPlan
from mission.store import InMemoryStore, Status
from mission.vehicle import Vehicle
from tests.mission.conftest import LINARES_B1
from tests.mission.test_flights import GROUND_M, short_plan

pytestmark = pytest.mark.vehicle
# Two short lines 3 km apart (0.034° of longitude at 38° N), one per vehicle.
SITES = [LINARES_B1, (LINARES_B1[0], LINARES_B1[1] + 0.034)]


def _url(fleet: MockFleet, k: int) -> str:
    return f"udpout://127.0.0.1:{fleet.vehicles[k].address[1]}"


def _flying(store: InMemoryStore) -> tuple[datetime, datetime]:
    """Wall-clock times of the dispatch's first sortie start and its last landing."""
    started = [datetime.fromisoformat(e.at) for e in store.events if e.kind == "started"]
    landed = [datetime.fromisoformat(e.at) for e in store.events if e.kind == "landed"]
    return min(started), max(landed)


def _points(plan: MissionPlan) -> set[tuple[int, int]]:
    """The positions (degrees * 1e7) of the plan's mission items that have one."""
    return {(i.x, i.y) for m in build_plan(plan) for i in m.raw() if (i.x, i.y) != (0, 0)}


def _near(plan: MissionPlan, lat: float, lon: float) -> float:
    """Metres from (lat, lon) to the nearest hangar of `plan`."""
    return min(distance_m(lat, lon, h.lat_deg, h.lon_deg) for h in plan.hangars)


def test_a_fleet_has_one_system_id_and_one_home_per_vehicle() -> None:
    """Vehicle k answers MAVSDK as system k, on its own port, with its own home."""
    homes = [(*site, GROUND_M + 10 * k) for k, site in enumerate(SITES)]
    plan = short_plan(SITES[0], GROUND_M)
    with MockFleet([("udpin://127.0.0.1:0", h) for h in homes], plan.uav, speedup=10) as fleet:

        async def identify(k: int) -> tuple[int, tuple[float, float, float]]:
            async with await Vehicle.connect(_url(fleet, k)) as v:
                return await v.system.get_system_id(), await v.home()

        async def both() -> list[tuple[int, tuple[float, float, float]]]:
            return list(await asyncio.gather(identify(0), identify(1)))

        seen = asyncio.run(both())
        assert len({v.address for v in fleet.vehicles}) == 2
    assert [sysid for sysid, _ in seen] == [1, 2]
    for (_, home), expected in zip(seen, homes, strict=True):
        assert home[:2] == pytest.approx(expected[:2], abs=1e-6)
        assert home[2] == pytest.approx(expected[2], abs=0.01)


def test_two_vehicles_of_one_mock_fly_their_own_missions_at_the_same_time() -> None:
    """Two dispatches on two vehicles of one mock process, run together, both end done; each vehicle
    reached only its own missions' points and landed at its own hangars, and the two flew at once."""
    plans = [short_plan(site, GROUND_M) for site in SITES]
    endpoints = [("udpin://127.0.0.1:0", (*site, GROUND_M)) for site in SITES]
    stores = [InMemoryStore(), InMemoryStore()]
    with MockFleet(endpoints, plans[0].uav, speedup=50, swap_s=1.0) as fleet:

        async def both() -> list[object]:
            runs = [
                Dispatcher(plan, _url(fleet, k), store, SimulatedHangar(0.5), flight_timeout_s=60.0).run()
                for k, (plan, store) in enumerate(zip(plans, stores, strict=True))
            ]
            return list(await asyncio.gather(*runs))

        states = asyncio.run(both())
    for state in states:
        assert state.status == Status.DONE, state.error  # type: ignore[attr-defined]
    for k, (mock, plan) in enumerate(zip(fleet.vehicles, plans, strict=True)):
        other = plans[1 - k]
        assert len(mock.log.missions) == len(plan.sorties)
        assert mock.log.reached, "the vehicle reached its mission's items"
        reached = {(item.x, item.y) for item, _ in mock.log.reached} - {(0, 0)}
        assert reached <= _points(plan) and not reached & _points(other), k
        for lat, lon, _ in mock.log.landings:
            assert _near(plan, lat, lon) < 5, (k, lat, lon)
    (start_a, end_a), (start_b, end_b) = (_flying(s) for s in stores)
    assert max(start_a, start_b) < min(end_a, end_b), "the two vehicles flew at the same time"
