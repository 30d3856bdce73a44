"""Nightly planning with a fake clock: one plan per schedule per slot, also with two replicas sharing
one database (the UNIQUE (schedule_id, slot_time) claim)."""

from __future__ import annotations

import threading
import time
from datetime import UTC, datetime, timedelta
from typing import Any

import pytest
from sqlalchemy import func, select

from app import db
from app.jobs.local import LocalJobQueue
from app.jobs.scheduler import Scheduler, latest_slot, next_slot, run_due
from app.models import Plan, ScheduleRun
from tests.app.conftest import BOTH, Api, small_line
from tests.app.solvers import sortie_per_tower
from tests.app.test_plans import wait_for


def _schedule(api: Api, made: dict[str, Any], cron: str = "0 2 * * *") -> dict[str, Any]:
    body = {
        "line_id": made["line_id"],
        "uav_profile_id": made["uav_profile_id"],
        "cron": cron,
        "time_limit_s": 1,
    }
    response = api.post("/schedules", "planner", json=body)
    assert response.status_code == 201, response.text
    return dict(response.json())


def _count(db_url: str, model: Any) -> int:
    with db.session_factory(db.make_engine(db_url))() as session:
        return int(session.scalar(select(func.count()).select_from(model)) or 0)


def _tomorrow_at(created: datetime, hour: int, minute: int = 0) -> datetime:
    day = (created + timedelta(days=1)).date()
    return datetime(day.year, day.month, day.day, hour, minute, tzinfo=UTC)


def test_latest_slot_is_the_newest_cron_time_not_after_now() -> None:
    """The slot for 02:00:30 is 02:00 that day; at exactly 02:00 it is that 02:00; at 01:59 the day before."""
    day = datetime(2026, 3, 1, 2, 0, 30, tzinfo=UTC)
    assert latest_slot("0 2 * * *", day) == datetime(2026, 3, 1, 2, 0, tzinfo=UTC)
    assert latest_slot("0 2 * * *", day.replace(second=0)) == datetime(2026, 3, 1, 2, 0, tzinfo=UTC)
    assert latest_slot("0 2 * * *", day.replace(hour=1, minute=59)) == datetime(2026, 2, 28, 2, 0, tzinfo=UTC)


@BOTH
def test_one_plan_per_line_per_slot(api: Api, db_url: str) -> None:
    """Ticks within a slot plan once; the next night plans again; slots before the schedule are skipped."""
    made = small_line(api, towers=3)
    other = small_line(api, towers=2, name="second line")
    first = _schedule(api, made)
    _schedule(api, other)
    created = datetime.fromisoformat(first["created_at"])
    sessions = db.session_factory(db.make_engine(db_url))
    queue = LocalJobQueue(sessions, db_url, "replica-a", solve=sortie_per_tower, progress_interval_s=0)
    assert run_due(sessions, queue, created - timedelta(hours=1), "replica-a") == []
    night = _tomorrow_at(created, 2, 0)
    assert len(run_due(sessions, queue, night + timedelta(seconds=30), "replica-a")) == 2
    for later in (night + timedelta(minutes=5), night + timedelta(hours=20)):
        assert run_due(sessions, queue, later, "replica-a") == []
    assert len(run_due(sessions, queue, night + timedelta(days=1, minutes=1), "replica-a")) == 2
    queue.shutdown()
    runs = api.get(f"/schedules/{first['id']}/runs").json()
    assert runs["count"] == 2
    assert [r["slot_time"][:16] for r in runs["data"]] == [
        (night + timedelta(days=1)).isoformat()[:16],
        night.isoformat()[:16],
    ]
    plans = api.get("/plans", params={"line_id": made["line_id"]}).json()
    assert plans["count"] == 2 and {r["plan_id"] for r in runs["data"]} == {p["id"] for p in plans["data"]}


@BOTH
def test_two_replicas_never_plan_the_same_slot(api: Api, db_url: str) -> None:
    """Two replicas with their own engines tick at the same instants: each slot gets one run, one plan."""
    made = small_line(api, towers=3)
    created = datetime.fromisoformat(_schedule(api, made)["created_at"])
    replicas = []
    for name in ("replica-a", "replica-b"):
        sessions = db.session_factory(db.make_engine(db_url))
        replicas.append((name, sessions, LocalJobQueue(sessions, db_url, name, solve=sortie_per_tower)))
    nights = [_tomorrow_at(created, 2, 1) + timedelta(days=d) for d in range(4)]
    made_runs: dict[str, list[int]] = {name: [] for name, _, _ in replicas}
    barrier = threading.Barrier(2)

    def tick(name: str, sessions: Any, queue: LocalJobQueue) -> None:
        for now in nights:
            barrier.wait()
            made_runs[name] += run_due(sessions, queue, now, name)

    threads = [threading.Thread(target=tick, args=r) for r in replicas]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    for _, _, queue in replicas:
        queue.shutdown()
    assert sum(len(v) for v in made_runs.values()) == len(nights)
    assert _count(db_url, ScheduleRun) == len(nights) and _count(db_url, Plan) == len(nights)


