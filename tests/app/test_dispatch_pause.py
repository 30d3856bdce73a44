"""Pause and continue a flying dispatch through the API, on the mock autopilot over real UDP: the request
is stored (`pause_requested_at`) and the replica flying the dispatch acts on it."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import pytest

from mission.mock.autopilot import MockAutopilot
from tests.app.conftest import BOTH, Api, dispatch_until, fly_setup, mock_vehicle, wait_dispatch

pytestmark = BOTH


@pytest.fixture
def slow_vehicle() -> Iterator[MockAutopilot]:
    """The mock at 60x: a sortie (two towers, six minutes each) still lasts longer than a pause takes
    through the database."""
    with mock_vehicle(60) as mock:
        yield mock


def _kinds(api: Api, dispatch_id: int) -> list[str]:
    events = api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
    return [e["kind"] for e in events]


def _position(mock: MockAutopilot) -> Any:
    return mock.locked(lambda m: (m.flight.lat, m.flight.lon, m.battery.remaining))


def test_pause_holds_the_vehicle_and_continue_flies_to_done(api: Api, slow_vehicle: MockAutopilot) -> None:
    """A pause of a flying dispatch makes it paused with the vehicle holding still (its battery
    draining); a second pause and a continue of a dispatch not paused are 409; continue flies it to
    done; each is an event."""
    _, plan_id, vehicle_id = fly_setup(api, slow_vehicle, towers=2)
    dispatch_id, _ = dispatch_until(api, plan_id, vehicle_id, "airborne")
    refused = api.post(f"/dispatches/{dispatch_id}/continue", "dispatcher")
    assert refused.status_code == 409 and "not paused" in refused.json()["detail"]
    assert api.post(f"/dispatches/{dispatch_id}/pause", "viewer").status_code == 403
    asked = api.post(f"/dispatches/{dispatch_id}/pause", "dispatcher")
    assert asked.status_code == 202, asked.text
    assert asked.json()["pause_requested_at"] is not None
    again = api.post(f"/dispatches/{dispatch_id}/pause", "dispatcher")
    assert again.status_code == 409 and "paused already" in again.json()["detail"]
    paused = wait_dispatch(api, dispatch_id, {"paused", "done", "failed", "aborted"})
    assert paused["status"] == "paused", paused["error"]
    assert slow_vehicle.flight.mode == "hold"
    before = _position(slow_vehicle)
    time.sleep(1.0)
    after = _position(slow_vehicle)
    assert after[:2] == before[:2] and after[2] < before[2]
    assert api.post(f"/dispatches/{dispatch_id}/continue", "dispatcher").status_code == 202
    done = wait_dispatch(api, dispatch_id, {"done", "failed", "aborted"})
    assert done["status"] == "done", done["error"]
    kinds = _kinds(api, dispatch_id)
    assert kinds.count("paused") == kinds.count("continued") == 1
    assert kinds.index("paused") < kinds.index("continued")
    assert "vehicle failsafe" not in kinds
    late = api.post(f"/dispatches/{dispatch_id}/pause", "dispatcher")
    assert late.status_code == 409 and "only a flying dispatch" in late.json()["detail"]


def test_abort_while_paused_lands_and_ends_aborted(api: Api, slow_vehicle: MockAutopilot) -> None:
    """An abort of a paused dispatch lands the holding vehicle at the nearest hangar, ended aborted."""
    _, plan_id, vehicle_id = fly_setup(api, slow_vehicle, towers=2)
    dispatch_id, _ = dispatch_until(api, plan_id, vehicle_id, "airborne")
    assert api.post(f"/dispatches/{dispatch_id}/pause", "dispatcher").status_code == 202
    assert wait_dispatch(api, dispatch_id, {"paused", "done", "failed", "aborted"})["status"] == "paused"
    assert api.post(f"/dispatches/{dispatch_id}/abort", "dispatcher").status_code == 202
    ended = wait_dispatch(api, dispatch_id, {"done", "failed", "aborted"})
    assert ended["status"] == "aborted", ended["error"]
    kinds = _kinds(api, dispatch_id)
    assert kinds.index("paused") < kinds.index("abort: landed")


def test_a_dispatch_not_in_the_air_cannot_be_paused(api: Api, slow_vehicle: MockAutopilot) -> None:
    """Pause is 409 naming why for a dispatch whose vehicle is not in the air (taking off, or ended:
    the message names its state), continue is 409 for one not paused, and both are 404 for none."""
    _, plan_id, vehicle_id = fly_setup(api, slow_vehicle, towers=2)
    dispatch_id, _ = dispatch_until(api, plan_id, vehicle_id, "uploaded")
    early = api.post(f"/dispatches/{dispatch_id}/pause", "dispatcher")
    if early.status_code == 409:  # taking off; at 20x it may be airborne by now
        assert "not flying now" in early.json()["detail"]
    assert api.post("/dispatches/9999/pause", "dispatcher").status_code == 404
    api.post(f"/dispatches/{dispatch_id}/abort", "dispatcher")
    ended = wait_dispatch(api, dispatch_id, {"done", "failed", "aborted"})["status"]
    late = api.post(f"/dispatches/{dispatch_id}/pause", "dispatcher")
    assert late.status_code == 409
    assert late.json()["detail"] == f"dispatch {dispatch_id} is {ended}: only a flying dispatch can be paused"
    on = api.post(f"/dispatches/{dispatch_id}/continue", "dispatcher")
    assert on.status_code == 409 and f"is {ended}, not paused" in on.json()["detail"]
    assert api.post("/dispatches/9999/continue", "dispatcher").status_code == 404
