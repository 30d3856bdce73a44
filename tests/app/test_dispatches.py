"""Dispatches through the API: a done plan flown on the mock autopilot over real UDP, its state and
events in the database; abort in flight; plans that cannot be flown are refused."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import update
from sqlalchemy.exc import IntegrityError

from app import db
from app.main import create_app
from app.models import Dispatch, Plan
from mission.mock.autopilot import MockAutopilot
from mission.mock.fleet import MockFleet
from mission.plan import UavProfile
from tests.app.conftest import (
    BOTH,
    HOME,
    Api,
    dispatch_until,
    fly_setup,
    mock_vehicle,
    service_settings,
    small_line,
    wait_dispatch,
)
from tests.app.solvers import sortie_per_tower
from tests.app.test_plans import post_plan, wait_for

pytestmark = BOTH


@pytest.fixture
def vehicle() -> Iterator[MockAutopilot]:
    """The mock at 500x, in hangar 1."""
    with mock_vehicle(500) as mock:
        yield mock


def test_a_done_plan_flies_to_done_with_its_events_stored(api: Api, vehicle: MockAutopilot) -> None:
    """POST /dispatches flies every sortie; the stored state ends done and every tower was inspected."""
    _, plan_id, vehicle_id = fly_setup(api, vehicle, towers=2)
    body = {"plan_id": plan_id, "vehicle_id": vehicle_id}
    assert api.post("/dispatches", "planner", json=body).status_code == 403
    started = api.post("/dispatches", "dispatcher", json=body)
    assert started.status_code == 202, started.text
    dispatch = wait_dispatch(api, started.json()["id"], {"done", "failed", "aborted"})
    assert dispatch["status"] == "done", dispatch["error"]
    assert dispatch["state"]["steps"] == ["done", "done"]
    assert "status" not in dispatch["state"] and "error" not in dispatch["state"]  # stored once, beside it
    events = api.get(f"/dispatches/{dispatch['id']}/events", params={"limit": 1000}).json()["data"]
    assert sorted(e["detail"]["tower"] for e in events if e["kind"] == "tower inspected") == ["0", "1"]
    assert [e["sortie"] for e in events if e["kind"] == "landed"] == [1, 2]
    assert len(vehicle.log.missions) == 2
    assert api.get("/dispatches", params={"vehicle_id": vehicle_id, "status": "done"}).json()["count"] == 1


def test_two_vehicles_fly_two_dispatches_at_once(api: Api) -> None:
    """Two vehicles of one mock process, two lines 3 km apart, two plans and two dispatches posted one
    after the other: both fly at the same time to done, each vehicle only its own line's missions."""
    made = [small_line(api, towers=2, name=f"line {k}", east_deg=0.03 * k) for k in range(2)]
    homes = [(HOME[0], HOME[1] + 0.03 * k, HOME[2]) for k in range(2)]
    endpoints = [("udpin://127.0.0.1:0", home) for home in homes]
    with MockFleet(endpoints, UavProfile(15, 1800, 0.2), speedup=200, swap_s=30) as fleet:
        dispatch_ids = []
        for k, (m, mock) in enumerate(zip(made, fleet.vehicles, strict=True)):
            plan_id = post_plan(api, m, start_hangar_id=m["hangar_ids"][0]).json()["id"]
            assert wait_for(api, plan_id, {"done", "failed"})["status"] == "done"
            url = f"udpout://127.0.0.1:{mock.address[1]}"
            body = {"name": f"quad {k + 1}", "connection_url": url, "uav_profile_id": m["uav_profile_id"]}
            body["home_hangar_id"] = m["hangar_ids"][0]  # where its mock stands
            vehicle_id = api.post("/vehicles", "dispatcher", json=body).json()["id"]
            made[k] |= {"plan_id": plan_id, "vehicle_id": vehicle_id}
        for m in made:
            body = {"plan_id": m["plan_id"], "vehicle_id": m["vehicle_id"]}
            started = api.post("/dispatches", "dispatcher", json=body)
            assert started.status_code == 202, started.text
            dispatch_ids.append(started.json()["id"])
        flying = []
        for dispatch_id in dispatch_ids:
            dispatch = wait_dispatch(api, dispatch_id, {"done", "failed", "aborted"})
            assert dispatch["status"] == "done", dispatch["error"]
            events = api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
            times = [datetime.fromisoformat(e["time"]) for e in events if e["kind"] in ("started", "landed")]
            flying.append((min(times), max(times)))
    assert max(a for a, _ in flying) < min(b for _, b in flying), f"one flew after the other: {flying}"
    for k, mock in enumerate(fleet.vehicles):
        assert mock.log.missions
        for item in (i for mission in mock.log.missions for i in mission if (i.x, i.y) != (0, 0)):
            east = item.y / 1e7 - HOME[1]
            assert abs(east - 0.03 * k) < 0.005, (k, item)  # its own line, 3 km from the other
        for lat, lon, _ in mock.log.landings:
            assert abs(lon - homes[k][1]) < 0.001, (k, lat, lon)


