"""Where every vehicle is: its state after a dispatch, plans that start where it stands (or ferry it),
dispatches refused from elsewhere, an operator's PATCH, and migration 0016."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from sqlalchemy import func, select, text

from app import db
from app.models import Dispatch
from mission.mock.autopilot import MockAutopilot
from planner import evaluate, parse_instance
from tests.app.conftest import BOTH, Api, fly_setup, mock_vehicle, small_line, wait_dispatch
from tests.app.test_plans import post_plan, wait_for

pytestmark = BOTH
NOBODY = "udpout://127.0.0.1:9"


@pytest.fixture
def vehicle() -> Iterator[MockAutopilot]:
    """The mock at 500x, in hangar 1."""
    with mock_vehicle(500) as mock:
        yield mock


def add_vehicle(api: Api, made: dict[str, Any], home: int | None, name: str = "quad") -> dict[str, Any]:
    body = {"name": name, "connection_url": NOBODY, "uav_profile_id": made["uav_profile_id"]}
    created = api.post("/vehicles", "dispatcher", json=body | {"home_hangar_id": home})
    assert created.status_code == 201, created.text
    return dict(created.json())


def test_a_flown_dispatch_leaves_the_vehicle_docked_where_it_landed(api: Api, vehicle: MockAutopilot) -> None:
    """A vehicle never flown stands docked in its home hangar, never seen; after a dispatch flies its
    plan it is docked in the hangar of the last landing, with its battery and the time it was seen."""
    made, plan_id, vehicle_id = fly_setup(api, vehicle, towers=2)
    before = api.get(f"/vehicles/{vehicle_id}").json()
    assert (before["state"], before["hangar_id"]) == ("docked", made["hangar_ids"][0])
    assert before["last_seen_at"] is None and before["battery_pct"] is None
    started = api.post("/dispatches", "dispatcher", json={"plan_id": plan_id, "vehicle_id": vehicle_id})
    assert started.status_code == 202, started.text
    dispatch = wait_dispatch(api, started.json()["id"], {"done", "failed", "aborted"})
    assert dispatch["status"] == "done", dispatch["error"]
    last = api.get(f"/plans/{plan_id}").json()["result"]["sorties"][-1]["to"]
    names = {api.get(f"/hangars/{h}").json()["name"]: h for h in made["hangar_ids"]}
    after = api.get(f"/vehicles/{vehicle_id}").json()
    assert (after["state"], after["hangar_id"]) == ("docked", names[last])
    assert after["last_seen_at"] is not None and 0 < after["battery_pct"] <= 100
    assert after["position"]["lat_deg"] == pytest.approx(
        api.get(f"/hangars/{names[last]}").json()["lat"], abs=1e-3
    )
    kinds = [e["kind"] for e in api.get(f"/dispatches/{dispatch['id']}/events").json()["data"]]
    assert "airborne" in kinds  # it was flying in between


def test_a_plan_for_a_vehicle_starts_where_it_stands(api: Api) -> None:
    """With vehicle_id and no start the plan starts in the hangar the vehicle stands in (not its home);
    another start is planned with a warning naming both; a vehicle in no hangar of the line is 422."""
    made = small_line(api, towers=2)
    h1, h2 = made["hangar_ids"]
    v = add_vehicle(api, made, home=h1)
    assert api.patch(f"/vehicles/{v['id']}", "dispatcher", json={"hangar_id": h2}).status_code == 200
    plain = post_plan(api, made, vehicle_id=v["id"])
    assert plain.status_code == 202 and plain.json()["warnings"] == []
    assert wait_for(api, plain.json()["id"], {"done", "failed"})["start_hangar_id"] == h2
    other = post_plan(api, made, vehicle_id=v["id"], start_hangar_id=h1)
    assert other.status_code == 202, other.text
    (warning,) = other.json()["warnings"]
    assert f"stands in hangar {h2}" in warning and f"start hangar {h1}" in warning and "ferry" in warning
    assert api.get(f"/plans/{other.json()['id']}").json()["warnings"] == [warning]
    nowhere = {"state": "unavailable", "hangar_id": None}
    assert api.patch(f"/vehicles/{v['id']}", "dispatcher", json=nowhere).status_code == 200
    lost = post_plan(api, made, vehicle_id=v["id"])
    assert lost.status_code == 422 and lost.json()["errors"][0]["field"] == "vehicle_id"
    assert "stands in no hangar" in lost.json()["detail"]


def test_a_dispatch_from_another_hangar_is_refused_with_the_fix(api: Api, db_url: str) -> None:
    """A vehicle standing elsewhere than the plan's first departure, or unavailable, is 409 before
    anything is stored, naming where it stands, where the plan starts and how to plan it."""
    made = small_line(api, towers=2)
    h1, h2 = made["hangar_ids"]
    plan_id = post_plan(api, made, start_hangar_id=h1).json()["id"]
    assert wait_for(api, plan_id, {"done", "failed"})["status"] == "done"
    v = add_vehicle(api, made, home=h2)
    refused = api.post("/dispatches", "dispatcher", json={"plan_id": plan_id, "vehicle_id": v["id"]})
    assert refused.status_code == 409, refused.text
    detail = refused.json()["detail"]
    assert f"stands in hangar {h2}" in detail and f"starts from hangar {h1}" in detail, detail
    assert f"POST /plans with vehicle_id {v['id']}" in detail and "ferry true" in detail
    assert api.patch(f"/vehicles/{v['id']}", "dispatcher", json={"hangar_id": h1}).status_code == 200
    assert api.patch(f"/vehicles/{v['id']}", "dispatcher", json={"state": "unavailable"}).status_code == 200
    out = api.post("/dispatches", "dispatcher", json={"plan_id": plan_id, "vehicle_id": v["id"]})
    assert out.status_code == 409 and "is unavailable" in out.json()["detail"]
    engine = db.make_engine(db_url)
    with db.session_factory(engine)() as session:
        assert session.scalar(select(func.count()).select_from(Dispatch)) == 0
    engine.dispose()


def test_a_ferry_plan_is_priced_by_the_evaluator_and_accepted(api: Api) -> None:
    """ferry true puts an empty first sortie from where the vehicle stands to the start hangar: the
    plan's distance is the route from the start plus the ferry leg, as planner.evaluate scores it on the
    plan's instance; the ferry flies as a mission, and the plan's dispatch is accepted."""
    made = small_line(api, towers=3)
    h1, h2 = made["hangar_ids"]
    names = {h: api.get(f"/hangars/{h}").json()["name"] for h in (h1, h2)}
    v = add_vehicle(api, made, home=h2)
    direct = wait_for(api, post_plan(api, made, start_hangar_id=h1).json()["id"], {"done", "failed"})
    ferried = post_plan(api, made, vehicle_id=v["id"], start_hangar_id=h1, ferry=True)
    assert ferried.status_code == 202 and ferried.json()["warnings"] == [], ferried.text
    plan = wait_for(api, ferried.json()["id"], {"done", "failed"})
    assert plan["status"] == "done", plan["status_reason"]
    result = plan["result"]
    assert result["route"] == [names[h2], *direct["result"]["route"]]
    ferry = result["sorties"][0]
    assert (ferry["from"], ferry["to"], ferry["towers"]) == (names[h2], names[h1], [])
    instance = api.get(f"/plans/{plan['id']}/instance").json()
    scored = evaluate(parse_instance(instance), result["route"])
    assert scored.feasible and result["distance_m"] == pytest.approx(scored.distance_m)
    assert result["distance_m"] == pytest.approx(direct["result"]["distance_m"] + ferry["distance_m"])
    assert ferry["energy_s"] == pytest.approx(scored.sorties[0].energy_s) and ferry["energy_s"] > 0
    assert plan["metrics"]["sorties"] == len(direct["result"]["sorties"]) + 1
    mission = api.get(f"/plans/{plan['id']}/missions/1", params={"format": "wpl"})
    assert mission.status_code == 200 and "QGC WPL 110" in mission.text
    accepted = api.post("/dispatches", "dispatcher", json={"plan_id": plan["id"], "vehicle_id": v["id"]})
    assert accepted.status_code == 202, accepted.text


def test_a_ferry_is_refused_without_its_fields_or_beyond_one_battery(api: Api) -> None:
    """ferry needs vehicle_id and start_hangar_id (422 naming ferry); a ferry one battery cannot fly is
    422 naming its distance and energy."""
    made = small_line(api, towers=6)
    h1, h2 = made["hangar_ids"]
    bare = post_plan(api, made, ferry=True)
    assert bare.status_code == 422 and bare.json()["errors"][0]["field"] == "ferry"
    weak = {"name": "weak", "cruise_speed_mps": 10, "endurance_s": 60, "reserve_fraction": 0.2}
    profile_id = api.post("/uav-profiles", "dispatcher", json=weak).json()["id"]
    short = {**made, "uav_profile_id": profile_id}
    v = add_vehicle(api, short, home=h2)
    far = post_plan(api, short, vehicle_id=v["id"], start_hangar_id=h1, ferry=True)
    assert far.status_code == 422 and far.json()["errors"][0]["field"] == "ferry", far.text
    assert " m and needs " in far.json()["detail"] and "one battery gives 48 s" in far.json()["detail"]


def test_an_operator_patch_of_where_a_vehicle_stands_is_checked(api: Api, db_url: str) -> None:
    """PATCH hangar_id docks the vehicle there; state flying, docked without a hangar, an unknown hangar
    or state are 4xx naming the field; while a dispatch has the vehicle it is 409."""
    made = small_line(api, towers=1)
    h1, h2 = made["hangar_ids"]
    v = add_vehicle(api, made, home=None)
    assert (v["state"], v["hangar_id"]) == ("unavailable", None)
    patch = lambda body: api.patch(f"/vehicles/{v['id']}", "dispatcher", json=body)  # noqa: E731
    for body, field in (
        ({"state": "docked"}, "state"),
        ({"state": "flying", "hangar_id": h1}, "state"),
        ({"hangar_id": 999}, "hangar_id"),
    ):
        bad = patch(body)
        assert bad.status_code == 422 and bad.json()["errors"][0]["field"] == field, bad.text
    assert patch({"state": "parked"}).status_code == 422
    docked = patch({"hangar_id": h2}).json()
    assert (docked["state"], docked["hangar_id"]) == ("docked", h2)
    engine = db.make_engine(db_url)
    with db.session_factory(engine)() as session:
        plan_id = post_plan(api, made).json()["id"]
        wait_for(api, plan_id, {"done", "failed"})
        session.add(Dispatch(plan_id=plan_id, vehicle_id=v["id"], status="running", replica="other"))
        session.commit()
    engine.dispose()
    busy = patch({"state": "unavailable"})
    assert busy.status_code == 409 and "is flying dispatch" in busy.json()["detail"]


def test_migration_0016_docks_every_vehicle_in_its_home_hangar(api: Api, db_url: str) -> None:
    """Up to 0016 a vehicle with a home hangar stands docked in it, one without is unavailable; down to
    0015 and up again it does so again."""
    made = small_line(api, towers=1)
    homed = add_vehicle(api, made, home=made["hangar_ids"][1], name="homed")
    add_vehicle(api, made, home=None, name="homeless")
    db.downgrade(db_url, "0015")
    db.upgrade(db_url)
    engine = db.make_engine(db_url)
    with engine.connect() as conn:
        rows = dict(
            conn.execute(text("SELECT name, state || ':' || COALESCE(hangar_id, 0) FROM vehicles")).all()
        )
    engine.dispose()
    assert rows == {"homed": f"docked:{made['hangar_ids'][1]}", "homeless": "unavailable:0"}
    assert homed["state"] == "docked"
