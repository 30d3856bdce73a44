"""A start the vehicle refuses on the ground, flown on the mock's refused-start fault (not a `vehicle`
test: PX4 cannot be told to refuse)."""

from __future__ import annotations

import asyncio

import pytest

from mission.mock.autopilot import MISSION_NOT_POSSIBLE
from mission.mock.faults import Faults
from mission.store import InMemoryStore, Status
from tests.mission.test_flights import Site, dispatcher


@pytest.mark.parametrize(("refusals", "done"), [(2, True), (3, False)])
def test_a_start_the_vehicle_refuses_on_the_ground_is_tried_again(refusals: int, done: bool) -> None:
    """PX4 refuses a start for passing reasons too (seen in CI: "No manual control input", "No valid
    mission available" just after an upload): two refusals, and the third start flies the sortie; three
    (every attempt), and the dispatch fails with the vehicle's words and leaves it disarmed."""
    site = Site(faults=Faults(refuse_starts=refusals))
    try:
        store = InMemoryStore()
        state = asyncio.run(dispatcher(site, store, start_retry_s=0.2).run())
        assert site.mock is not None
        armed = site.mock.flight.armed
    finally:
        site.close()
    refused = [e for e in store.events if e.kind == "start refused"]
    assert [e.detail["attempt"] for e in refused] == list(range(1, min(refusals, 2) + 1))
    assert all(MISSION_NOT_POSSIBLE in e.detail["said"] for e in refused)
    if done:
        assert state.status == Status.DONE, state.error
        assert state.inspected == ["t1", "t2", "t3", "t4"]
    else:
        assert state.status == Status.FAILED and state.error is not None
        assert state.error.startswith("sortie 1: take-off failed: the vehicle refused the mission")
        assert MISSION_NOT_POSSIBLE in state.error and not state.inspected
        assert not armed