def test_a_plan_for_a_known_vehicle_is_priced_at_its_parameters(api: Api, vehicle: MockAutopilot) -> None:
    """A dispatch stores the PX4 parameters the vehicle reports; a plan made for that vehicle is priced
    at them (the profile's 15 m/s capped at its MPC_XY_VEL_MAX, its climb and landing speeds) and starts
    where it stands, not at its home hangar; a vehicle of another profile is a 422 naming vehicle_id."""
    made, plan_id, vehicle_id = fly_setup(api, vehicle, towers=2)
    body = {"plan_id": plan_id, "vehicle_id": vehicle_id}
    done = wait_dispatch(
        api, api.post("/dispatches", "dispatcher", json=body).json()["id"], {"done", "failed"}
    )
    assert done["status"] == "done", done["error"]
    params = api.get(f"/vehicles/{vehicle_id}").json()["flight_params"]
    assert params["MPC_XY_VEL_MAX"] == vehicle.params.get("MPC_XY_VEL_MAX") and "read_at" in params
    home = made["hangar_ids"][1]
    api.patch(f"/vehicles/{vehicle_id}", "dispatcher", json={"home_hangar_id": home})
    slow = {"MPC_XY_VEL_MAX": 9.0, "MPC_Z_V_AUTO_UP": 2.0, "MPC_Z_VEL_MAX_UP": 2.0}
    vehicle.locked(lambda m: [m.params.set(k, v) for k, v in slow.items()])
    again = wait_dispatch(
        api, api.post("/dispatches", "dispatcher", json=body).json()["id"], {"done", "failed"}
    )
    assert again["status"] == "done", again["error"]  # and the vehicle reported its new parameters
    priced = post_plan(api, made, vehicle_id=vehicle_id).json()["id"]
    plan = wait_for(api, priced, {"done", "failed"})
    instance = api.get(f"/plans/{priced}/instance").json()
    assert instance["uav"]["cruise_speed_mps"] == 9.0 and instance["flight"]["climb_mps"] == 2.0
    stands = api.get(f"/vehicles/{vehicle_id}").json()["hangar_id"]
    assert plan["start_hangar_id"] == stands != home
    profile = {"name": "other", "cruise_speed_mps": 10, "endurance_s": 900, "reserve_fraction": 0.2}
    other = api.post("/uav-profiles", "dispatcher", json=profile)
    wrong = post_plan(api, {**made, "uav_profile_id": other.json()["id"]}, vehicle_id=vehicle_id)
    assert wrong.status_code == 422 and wrong.json()["errors"][0]["field"] == "vehicle_id"


def test_abort_in_flight_lands_and_ends_aborted(api: Api, vehicle: MockAutopilot) -> None:
    """While a dispatch flies the vehicle takes no other (409); aborting it ends it aborted, landed in
    the nearest hangar, where a plan of what it left (`after_dispatch_id`) starts."""
    made, plan_id, vehicle_id = fly_setup(api, vehicle, towers=3)
    dispatch_id, _ = dispatch_until(api, plan_id, vehicle_id, "airborne")
    body = {"plan_id": plan_id, "vehicle_id": vehicle_id}
    busy = api.post("/dispatches", "dispatcher", json=body)
    assert busy.status_code == 409
    assert api.post(f"/dispatches/{dispatch_id}/abort", "dispatcher").status_code == 202
    dispatch = wait_dispatch(api, dispatch_id, {"aborted", "failed", "done"})
    assert dispatch["status"] == "aborted", dispatch["error"]
    assert api.post(f"/dispatches/{dispatch_id}/abort", "dispatcher").status_code == 409
    events = api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
    landed_in = next(e["detail"]["hangar"] for e in events if e["kind"] == "abort: landed")
    rest = post_plan(api, made, after_dispatch_id=dispatch_id)
    assert rest.status_code == 202, rest.text
    names = {h: api.get(f"/hangars/{h}").json()["name"] for h in made["hangar_ids"]}
    assert names[api.get(f"/plans/{rest.json()['id']}").json()["start_hangar_id"]] == landed_in


