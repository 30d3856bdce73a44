"""What a plan list shows of each plan (the vehicle, fleet plan and campaign it belongs to, its towers),
the hangars a plan may be restricted to (`hangar_ids`), a plan deleted from the list, and a dispatch to a
vehicle standing far from a plan's start refused naming the distance."""

from __future__ import annotations

from typing import Any

from sqlalchemy import insert, select, update

from app import db
from app.models import Dispatch, Plan
from tests.app.conftest import BOTH, Api, small_line
from tests.app.test_fleet_plans import fleet_setup, post_fleet_plan
from tests.app.test_plans import post_plan, wait_for
from tests.app.test_vehicle_state import add_vehicle

pytestmark = BOTH


def listed(api: Api, line_id: int) -> dict[int, dict[str, Any]]:
    return {p["id"]: p for p in api.get("/plans", params={"line_id": line_id}).json()["data"]}


def test_a_listed_plan_says_what_it_belongs_to_and_its_towers(api: Api) -> None:
    """A plan for a vehicle names it, a fleet plan says so, its vehicles' plans name their fleet plan and
    vehicle; each done plan counts the towers its sorties inspect."""
    made = fleet_setup(api)
    a, b = made["vehicle_ids"]
    mine = wait_for(api, post_plan(api, made, vehicle_id=a).json()["id"], {"done", "failed"})
    plain = wait_for(api, post_plan(api, made).json()["id"], {"done", "failed"})
    fleet = wait_for(api, post_fleet_plan(api, made).json()["id"], {"done", "failed"}, timeout=90)
    assert fleet["status"] == "done", fleet["status_reason"]
    rows = listed(api, made["line_id"])
    assert (
        rows[mine["id"]]["vehicle_id"],
        rows[mine["id"]]["fleet"],
        rows[mine["id"]]["metrics"]["towers"],
    ) == (a, False, 6)
    assert (rows[plain["id"]]["vehicle_id"], rows[plain["id"]]["fleet_plan_id"]) == (None, None)
    assert rows[fleet["id"]]["fleet"] and rows[fleet["id"]]["metrics"]["towers"] == 6
    parts = [p for p in rows.values() if p["fleet_plan_id"] == fleet["id"]]
    assert {p["vehicle_id"] for p in parts} <= {a, b} and parts
    assert sum(p["metrics"]["towers"] for p in parts) == 6
    assert all(p["campaign_id"] is None and p["campaign_day"] is None for p in rows.values())
    assert api.get(f"/plans/{mine['id']}").json()["metrics"]["towers"] == 6


def test_hangar_ids_restrict_the_plan_and_unknown_ones_are_named(api: Api) -> None:
    """A plan of hangar 2 alone starts and lands only there; unknown hangar ids are 422 naming each; a
    start outside the hangars named is 422 too."""
    made = small_line(api, towers=4)
    h1, h2 = made["hangar_ids"]
    plan = wait_for(api, post_plan(api, made, hangar_ids=[h2]).json()["id"], {"done", "failed"})
    assert plan["status"] == "done", plan["status_reason"]
    assert plan["start_hangar_id"] == h2
    ends = {n for s in plan["result"]["sorties"] for n in (s["from"], s["to"])}
    assert ends == {"test line H2"}
    instance = api.get(f"/plans/{plan['id']}/instance").json()
    assert [h["id"] for h in instance["hangars"]] == ["test line H2"]
    unknown = post_plan(api, made, hangar_ids=[h1, 998, 999])
    assert unknown.status_code == 422, unknown.text
    assert unknown.json()["detail"] == "hangar_ids: no hangar 998, 999"
    assert unknown.json()["errors"][0]["field"] == "hangar_ids"
    outside = post_plan(api, made, hangar_ids=[h2], start_hangar_id=h1)
    assert outside.status_code == 422 and "not one of the plan's hangars" in outside.json()["detail"]


def test_a_dispatch_far_from_the_start_is_refused_naming_the_distance(api: Api) -> None:
    """A vehicle in a hangar of a line 90 degrees east (about 9,500 km away) is refused with the distance;
    one in the plan's other hangar, 299 m away, too, with the fixes that fit each (a ferry only for the
    near one)."""
    made = small_line(api, towers=2)
    far = small_line(api, towers=2, name="far line", east_deg=90.0)
    h1 = made["hangar_ids"][0]
    plan = wait_for(api, post_plan(api, made, start_hangar_id=h1).json()["id"], {"done", "failed"})
    assert plan["status"] == "done", plan["status_reason"]
    v = add_vehicle(api, made, home=far["hangar_ids"][0])
    refused = api.post("/dispatches", "dispatcher", json={"plan_id": plan["id"], "vehicle_id": v["id"]})
    assert refused.status_code == 409, refused.text
    detail = refused.json()["detail"]
    assert f"stands in hangar {far['hangar_ids'][0]} ('far line H1')" in detail, detail
    assert f"starts from hangar {h1} ('test line H1'), 9,450 km away: no battery flies that far" in detail
    near = add_vehicle(api, made, home=made["hangar_ids"][1], name="quad 2")
    refused = api.post("/dispatches", "dispatcher", json={"plan_id": plan["id"], "vehicle_id": near["id"]})
    assert refused.status_code == 409, refused.text
    assert "('test line H1'), 299 m away: plan again from there" in refused.json()["detail"]


def test_a_plan_is_deleted_from_the_list_unless_running_or_flown(api: Api, db_url: str) -> None:
    """DELETE of a done plan is 204 and the list no longer has it; a running plan is 409 (cancel it
    first), a dispatched one 409 naming its dispatch (the record of what was flown stays)."""
    made = small_line(api, towers=2)
    kept, gone, busy = (
        wait_for(api, post_plan(api, made).json()["id"], {"done", "failed"}) for _ in range(3)
    )
    assert api.delete(f"/plans/{gone['id']}", "viewer").status_code == 403
    assert api.delete(f"/plans/{gone['id']}", "planner").status_code == 204
    assert set(listed(api, made["line_id"])) == {kept["id"], busy["id"]}
    assert api.get(f"/plans/{gone['id']}").status_code == 404
    v = add_vehicle(api, made, home=made["hangar_ids"][0])
    engine = db.make_engine(db_url)
    with engine.begin() as conn:
        conn.execute(
            insert(Dispatch).values(plan_id=kept["id"], vehicle_id=v["id"], status="done", replica="r")
        )
        dispatch_id = conn.execute(select(Dispatch.id)).scalar_one()
        conn.execute(update(Plan).where(Plan.id == busy["id"]).values(status="running"))
    engine.dispose()
    flown = api.delete(f"/plans/{kept['id']}", "planner")
    assert flown.status_code == 409, flown.text
    assert flown.json()["detail"] == (
        f"plan {kept['id']} was dispatched (dispatch {dispatch_id}): "
        "it stays, as the record of what was flown"
    )
    running = api.delete(f"/plans/{busy['id']}", "planner")
    assert (
        running.status_code == 409
        and running.json()["detail"] == f"plan {busy['id']} is running: cancel it first"
    )