@BOTH
def test_the_scheduler_thread_runs_due_slots_by_its_clock(api: Api, db_url: str) -> None:
    """The scheduler thread, ticking fast on a fixed fake clock, makes exactly one plan for the slot."""
    made = small_line(api, towers=2)
    created = datetime.fromisoformat(_schedule(api, made, cron="30 3 * * *")["created_at"])
    sessions = db.session_factory(db.make_engine(db_url))
    queue = LocalJobQueue(sessions, db_url, "replica-a", solve=sortie_per_tower)
    scheduler = Scheduler(
        sessions, queue, "replica-a", tick_s=0.01, clock=lambda: _tomorrow_at(created, 3, 45)
    )
    scheduler.start()
    deadline = time.monotonic() + 20
    while _count(db_url, ScheduleRun) == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.2)
    scheduler.stop()
    queue.shutdown()
    assert _count(db_url, ScheduleRun) == 1 and _count(db_url, Plan) == 1


@BOTH
def test_a_run_that_cannot_plan_records_why(api: Api, db_url: str) -> None:
    """A due slot of a line without hangars is claimed once and the run row holds the reason."""
    bare = api.post("/lines", "dispatcher", json={"name": "no hangars"}).json()["id"]
    api.post("/towers", "dispatcher", json={"line_id": bare, "number": 0, "lat": 1, "lon": 1})
    profile = small_line(api, towers=1)["uav_profile_id"]
    created = datetime.fromisoformat(
        _schedule(api, {"line_id": bare, "uav_profile_id": profile})["created_at"]
    )
    sessions = db.session_factory(db.make_engine(db_url))
    queue = LocalJobQueue(sessions, db_url, "replica-a", solve=sortie_per_tower)
    assert len(run_due(sessions, queue, _tomorrow_at(created, 2, 5), "replica-a")) == 1
    assert run_due(sessions, queue, _tomorrow_at(created, 2, 6), "replica-a") == []
    queue.shutdown()
    with sessions() as session:
        run = session.scalars(select(ScheduleRun)).one()
    assert run.plan_id is None and run.error is not None and "no active hangars" in run.error


@BOTH
def test_schedule_validation(api: Api) -> None:
    """A bad cron expression, a missing line or an unknown solver is 422 naming the field."""
    made = small_line(api, towers=1)
    base = {"line_id": made["line_id"], "uav_profile_id": made["uav_profile_id"]}
    bad_cron = api.post("/schedules", "planner", json=base | {"cron": "every night"})
    assert bad_cron.status_code == 422 and bad_cron.json()["errors"][0]["field"] == "body.cron"
    missing = api.post("/schedules", "planner", json=base | {"line_id": 999})
    assert missing.json()["errors"][0]["field"] == "line_id"
    solver = api.post("/schedules", "planner", json=base | {"solver": "magic"})
    assert solver.status_code == 422 and solver.json()["errors"][0]["field"] == "body.solver"
    assert "'hgs', 'exact'" in solver.json()["errors"][0]["message"]
    made_one = api.post("/schedules", "planner", json=base | {"solver": "aco+split", "risk_term": "latency"})
    assert made_one.status_code == 201, made_one.text
    schedule_url = f"/schedules/{made_one.json()['id']}"
    bad_patch = api.patch(schedule_url, "planner", json={"risk_term": "worst"})
    assert bad_patch.status_code == 422 and bad_patch.json()["errors"][0]["field"] == "body.risk_term"
    assert "'ratio' or 'latency'" in bad_patch.json()["errors"][0]["message"]
    patched = api.patch(schedule_url, "planner", json={"solver": "pso"}).json()
    assert (patched["solver"], patched["risk_term"]) == ("pso", "latency")


@BOTH
def test_a_run_refreshes_risk_before_planning(api: Api, db_url: str) -> None:
    """With a trained model stored, a scheduled run assesses the line first and plans with the scores."""
    from tests.app.test_risk_and_siting import decision_table, trained

    made = small_line(api, towers=4)
    files = {"file": ("t.csv", decision_table(4), "text/csv")}
    imported = api.post(f"/lines/{made['line_id']}/risk-records/import", "dispatcher", files=files)
    assert imported.status_code == 201
    assert trained(api, {"folds": 3})["status"] == "done"
    created = datetime.fromisoformat(_schedule(api, made)["created_at"])
    sessions = db.session_factory(db.make_engine(db_url))
    queue = LocalJobQueue(sessions, db_url, "replica-a", solve=sortie_per_tower)
    (run_id,) = run_due(sessions, queue, _tomorrow_at(created, 2, 1), "replica-a")
    assessed = api.get("/risk-assessments", params={"line_id": made["line_id"]}).json()
    assert assessed["count"] == 4
    with sessions() as session:
        run = session.get(ScheduleRun, run_id)
        assert run is not None and run.error is None and run.plan_id is not None
    plan = wait_for(api, run.plan_id, {"done", "failed"})  # its job builds the instance
    queue.shutdown()
    instance = api.get(f"/plans/{plan['id']}/instance").json()
    risks = sorted(t["risk"] for t in instance["towers"])
    assert risks == sorted(a["p_high"] for a in assessed["data"])