def test_one_active_dispatch_per_vehicle_is_enforced_by_the_database(api: Api, db_url: str) -> None:
    """Two requests racing to dispatch two plans to one vehicle: one is accepted, the other is 409
    naming it; the database itself refuses a second active dispatch of the vehicle, whoever inserts it
    (another replica), and takes one again once the first has ended."""
    made = small_line(api, towers=2)
    plans = [post_plan(api, made, seed=k).json()["id"] for k in range(2)]
    for plan_id in plans:
        assert wait_for(api, plan_id, {"done", "failed"})["status"] == "done"
    body = {"name": "far", "connection_url": "udpout://127.0.0.1:9", "uav_profile_id": made["uav_profile_id"]}
    body["home_hangar_id"] = made["hangar_ids"][0]
    vehicle_id = api.post("/vehicles", "dispatcher", json=body).json()["id"]  # nobody answers there
    barrier = threading.Barrier(2)

    def dispatch(plan_id: int) -> Any:
        barrier.wait()
        return api.post("/dispatches", "dispatcher", json={"plan_id": plan_id, "vehicle_id": vehicle_id})

    with ThreadPoolExecutor(2) as pool:
        answers = list(pool.map(dispatch, plans))
    codes = sorted(a.status_code for a in answers)
    assert codes == [202, 409], [a.text for a in answers]
    won = next(a for a in answers if a.status_code == 202).json()["id"]
    lost = next(a for a in answers if a.status_code == 409).json()
    assert f"vehicle {vehicle_id} is flying dispatch {won}" in lost["detail"]

    sessions = db.session_factory(db.make_engine(db_url))
    with sessions() as session, pytest.raises(IntegrityError):  # another replica, past any check
        session.add(Dispatch(plan_id=plans[1], vehicle_id=vehicle_id, status="running", replica="other"))
        session.commit()
    assert wait_dispatch(api, won, {"failed", "done", "aborted"})["status"] == "failed"  # no vehicle answered
    again = api.post("/dispatches", "dispatcher", json={"plan_id": plans[1], "vehicle_id": vehicle_id})
    assert again.status_code == 202, again.text


@pytest.fixture
def slow_vehicle() -> Iterator[MockAutopilot]:
    """The mock at 50x: a sortie lasts seconds, longer than an abort takes through the database."""
    with mock_vehicle(50) as mock:
        yield mock


def test_an_abort_asked_of_another_replica_reaches_the_one_flying(
    api: Api, db_url: str, slow_vehicle: MockAutopilot
) -> None:
    """Replica B (another service on the same database) is asked to abort a dispatch replica A flies:
    B starts no dispatcher of its own, A sees the request, lands the vehicle at the nearest hangar and
    ends the dispatch aborted, once (nothing overwrites it)."""
    _, plan_id, vehicle_id = fly_setup(api, slow_vehicle, towers=3)
    dispatch_id, _ = dispatch_until(api, plan_id, vehicle_id, "airborne")
    other = create_app(service_settings(db_url, replica_name="replica-b"), solve=sortie_per_tower)
    with TestClient(other) as b:
        asked = b.post(f"/dispatches/{dispatch_id}/abort", headers=api.headers("dispatcher"))
        assert asked.status_code == 202, asked.text
        assert asked.json()["abort_requested_at"] is not None
        assert not other.state.dispatch_runner._tasks  # B flies nothing
        dispatch = wait_dispatch(api, dispatch_id, {"aborted", "failed", "done"})
        time.sleep(1.5)  # a second writer, if there were one, would have written by now
        again = b.get(f"/dispatches/{dispatch_id}", headers=api.headers("viewer")).json()
    assert dispatch["status"] == again["status"] == "aborted", dispatch["error"]
    events = api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
    kinds = [e["kind"] for e in events]
    assert kinds.count("dispatch aborted") == 1 and kinds.count("abort: landed") == 1


