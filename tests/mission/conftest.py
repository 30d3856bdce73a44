"""Shared fixtures of the mission tests: paper20 placed near Linares, and a vehicle to fly it on.

The flight tests start the mock autopilot in-process, unless TOWERPATROL_TEST_VEHICLE_URL names another
endpoint (e.g. a PX4 SITL): then they lay the test line around that vehicle's home position.
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import AsyncIterator, Iterator
from contextlib import asynccontextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, System

from mission.dispatch import Dispatcher, SimulatedHangar
from mission.mock.autopilot import MockAutopilot
from mission.mock.faults import Faults
from mission.plan import MissionPlan, from_evaluation, place_instance
from mission.store import DispatchState, InMemoryStore
from mission.vehicle import Vehicle
from planner import Instance, evaluate, read_instance

ROOT = Path(__file__).resolve().parents[2]
PAPER20 = ROOT / "planner" / "instances" / "paper20.json"
# Table 5 of the paper, alpha = 1: a feasible route over all 20 towers in five sorties.
PAPER_ROUTE = [
    "I",
    "7",
    "16",
    "2",
    "4",
    "I",
    "5",
    "3",
    "12",
    "17",
    "III",
    "6",
    "10",
    "13",
    "8",
    "III",
    "11",
    "18",
    "19",
    "14",
    "II",
    "15",
    "1",
    "20",
    "9",
    "I",
]
# Base station B1 near Linares, Spain (data/lines/linares_stations.csv, MIT licence).
LINARES_B1 = (38.13938122615778, -3.17298200110402)
SPEEDUP = 1000.0
EXTERNAL_URL = os.environ.get("TOWERPATROL_TEST_VEHICLE_URL")


@pytest.fixture(scope="session")
def paper20_local() -> Instance:
    return read_instance(PAPER20)


def paper_plan_at(local: Instance, origin: tuple[float, float], ground_m: float = 0.0) -> MissionPlan:
    """paper20 with its start hangar I at `origin`, flown along the paper's alpha = 1 route."""
    inst = place_instance(local, origin, anchor="I")
    return from_evaluation(inst, evaluate(inst, PAPER_ROUTE), ground_elevation_m=ground_m)


@pytest.fixture(scope="session")
def paper_plan(paper20_local: Instance) -> MissionPlan:
    return paper_plan_at(paper20_local, LINARES_B1)


@dataclass
class Endpoint:
    """Where the flight tests fly: a URL, the in-process mock (None for an external vehicle), home."""

    url: str
    mock: MockAutopilot | None
    home: tuple[float, float, float]


def start_mock(
    home: tuple[float, float, float],
    plan: MissionPlan,
    faults: Faults | None = None,
    speedup: float = SPEEDUP,
    swap_s: float = 120.0,
    params: dict[str, float] | None = None,
) -> MockAutopilot:
    """A mock autopilot on a free port, standing at `home`, with PX4 `params` set over its defaults."""
    return MockAutopilot(
        "udpin://127.0.0.1:0", home, plan.uav, speedup=speedup, swap_s=swap_s, faults=faults, params=params
    ).start()


def url_of(mock: MockAutopilot) -> str:
    return f"udpout://127.0.0.1:{mock.address[1]}"


async def _home_of(url: str) -> tuple[float, float, float]:
    async with await Vehicle.connect(url) as v:
        return await v.home()


@pytest.fixture()
def flight(paper20_local: Instance, paper_plan: MissionPlan) -> Iterator[tuple[Endpoint, MissionPlan]]:
    """A vehicle and the paper plan laid out around it."""
    if EXTERNAL_URL:
        home = asyncio.run(_home_of(EXTERNAL_URL))
        yield Endpoint(EXTERNAL_URL, None, home), paper_plan_at(paper20_local, home[:2], home[2])
        return
    h = paper_plan.sorties[0].from_hangar
    home = (h.lat_deg, h.lon_deg, h.elevation_m)
    mock = start_mock(home, paper_plan)
    try:
        yield Endpoint(url_of(mock), mock, home), paper_plan
    finally:
        mock.stop()


@asynccontextmanager
async def mavsdk_to(mock: MockAutopilot) -> AsyncIterator[System]:
    """A MAVSDK ground station connected to `mock`."""
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await sdk.add_any_connection(f"udpout://127.0.0.1:{mock.address[1]}")
    system = await sdk.first_autopilot(timeout_s=10)
    assert system is not None
    try:
        yield system
    finally:
        sdk.destroy()


def dispatch_on_mock(
    plan: MissionPlan, faults: Faults, params: dict[str, float], speedup: float, **dispatcher: Any
) -> tuple[DispatchState, InMemoryStore, MockAutopilot]:
    """Dispatch `plan` to its end on a mock standing at its start hangar, with `faults` and PX4 `params`."""
    h = plan.sorties[0].from_hangar
    mock = start_mock((h.lat_deg, h.lon_deg, h.elevation_m), plan, faults, speedup=speedup, params=params)
    store = InMemoryStore()
    d = Dispatcher(plan, url_of(mock), store, SimulatedHangar(0.2), flight_timeout_s=60.0, **dispatcher)
    try:
        state = asyncio.run(d.run())
    finally:
        mock.stop()
    return state, store, mock
