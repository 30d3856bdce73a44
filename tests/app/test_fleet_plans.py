"""Fleet plans and campaigns through the API: two vehicles docked at the two ends of a line planned
together (checked by the independent fleet checker), dispatched at once to done on one mock process;
refusals name what is wrong and store nothing; a campaign's days keep their window and a day planned
after a partial one flies only what is left."""

from __future__ import annotations

from datetime import UTC, date, datetime, time, timedelta
from typing import Any
from zoneinfo import ZoneInfo

import numpy as np

from app import db
from app.jobs.local import LocalJobQueue
from app.jobs.scheduler import run_due
from mission.mock.fleet import MockFleet
from mission.plan import UavProfile
from planner import parse_instance
from planner.fleet import Fleet, FleetSchedule, TimedSortie, check
from tests.app.conftest import HOME, Api, small_line, wait_dispatch
from tests.app.test_plans import wait_for

END = (-17.4 + 0.0027 * 5, -66.149, 0.0)  # hangar 2 of a six-tower small line
LA_PAZ = ZoneInfo("America/La_Paz")


def fleet_setup(
    api: Api, urls: tuple[str, str] = ("udpout://127.0.0.1:9", "udpout://127.0.0.1:9")
) -> dict[str, Any]:
    """A six-tower line and two vehicles, one docked in each end's hangar."""
    made = small_line(api, towers=6)
    vehicles = []
    for k, (hangar, url) in enumerate(zip(made["hangar_ids"], urls, strict=True)):
        body = {"name": f"quad {k + 1}", "connection_url": url, "uav_profile_id": made["uav_profile_id"]}
        answer = api.post("/vehicles", "dispatcher", json=body | {"home_hangar_id": hangar})
        assert answer.status_code == 201, answer.text
        vehicles.append(answer.json()["id"])
    return made | {"vehicle_ids": vehicles}


def post_fleet_plan(api: Api, made: dict[str, Any], **extra: Any) -> Any:
    body = {
        "line_id": made["line_id"],
        "uav_profile_id": made["uav_profile_id"],
        "vehicle_ids": made["vehicle_ids"],
        "time_limit_s": 20,
        "max_iterations": 50,
    }
    return api.post("/fleet-plans", "planner", json=body | extra)


def checked(api: Api, plan: dict[str, Any]) -> list[str]:
    """The fleet checker's verdict on a done fleet plan as the API shows it (its instance, the vehicles'
    start hangars, every sortie with its times)."""
    instance = parse_instance(api.get(f"/plans/{plan['id']}/instance").json())
    fleet_part = plan["result"]["fleet"]
    names = tuple(v["vehicle"] for v in fleet_part["vehicles"])
    starts = tuple(instance.hangar_ids.index(v["start"]) for v in fleet_part["vehicles"])
    m = instance.num_hangars
    hangars = {h["id"]: h for h in api.get("/hangars", params={"line_id": plan["line_id"]}).json()["data"]}
    del hangars
    fleet = Fleet(names, starts, np.full(m, 20), np.full(m, np.inf), np.ones(m, np.int64))
    sorties = tuple(
        TimedSortie(s["vehicle"], s["from"], s["to"], tuple(s["towers"]), s["depart_s"], s["land_s"],
                    s["distance_m"], s["energy_s"])
        for s in plan["result"]["sorties"]
    )  # fmt: skip
    return check(instance, fleet, FleetSchedule(sorties))