def test_plans_that_cannot_be_flown_are_refused(api: Api, db_url: str) -> None:
    """A failed plan, a missing plan or a missing vehicle is 422 naming the field; nothing is stored."""
    made = small_line(api, towers=1)
    body = {"name": "v", "connection_url": "udpout://127.0.0.1:9", "uav_profile_id": made["uav_profile_id"]}
    body["home_hangar_id"] = made["hangar_ids"][0]
    vehicle_id = api.post("/vehicles", "dispatcher", json=body).json()["id"]
    plan_id = post_plan(api, made).json()["id"]
    wait_for(api, plan_id, {"done"})
    bad_vehicle = api.post("/dispatches", "dispatcher", json={"plan_id": plan_id, "vehicle_id": 999})
    assert bad_vehicle.json()["errors"][0]["field"] == "vehicle_id"
    bad_plan = api.post("/dispatches", "dispatcher", json={"plan_id": 999, "vehicle_id": vehicle_id})
    assert bad_plan.json()["errors"][0]["field"] == "plan_id"
    with db.session_factory(db.make_engine(db_url))() as session:
        session.execute(update(Plan).where(Plan.id == plan_id).values(status="failed"))
        session.commit()
    failed = api.post("/dispatches", "dispatcher", json={"plan_id": plan_id, "vehicle_id": vehicle_id})
    assert failed.status_code == 422 and "only a done plan can be flown" in failed.json()["detail"]
    assert api.get("/dispatches").json()["count"] == 0


def test_a_plan_flies_as_it_was_made_and_a_line_changed_since_is_refused(api: Api) -> None:
    """The flyable plan is built once, with the plan: a tower made taller afterwards does not change the
    plan's mission files, and a dispatch of it is 422 naming the change (plan it again), nothing stored."""
    made = small_line(api, towers=2)
    plan_id = post_plan(api, made).json()["id"]
    assert wait_for(api, plan_id, {"done", "failed"})["status"] == "done"
    body = {"name": "v", "connection_url": "udpout://127.0.0.1:9", "uav_profile_id": made["uav_profile_id"]}
    body["home_hangar_id"] = made["hangar_ids"][0]
    vehicle_id = api.post("/vehicles", "dispatcher", json=body).json()["id"]
    before = api.get(f"/plans/{plan_id}/missions/1", params={"format": "wpl"}).text
    tower = api.get("/towers", params={"line_id": made["line_id"], "limit": 1}).json()["data"][0]
    taller = api.patch(f"/towers/{tower['id']}", "dispatcher", json={"height_m": tower["height_m"] + 15})
    assert taller.status_code == 200, taller.text
    assert api.get(f"/plans/{plan_id}/missions/1", params={"format": "wpl"}).text == before
    refused = api.post("/dispatches", "dispatcher", json={"plan_id": plan_id, "vehicle_id": vehicle_id})
    assert refused.status_code == 422, refused.text
    detail = refused.json()["detail"]
    assert f"the line changed since plan {plan_id} was made" in detail and "plan it again" in detail
    assert f"tower {tower['number']} ground" in detail and f"-> {tower['height_m'] + 15:g} m" in detail
    assert api.get("/dispatches").json()["count"] == 0