def test_a_slot_is_read_in_the_schedule_time_zone() -> None:
    """ "0 2 * * *" in Europe/Madrid is 00:00 UTC in summer and 01:00 UTC in winter; the next slot after
    one is the next night's."""
    summer = datetime(2026, 7, 1, 1, 30, tzinfo=UTC)
    assert latest_slot("0 2 * * *", summer, "Europe/Madrid") == datetime(2026, 7, 1, 0, 0, tzinfo=UTC)
    winter = datetime(2026, 1, 10, 1, 30, tzinfo=UTC)
    assert latest_slot("0 2 * * *", winter, "Europe/Madrid") == datetime(2026, 1, 10, 1, 0, tzinfo=UTC)
    assert next_slot("0 2 * * *", winter, "Europe/Madrid") == datetime(2026, 1, 11, 1, 0, tzinfo=UTC)
    assert next_slot("0 2 * * *", winter) == datetime(2026, 1, 10, 2, 0, tzinfo=UTC)


@pytest.mark.parametrize(
    ("cron", "said"),
    [
        ("61 * * * *", "'61 * * * *': the minute '61' is not in 0-59"),
        (
            "0 25 * * 9",
            "'0 25 * * 9': the hour '25' is not in 0-23; the weekday '9' is not in 0-6 or sun-sat",
        ),
        ("0 2 31 2 *", "'0 2 31 2 *' names a day that never comes (such as 31 February)"),
        ("every night", "'every night' is not a five-field cron expression (minute hour day month weekday)"),
    ],
)
def test_a_bad_cron_names_each_field_out_of_range(api: Api, cron: str, said: str) -> None:
    """A cron with fields out of range is 422 naming each such field and its range, in plain words."""
    made = small_line(api, towers=1)
    body = {"line_id": made["line_id"], "uav_profile_id": made["uav_profile_id"], "cron": cron}
    refused = api.post("/schedules", "planner", json=body)
    assert refused.status_code == 422 and refused.json()["detail"] == f"cron: {said}", refused.text


def test_a_schedule_shows_its_zone_next_run_and_last_run(api: Api, db_url: str) -> None:
    """A schedule in America/La_Paz shows its next slot (02:00 there, 06:00 UTC); after a run its last
    run names the plan and its status; disabled it has no next run; an unknown zone is 422; deleted it is
    gone."""
    made = small_line(api, towers=2)
    body = {"line_id": made["line_id"], "uav_profile_id": made["uav_profile_id"], "time_limit_s": 1}
    zone = api.post("/schedules", "planner", json=body | {"time_zone": "Mars/Olympus"})
    assert zone.status_code == 422 and zone.json()["detail"] == (
        "time_zone: 'Mars/Olympus' is not an IANA time zone (e.g. America/La_Paz, Europe/Madrid, UTC)"
    )
    created = api.post("/schedules", "planner", json=body | {"time_zone": "America/La_Paz"})
    assert created.status_code == 201, created.text
    schedule = created.json()
    made_at = datetime.fromisoformat(schedule["created_at"])
    first = datetime.fromisoformat(schedule["next_run_at"])
    assert schedule["time_zone"] == "America/La_Paz" and schedule["last_run"] is None
    assert (first.hour, first.minute) == (6, 0) and made_at < first <= made_at + timedelta(days=1)
    sessions = db.session_factory(db.make_engine(db_url))
    queue = LocalJobQueue(sessions, db_url, "replica-a", solve=sortie_per_tower, progress_interval_s=0)
    (run_id,) = run_due(sessions, queue, first + timedelta(minutes=1), "replica-a")
    with sessions() as session:
        run = session.get(ScheduleRun, run_id)
        assert run is not None and run.plan_id is not None
    wait_for(api, run.plan_id, {"done", "failed"})
    queue.shutdown()
    last = api.get(f"/schedules/{schedule['id']}").json()["last_run"]
    assert datetime.fromisoformat(last.pop("slot_time")) == first
    assert last == {"plan_id": run.plan_id, "plan_status": "done", "error": None}
    listed = api.get("/schedules", params={"line_id": made["line_id"]}).json()["data"]
    assert [s["last_run"]["plan_id"] for s in listed] == [run.plan_id]
    off = api.patch(f"/schedules/{schedule['id']}", "planner", json={"enabled": False, "cron": "30 3 * * 1"})
    assert off.status_code == 200 and off.json()["next_run_at"] is None and off.json()["cron"] == "30 3 * * 1"
    assert api.delete(f"/schedules/{schedule['id']}", "viewer").status_code == 403
    assert api.delete(f"/schedules/{schedule['id']}", "planner").status_code == 204
    assert api.get(f"/schedules/{schedule['id']}").status_code == 404