def test_two_vehicles_planned_together_fly_at_once_to_done(api: Api) -> None:
    with MockFleet(
        [("udpin://127.0.0.1:0", HOME), ("udpin://127.0.0.1:0", END)], UavProfile(15, 1800, 0.2), speedup=200,
        swap_s=30,
    ) as mocks:  # fmt: skip
        urls = tuple(f"udpout://127.0.0.1:{v.address[1]}" for v in mocks.vehicles)
        made = fleet_setup(api, urls)  # type: ignore[arg-type]
        accepted = post_fleet_plan(api, made)
        assert accepted.status_code == 202, accepted.text
        plan = wait_for(api, accepted.json()["id"], {"done", "failed"}, timeout=120)
        assert plan["status"] == "done", plan["status_reason"]
        assert checked(api, plan) == []
        parts = plan["result"]["fleet"]["vehicles"]
        assert [p["vehicle_id"] for p in parts] == made["vehicle_ids"]
        assert all(p["plan_id"] and p["towers"] > 0 for p in parts), "both vehicles have towers to fly"
        for part, hangar in zip(parts, made["hangar_ids"], strict=True):
            own = api.get(f"/plans/{part['plan_id']}").json()
            assert own["status"] == "done" and own["start_hangar_id"] == hangar  # where its vehicle stands
        listed = api.get("/plans", params={"line_id": made["line_id"]}).json()["count"]
        assert listed == 3  # the fleet plan and its two vehicles' plans
        flown = api.post(f"/fleet-plans/{plan['id']}/dispatches", "dispatcher")
        assert flown.status_code == 202, flown.text
        dispatches = flown.json()["dispatches"]
        assert [d["vehicle_id"] for d in dispatches] == made["vehicle_ids"]
        for d in dispatches:
            done = wait_dispatch(api, d["id"], {"done", "failed", "aborted"})
            assert done["status"] == "done", done["error"]
        inspected = sorted(
            t for d in dispatches for t in api.get(f"/dispatches/{d['id']}").json()["state"]["inspected"]
        )
        assert inspected == sorted(str(k) for k in range(6)) or len(inspected) == 6
        for vehicle_id in made["vehicle_ids"]:
            state = api.get(f"/vehicles/{vehicle_id}").json()
            assert state["state"] == "docked" and state["last_seen_at"] is not None


def test_refusals_name_the_problem_and_store_nothing(api: Api) -> None:
    made = fleet_setup(api)
    twice = post_fleet_plan(api, made, vehicle_ids=[made["vehicle_ids"][0]] * 2)
    assert twice.status_code == 422 and "named twice" in twice.text
    api.patch(f"/vehicles/{made['vehicle_ids'][1]}", "dispatcher", json={"state": "unavailable"})
    away = post_fleet_plan(api, made)
    assert away.status_code == 422 and f"vehicle {made['vehicle_ids'][1]}" in away.json()["detail"]
    assert api.get("/plans", params={"line_id": made["line_id"]}).json()["count"] == 0
    api.patch(
        f"/vehicles/{made['vehicle_ids'][1]}",
        "dispatcher",
        json={"state": "docked", "hangar_id": made["hangar_ids"][0]},
    )
    crowded = post_fleet_plan(api, made)
    assert crowded.status_code == 422 and "1 pad(s)" in crowded.json()["detail"]


def test_a_fleet_plan_is_dispatched_whole_or_not_at_all(api: Api) -> None:
    made = fleet_setup(api)
    plan = wait_for(api, post_fleet_plan(api, made).json()["id"], {"done", "failed"}, timeout=120)
    assert plan["status"] == "done", plan["status_reason"]
    alone = api.post(
        "/dispatches", "dispatcher", json={"plan_id": plan["id"], "vehicle_id": made["vehicle_ids"][0]}
    )
    assert alone.status_code == 422 and "fleet plan" in alone.json()["detail"]
    # the second vehicle was carried to the first's hangar since: its part would start elsewhere
    api.patch(f"/hangars/{made['hangar_ids'][0]}", "dispatcher", json={"pads": 2})
    api.patch(f"/vehicles/{made['vehicle_ids'][1]}", "dispatcher", json={"hangar_id": made["hangar_ids"][0]})
    refused = api.post(f"/fleet-plans/{plan['id']}/dispatches", "dispatcher")
    assert refused.status_code == 409 and f"vehicle {made['vehicle_ids'][1]}" in refused.json()["detail"]
    assert api.get("/dispatches").json()["count"] == 0  # the first vehicle's dispatch was not kept either


def campaign_body(made: dict[str, Any], start: date, **extra: Any) -> dict[str, Any]:
    return {
        "name": "january",
        "line_id": made["line_id"],
        "uav_profile_id": made["uav_profile_id"],
        "vehicle_ids": made["vehicle_ids"],
        "time_zone": "America/La_Paz",
        "window_start": "08:00",
        "window_end": "08:12",
        "start_date": start.isoformat(),
        "days": 3,
        "sorties_per_day": 1,
        "time_limit_s": 20,
        "max_iterations": 30,
    } | extra