def test_a_dispatch_cut_by_a_restart_resumes_to_done(db_url: str, vehicle: MockAutopilot) -> None:
    """The service stops while a dispatch flies; the next start resumes it from its stored state, and it
    ends done without flying a finished sortie again."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from tests.app.conftest import make_keys, service_settings
    from tests.app.solvers import sortie_per_tower

    keys = make_keys(db_url)
    with TestClient(create_app(service_settings(db_url), solve=sortie_per_tower)) as client:
        api = Api(client, keys)
        _, plan_id, vehicle_id = fly_setup(api, vehicle, towers=3)
        dispatch_id = api.post(
            "/dispatches", "dispatcher", json={"plan_id": plan_id, "vehicle_id": vehicle_id}
        ).json()["id"]
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            state = api.get(f"/dispatches/{dispatch_id}").json()["state"]
            if state is not None and state["steps"][0] == "done":
                break
            time.sleep(0.02)
    with TestClient(create_app(service_settings(db_url), solve=sortie_per_tower)) as client:
        api = Api(client, keys)
        interrupted = api.get(f"/dispatches/{dispatch_id}").json()
        assert interrupted["state"]["steps"][0] == "done"
        dispatch = wait_dispatch(api, dispatch_id, {"done", "failed", "aborted"})
        events = api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
    assert dispatch["status"] == "done", dispatch["error"]
    assert "dispatch resumed" in [e["kind"] for e in events]
    assert [e["sortie"] for e in events if e["kind"] == "landed"] == [1, 2, 3]


def test_a_failed_dispatch_resumes_and_flies_only_the_sorties_it_left(
    api: Api, vehicle: MockAutopilot
) -> None:
    """The vehicle goes away after sortie 1: the dispatch fails and its last telemetry is no longer live.
    Resumed on the vehicle that came back, it flies only the sorties it left (each sortie lands once)
    and ends done; only a failed dispatch can be resumed (409)."""
    _, plan_id, vehicle_id = fly_setup(api, vehicle, towers=3)
    dispatch_id, _ = dispatch_until(api, plan_id, vehicle_id, "done")
    vehicle.stop()  # sortie 1 done; every sortie of the test plan departs from and returns to HOME
    failed = wait_dispatch(api, dispatch_id, {"done", "failed", "aborted"})
    assert failed["status"] == "failed", failed
    assert failed["state"]["steps"][0] == "done" and failed["state"]["steps"][2] == "pending"
    assert failed["telemetry"] is not None and failed["telemetry"]["live"] is False
    assert api.post(f"/dispatches/{dispatch_id}/resume", "planner").status_code == 403

    back = MockAutopilot("udpin://127.0.0.1:0", HOME, UavProfile(15, 1800, 0.2), speedup=500, swap_s=30)
    back.start()
    try:
        url = f"udpout://127.0.0.1:{back.address[1]}"
        patched = api.patch(f"/vehicles/{vehicle_id}", "dispatcher", json={"connection_url": url})
        assert patched.status_code == 200, patched.text
        resumed = api.post(f"/dispatches/{dispatch_id}/resume", "dispatcher")
        assert resumed.status_code == 202, resumed.text
        assert resumed.json()["status"] == "pending" and resumed.json()["error"] is None
        again = api.post(f"/dispatches/{dispatch_id}/resume", "dispatcher")
        assert again.status_code == 409 and "only a failed dispatch" in again.json()["detail"]
        done = wait_dispatch(api, dispatch_id, {"done", "failed", "aborted"})
    finally:
        back.stop()
    assert done["status"] == "done", done["error"]
    assert done["telemetry"]["live"] is False
    events = api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
    kinds = [e["kind"] for e in events]
    assert kinds.count("dispatch failed") == 1
    assert kinds.index("dispatch failed") < kinds.index("dispatch resumed")
    assert [e["sortie"] for e in events if e["kind"] == "landed"] == [1, 2, 3]
    # the vehicle went away during sortie 2 or before it: that one perhaps uploaded to both, none twice
    assert len(vehicle.log.missions) + len(back.log.missions) <= 4 and len(back.log.missions) >= 1
    finished = api.post(f"/dispatches/{dispatch_id}/resume", "dispatcher")
    assert finished.status_code == 409 and "is done" in finished.json()["detail"]


def test_a_new_dispatch_of_a_plan_continues_where_the_failed_one_stopped(
    api: Api, vehicle: MockAutopilot
) -> None:
    """A plan being flown cannot be dispatched again (409). Once its dispatch failed after sortie 1, a
    new dispatch of the plan continues it: it flies sorties 2.. only and ends done, with every tower
    inspected; the failed one can no longer be resumed (409); `from_start` flies every sortie. A plan
    `after_dispatch_id` the failed one covers the towers it did not inspect, from where its vehicle
    landed."""
    made, plan_id, vehicle_id = fly_setup(api, vehicle, towers=3)
    body = {"plan_id": plan_id, "vehicle_id": vehicle_id}
    dispatch_id, _ = dispatch_until(api, plan_id, vehicle_id, "done")
    other = {
        "name": "quad 2",
        "connection_url": "udpout://127.0.0.1:9",
        "uav_profile_id": made["uav_profile_id"],
        "home_hangar_id": made["hangar_ids"][0],
    }
    other_id = api.post("/vehicles", "dispatcher", json=other).json()["id"]
    twice = api.post("/dispatches", "dispatcher", json={**body, "vehicle_id": other_id})
    assert twice.status_code == 409 and f"being flown by dispatch {dispatch_id}" in twice.json()["detail"]
    vehicle.stop()
    failed = wait_dispatch(api, dispatch_id, {"done", "failed", "aborted"})
    assert failed["status"] == "failed" and failed["state"]["steps"][0] == "done", failed

    # what it left can be planned: only the towers it did not inspect, from the hangar it stands in
    default = post_plan(api, made, after_dispatch_id=dispatch_id)
    if failed["telemetry"]["landed_state"] == "ON_GROUND":  # it stood in H1: the plan starts there
        assert default.status_code == 202, default.text
    else:  # the link died as sortie 2 took off: where it stands is not known
        assert default.status_code == 422 and "in no hangar: name start_hangar_id" in default.json()["detail"]
    left = post_plan(api, made, after_dispatch_id=dispatch_id, start_hangar_id=made["hangar_ids"][0])
    assert left.status_code == 202, left.text
    rest = wait_for(api, left.json()["id"], {"done", "failed"})
    assert rest["status"] == "done" and rest["start_hangar_id"] == made["hangar_ids"][0], rest
    planned = sorted(t for s in rest["result"]["sorties"] for t in s["towers"])
    assert planned == sorted({"0", "1", "2"} - set(failed["state"]["inspected"])) and len(planned) < 3
    assert rest["metrics"]["after_dispatch_id"] == dispatch_id
    unknown = post_plan(api, made, after_dispatch_id=999)
    assert unknown.status_code == 422 and "after_dispatch_id: dispatch 999" in unknown.json()["detail"]

    back = MockAutopilot("udpin://127.0.0.1:0", HOME, UavProfile(15, 1800, 0.2), speedup=500, swap_s=30)
    back.start()
    try:
        # the lost vehicle is unavailable until an operator says it stands in hangar 1 again
        url = f"udpout://127.0.0.1:{back.address[1]}"
        placed = {"connection_url": url, "state": "docked", "hangar_id": made["hangar_ids"][0]}
        assert api.patch(f"/vehicles/{vehicle_id}", "dispatcher", json=placed).status_code == 200
        created = api.post("/dispatches", "dispatcher", json=body)
        assert created.status_code == 202, created.text
        assert created.json()["continues_id"] == dispatch_id
        stale = api.post(f"/dispatches/{dispatch_id}/resume", "dispatcher")
        assert stale.status_code == 409 and "dispatched again since" in stale.json()["detail"]
        done = wait_dispatch(api, created.json()["id"], {"done", "failed", "aborted"})
        assert done["status"] == "done", done["error"]
        events = api.get(f"/dispatches/{done['id']}/events", params={"limit": 1000}).json()["data"]
        landed = [e["sortie"] for e in events if e["kind"] == "landed"]
        assert landed[0] >= 2 and landed == list(range(landed[0], 4))
        assert sorted(done["state"]["inspected"]) == ["0", "1", "2"]
        assert len(back.log.missions) == len(landed)

        again = api.post("/dispatches", "dispatcher", json={**body, "from_start": True})
        assert again.status_code == 202 and again.json()["continues_id"] is None
        repeat = wait_dispatch(api, again.json()["id"], {"done", "failed", "aborted"})
        assert repeat["status"] == "done", repeat["error"]
        assert len(back.log.missions) == len(landed) + 3
    finally:
        back.stop()


def test_the_vehicles_telemetry_is_stored_while_it_flies(api: Api, vehicle: MockAutopilot) -> None:
    """GET /dispatches/{id} carries the vehicle's latest report: in the air with a draining battery while
    a sortie flies, and at the end on the ground, disarmed, at the last sortie's arrival hangar."""
    from mission.geodesy import distance_m

    _, plan_id, vehicle_id = fly_setup(api, vehicle, towers=3)
    body = {"plan_id": plan_id, "vehicle_id": vehicle_id}
    dispatch_id = api.post("/dispatches", "dispatcher", json=body).json()["id"]
    seen: list[dict[str, Any]] = []
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        d = api.get(f"/dispatches/{dispatch_id}").json()
        if d["telemetry"] is not None and (not seen or d["telemetry"] != seen[-1]):
            seen.append(d["telemetry"])
        if d["status"] not in ("pending", "running"):
            break
        time.sleep(0.05)
    assert d["status"] == "done", d["error"]
    flying = [t for t in seen if t["landed_state"] == "IN_AIR"]
    assert flying and all(t["armed"] for t in flying)
    assert min(t["battery_fraction"] for t in flying) < 1.0
    assert {t["sortie"] for t in flying} <= set(range(1, len(d["state"]["steps"]) + 1))
    last = d["telemetry"]
    assert last == seen[-1]
    assert (last["landed_state"], last["armed"], last["sortie"]) == (
        "ON_GROUND",
        False,
        len(d["state"]["steps"]),
    )
    plan = api.get(f"/plans/{plan_id}").json()
    to = plan["result"]["sorties"][-1]["to"]
    hangar = next(
        f["geometry"]["coordinates"]
        for f in api.get(f"/plans/{plan_id}/geojson").json()["features"]
        if f["properties"]["kind"] == "hangar" and f["properties"]["id"] == to
    )
    assert distance_m(last["latitude_deg"], last["longitude_deg"], hangar[1], hangar[0]) < 10.0


