"""Uploads over real UDP against the mock with faults: loss, a lost final ACK, refusal, a dropped link."""

from __future__ import annotations

import asyncio
import socket
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mission.build import build_plan
from mission.dispatch import Dispatcher, SimulatedHangar
from mission.items import RawItem, same_mission
from mission.mock.autopilot import MockAutopilot
from mission.mock.faults import Faults
from mission.plan import MissionPlan
from mission.store import InMemoryStore, Status
from mission.vehicle import Vehicle, VehicleError
from tests.mission.conftest import start_mock, url_of

TRIES = 50
PAIRS = 10  # vehicle links uploading at the same time, each against its own mock
TOWERS = 2  # per mission: 15 items, so that 50 lossy uploads fit in well under a minute


def home_of(plan: MissionPlan) -> tuple[float, float, float]:
    h = plan.sorties[0].from_hangar
    return h.lat_deg, h.lon_deg, h.elevation_m


def stored(mock: MockAutopilot) -> list[RawItem]:
    return mock.locked(lambda m: list(m.store.items))  # type: ignore[return-value]


def test_uploads_at_20_percent_loss_each_way_never_report_falsely(paper_plan: MissionPlan) -> None:
    """50 uploads at 20 % loss each way: each success leaves the mission on the vehicle, each failure not."""
    sorties = [replace(s, towers=s.towers[:TOWERS]) for s in paper_plan.sorties[:2]]
    missions = [m.raw() for m in build_plan(replace(paper_plan, sorties=tuple(sorties)))]
    outcomes: list[tuple[bool, bool]] = []

    async def pair(seed: int) -> None:
        mock = start_mock(home_of(paper_plan), paper_plan, Faults(loss_in=0.2, loss_out=0.2, seed=seed))
        try:
            async with await Vehicle.connect(url_of(mock)) as v:
                for k in range(TRIES // PAIRS):
                    items = missions[k % 2]  # alternate, so a stale mission never passes for the new one
                    try:
                        await v.upload(items, attempts=5)
                        ok = True
                    except VehicleError:
                        ok = False
                    outcomes.append((ok, same_mission(stored(mock), items)))
        finally:
            mock.stop()

    async def main() -> None:
        asyncio.get_running_loop().set_default_executor(
            ThreadPoolExecutor(4 * PAIRS)
        )  # MAVSDK blocks one each
        await asyncio.gather(*(pair(seed) for seed in range(PAIRS)))

    asyncio.run(main())
    assert len(outcomes) == TRIES
    false_reports = [k for k, (ok, holds) in enumerate(outcomes) if ok != holds]
    assert false_reports == []
    assert sum(ok for ok, _ in outcomes) == TRIES


def _dropping(mock: MockAutopilot, kind: str) -> Callable[[mavlink.MAVLink_message], None]:
    send = mock.link.send

    def filtered(msg: mavlink.MAVLink_message) -> None:
        if msg.get_type() != kind:
            send(msg)

    return filtered


def test_a_lost_final_ack_is_a_verified_success(paper_plan: MissionPlan) -> None:
    """When every MISSION_ACK is lost MAVSDK times out, but the download proves the upload succeeded."""
    mock = start_mock(home_of(paper_plan), paper_plan)
    items = build_plan(paper_plan)[0].raw()
    mock.store._send = _dropping(mock, "MISSION_ACK")  # the vehicle stores the mission; its ACKs vanish

    async def main() -> None:
        async with await Vehicle.connect(url_of(mock)) as v:
            report = await v.upload(items)
            assert report.verified_by_download and report.attempts == 1

    try:
        asyncio.run(main())
    finally:
        mock.stop()
    assert same_mission(stored(mock), items)


def test_a_refused_item_is_reported_as_a_refusal_without_retry(paper_plan: MissionPlan) -> None:
    """A vehicle answering item 3 with MAV_MISSION_DENIED gives an error naming the refusal, tried once."""
    mock = start_mock(home_of(paper_plan), paper_plan, Faults(refuse_item=3))

    async def main() -> None:
        async with await Vehicle.connect(url_of(mock)) as v:
            with pytest.raises(VehicleError, match="refused") as info:
                await v.upload(build_plan(paper_plan)[0].raw(), attempts=3)
            assert info.value.step == "mission upload" and info.value.result == "DENIED"

    try:
        asyncio.run(main())
    finally:
        mock.stop()
    assert mock.store.uploads_started == 1 and stored(mock) == []


def test_a_link_dropped_mid_upload_fails_clearly_and_the_dispatch_can_be_retried(
    paper_plan: MissionPlan,
) -> None:
    """The link dies after item 5 of the first upload: the dispatch fails naming the upload step; once
    the link is back, running the same dispatch again flies the plan to the end."""
    drop_s = 6.0
    mock = start_mock(home_of(paper_plan), paper_plan, Faults(drop_link_at_item=5, drop_link_s=drop_s))
    store = InMemoryStore()

    def dispatch() -> Dispatcher:
        return Dispatcher(
            paper_plan, url_of(mock), store, SimulatedHangar(0.2), upload_attempts=1, flight_timeout_s=60
        )

    try:
        first = asyncio.run(dispatch().run())
        assert first.status == Status.FAILED and first.error is not None
        assert "sortie 1: mission upload failed" in first.error
        assert stored(mock) == []
        while mock.link.is_dead():
            time.sleep(0.1)
        second = asyncio.run(dispatch().run())
    finally:
        mock.stop()
    assert second.status == Status.DONE, second.error
    assert len(mock.log.missions) == len(paper_plan.sorties)


def test_a_delayed_link_still_uploads(paper_plan: MissionPlan) -> None:
    """With every message to the ground station 200 ms late, the upload still succeeds."""
    mock = start_mock(home_of(paper_plan), paper_plan, Faults(delay_s=0.2))
    items = build_plan(paper_plan)[0].raw()

    async def main() -> None:
        async with await Vehicle.connect(url_of(mock)) as v:
            await v.upload(items)

    try:
        asyncio.run(main())
    finally:
        mock.stop()
    assert same_mission(stored(mock), items)


def test_the_mock_can_also_call_the_ground_station_like_px4_sitl(paper_plan: MissionPlan) -> None:
    """With --listen udpout://HOST:PORT the mock sends to a ground station listening on udpin://HOST:PORT."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    home = home_of(paper_plan)
    mock = MockAutopilot(f"udpout://127.0.0.1:{port}", home, paper_plan.uav).start()

    async def main() -> tuple[float, float, float]:
        async with await Vehicle.connect(f"udpin://127.0.0.1:{port}") as v:
            return await v.home()

    try:
        lat, lon, alt = asyncio.run(main())
    finally:
        mock.stop()
    assert (lat, lon) == pytest.approx(home[:2], abs=1e-6) and alt == pytest.approx(home[2], abs=0.01)


def test_closing_after_a_cancelled_upload_waits_for_mavsdk_instead_of_crashing(
    paper_plan: MissionPlan,
) -> None:
    """A task cancelled mid-upload (the service stopping) leaves MAVSDK's upload running in its thread;
    closing the vehicle then must wait for it, not free the plugin under it (a segfault). With every
    message from the vehicle 100 ms late an upload of 8 items takes about a second, so each of three
    cancels lands mid-upload; then a new link uploads normally."""
    mock = start_mock(home_of(paper_plan), paper_plan, Faults(delay_s=0.1))
    items = build_plan(paper_plan)[0].raw()[:8]

    async def cancel_mid_upload() -> bool:
        vehicle = await Vehicle.connect(url_of(mock))
        upload = asyncio.create_task(vehicle.upload(items, attempts=1))
        await asyncio.sleep(0.3)
        upload.cancel()
        with pytest.raises(asyncio.CancelledError):
            await upload
        await vehicle.close()
        return True

    async def upload_again() -> None:
        async with await Vehicle.connect(url_of(mock)) as v:
            await v.upload(items)

    try:
        for _ in range(3):
            assert asyncio.run(cancel_mid_upload())
        asyncio.run(upload_again())
    finally:
        mock.stop()
    assert same_mission(stored(mock), items)