def test_a_campaign_plans_its_days_within_the_window_and_the_night_replans_what_is_left(
    api: Api, db_url: str
) -> None:
    """Three days of a 12-minute window (one tower a sortie), one sortie a vehicle a day: day 1's plan
    keeps the window, its vehicles fly it in the mock, and the nightly schedule's plan of day 2 holds
    exactly the towers not flown (the others are not due again for a week or more)."""
    with MockFleet(
        [("udpin://127.0.0.1:0", HOME), ("udpin://127.0.0.1:0", END)], UavProfile(15, 1800, 0.2), speedup=200,
        swap_s=30,
    ) as mocks:  # fmt: skip
        made = fleet_setup(api, tuple(f"udpout://127.0.0.1:{v.address[1]}" for v in mocks.vehicles))  # type: ignore[arg-type]
        start = datetime.now(LA_PAZ).date() + timedelta(days=1)
        created = api.post("/campaigns", "planner", json=campaign_body(made, start))
        assert created.status_code == 201, created.text
        campaign = created.json()
        assert [d["date"] for d in campaign["calendar"]] == [
            (start + timedelta(days=k)).isoformat() for k in range(3)
        ]
        plan = wait_for(api, campaign["calendar"][0]["plan_id"], {"done", "failed"}, timeout=120)
        assert plan["status"] == "done", plan["status_reason"]
        sorties = plan["result"]["sorties"]
        assert plan["result"]["fleet"]["days"][0] == start.isoformat()
        assert all(0 <= s["depart_s"] < s["land_s"] <= 720.0 for s in sorties)  # the window's 12 minutes
        assert len({(s["day"], s["vehicle"]) for s in sorties}) == len(sorties)  # one a vehicle a day
        planned = [t for s in sorties for t in s["towers"]] + plan["result"]["fleet"]["left"]
        assert sorted(planned) == sorted(str(k) for k in range(6))
        detail = api.get(f"/campaigns/{campaign['id']}").json()
        first_day = detail["calendar"][0]
        assert (
            first_day["planned_sorties"] == sum(1 for s in sorties if s["day"] == 0)
            and first_day["due_towers"] == 6
        )
        flown = api.post(f"/fleet-plans/{plan['id']}/dispatches", "dispatcher")
        assert flown.status_code == 202, flown.text
        for d in flown.json()["dispatches"]:
            assert wait_dispatch(api, d["id"], {"done", "failed", "aborted"})["status"] == "done"
        day_one = sorted(t for s in sorties if s["day"] == 0 for t in s["towers"])
        # the night after day 1 (midnight UTC is 20:00 in La Paz): the schedule plans day 2
        sessions = db.session_factory(db.make_engine(db_url))
        queue = LocalJobQueue(sessions, db_url, "replica-a", progress_interval_s=0)
        night = datetime.combine(start + timedelta(days=1), time(0, 0, 30), UTC)
        assert len(run_due(sessions, queue, night, "replica-a")) == 1
        runs = api.get(f"/schedules/{campaign['schedule_id']}/runs").json()["data"]
        assert runs[0]["error"] is None and runs[0]["plan_id"], str(runs)
        after = api.get(f"/campaigns/{campaign['id']}").json()["calendar"]
        assert after[0]["flown_towers"] == len(day_one) and after[0]["dispatch_ids"]
        replanned = wait_for(api, after[1]["plan_id"], {"done", "failed"}, timeout=120)
        queue.shutdown()
        assert replanned["status"] == "done", replanned["status_reason"]
        again = [t for s in replanned["result"]["sorties"] for t in s["towers"]] + replanned["result"][
            "fleet"
        ]["left"]
        assert sorted(again) == sorted(set(map(str, range(6))) - set(day_one))
        assert replanned["result"]["fleet"]["days"] == [
            (start + timedelta(days=k)).isoformat() for k in (1, 2)
        ]


def test_campaign_input_is_checked(api: Api) -> None:
    made = fleet_setup(api)
    start = date(2027, 1, 10)
    for extra, words in (
        ({"time_zone": "Mars/Olympus"}, "IANA time zone"),
        ({"window_start": "9am"}, "HH:MM"),
        ({"window_start": "18:00"}, "must be after window_start"),
        ({"revisit": [[0.2, 7], [0.7, 30]]}, "must fall"),
    ):
        answer = api.post("/campaigns", "planner", json=campaign_body(made, start, **extra))
        assert answer.status_code == 422 and words in answer.text, (extra, answer.text)
    assert api.get("/campaigns").json()["count"] == 0