def test_telemetry_is_written_on_changes_and_at_most_once_an_interval_otherwise(
    api: Api, db_url: str
) -> None:
    """The recorder writes the first snapshot and every landed-state, arming or sortie change, drops
    repeats within the interval and snapshots without a position, and stores an unknown battery as null."""
    from app.jobs.dispatching import TelemetryRecorder
    from app.models import Dispatch
    from mission.vehicle import Snapshot

    made = small_line(api, towers=1)
    plan_id = post_plan(api, made).json()["id"]
    wait_for(api, plan_id, {"done"})
    body = {"name": "v", "connection_url": "udpout://127.0.0.1:9", "uav_profile_id": made["uav_profile_id"]}
    body["home_hangar_id"] = made["hangar_ids"][0]
    vehicle_id = api.post("/vehicles", "dispatcher", json=body).json()["id"]
    engine = db.make_engine(db_url)
    sessions = db.session_factory(engine)
    with sessions() as session:
        row = Dispatch(plan_id=plan_id, vehicle_id=vehicle_id, status="done", replica="test")
        session.add(row)
        session.commit()
        dispatch_id = row.id

    def stored() -> dict[str, Any] | None:
        with sessions() as session:
            row = session.get(Dispatch, dispatch_id)
            assert row is not None
            return row.telemetry

    def snap(
        landed: str = "IN_AIR", armed: bool = True, lat: float = -17.4, battery: float = 0.9
    ) -> Snapshot:
        return Snapshot(lat, -66.15, 2600.0, battery, landed, armed, 3, 9, True)

    record = TelemetryRecorder(sessions, dispatch_id, vehicle_id, interval_s=3600)
    record(1, snap(lat=float("nan")))
    assert stored() is None
    record(1, snap(battery=float("nan")))
    first = stored()
    assert first is not None and first["battery_fraction"] is None and first["sortie"] == 1
    record(1, snap(lat=-17.401, battery=0.8))
    assert stored() == first  # same state within the interval: not written
    record(1, snap("ON_GROUND", True, battery=0.7))
    assert stored()["landed_state"] == "ON_GROUND" and stored()["battery_fraction"] == 0.7  # type: ignore[index]
    record(1, snap("ON_GROUND", False))
    assert stored()["armed"] is False  # type: ignore[index]
    record(2, snap("ON_GROUND", False))
    assert stored()["sortie"] == 2  # type: ignore[index]
    engine.dispose()


def test_a_service_stopped_during_an_upload_shuts_down_cleanly_and_resumes(db_url: str) -> None:
    """The service stops while MAVSDK is uploading sortie 1 (every vehicle message 100 ms late, so the
    upload takes seconds): shutdown waits for MAVSDK's call instead of freeing the link under it (a
    segfault before), and the next start flies the dispatch to done."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from mission.mock.faults import Faults
    from tests.app.conftest import make_keys, service_settings
    from tests.app.solvers import sortie_per_tower

    mock = MockAutopilot(
        "udpin://127.0.0.1:0",
        HOME,
        UavProfile(15, 1800, 0.2),
        speedup=500,
        swap_s=30,
        faults=Faults(delay_s=0.1),
    ).start()
    keys = make_keys(db_url)
    try:
        with TestClient(create_app(service_settings(db_url), solve=sortie_per_tower)) as client:
            api = Api(client, keys)
            _, plan_id, vehicle_id = fly_setup(api, mock, towers=2)
            dispatch_id, kinds = dispatch_until(api, plan_id, vehicle_id, "pre-flight ok")
            assert "uploaded" not in kinds, "the upload ended before the service stopped"
        with TestClient(create_app(service_settings(db_url), solve=sortie_per_tower)) as client:
            dispatch = wait_dispatch(
                Api(client, keys), dispatch_id, {"done", "failed", "aborted"}, timeout=120
            )
    finally:
        mock.stop()
    assert dispatch["status"] == "done", dispatch["error"]
