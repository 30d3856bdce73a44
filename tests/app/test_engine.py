"""The job engine on PostgreSQL: the service defers, `towerpatrol worker` processes plan and fly; a
worker killed mid-plan or mid-flight has its job taken on by another; every schedule slot runs once
across two workers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select, text

from app import db
from app.jobs.engine import conninfo
from app.main import create_app
from app.models import Plan, Schedule, ScheduleRun
from mission.mock.autopilot import MockAutopilot
from tests.app.conftest import (
    REPO,
    Api,
    fresh_postgres_database,
    make_keys,
    mock_vehicle,
    service_settings,
    small_line,
)
from tests.app.solvers import sortie_per_tower
from tests.app.test_plans import post_plan, wait_for
from tests.app.test_risk_and_siting import decision_table, finished, trained

FINAL = {"done", "failed", "aborted"}
ENGINE = {
    "TOWERPATROL_JOB_ENGINE": "procrastinate",
    "TOWERPATROL_HEARTBEAT_S": "0.5",
    "TOWERPATROL_STALLED_AFTER_S": "3",
    "TOWERPATROL_TICK_CRON": "* * * * * *",
    "TOWERPATROL_PROGRESS_INTERVAL_S": "0.2",
}


@pytest.fixture
def pg_url() -> Iterator[str]:
    with fresh_postgres_database("tp_engine") as url:
        db.upgrade(url)
        yield url


@contextmanager
def worker(
    url: str, log: Path, queues: str = "planning,schedule", **settings: str
) -> Iterator[subprocess.Popen[bytes]]:
    """A `towerpatrol worker` process on `queues` (with more `TOWERPATROL_*` settings), stopped (SIGTERM,
    then SIGKILL) afterwards."""
    env = os.environ | ENGINE | {"TOWERPATROL_DATABASE_URL": url, "PYTHONPATH": str(REPO)}
    env |= {f"TOWERPATROL_{k.upper()}": v for k, v in settings.items()}
    with log.open("ab") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "worker", "--queues", queues], env=env, stdout=out, stderr=out
        )
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@contextmanager
def engine_api(url: str) -> Iterator[Api]:
    settings = service_settings(url, job_engine="procrastinate")
    with TestClient(create_app(settings, warm_up=None)) as client:
        yield Api(client, make_keys(url))


def _job(url: str, plan_id: int) -> dict[str, Any]:
    engine = db.make_engine(url)
    with engine.connect() as conn:
        row = conn.execute(
            text(
                "SELECT status::text, attempts, worker_id FROM procrastinate_jobs "
                "WHERE task_name = 'plan' AND (args->>'plan_id')::int = :id ORDER BY id DESC LIMIT 1"
            ),
            {"id": plan_id},
        ).one()
    engine.dispose()
    return dict(row._mapping)


def test_the_service_defers_and_a_worker_process_plans(pg_url: str, tmp_path: Path) -> None:
    """With the engine the service plans nothing itself: the plan waits queued until a worker runs, then
    the worker plans it to done, and the engine's job ends succeeded."""
    with engine_api(pg_url) as api:
        made = small_line(api, towers=4)
        plan_id = post_plan(api, made, time_limit_s=1.0).json()["id"]
        time.sleep(1.0)
        assert api.get(f"/plans/{plan_id}").json()["status"] == "queued"
        with worker(pg_url, tmp_path / "worker.log"):
            plan = wait_for(api, plan_id, {"done", "failed"}, timeout=120)
        assert plan["status"] == "done" and plan["result"]["feasible"], plan["status_reason"]
    assert _job(pg_url, plan_id)["status"] == "succeeded"


def test_siting_and_training_are_jobs_of_the_planning_workers(pg_url: str, tmp_path: Path) -> None:
    """A siting request and a training request are queued by the service; a planning worker compares the
    layouts and trains the model."""
    with engine_api(pg_url) as api, worker(pg_url, tmp_path / "worker.log", queues="planning"):
        made = small_line(api, towers=6)
        body = {"uav_profile_id": made["uav_profile_id"], "k": [1], "time_limit_s": 0.5}
        run = finished(api, api.post(f"/lines/{made['line_id']}/siting", "planner", json=body))
        files = {"file": ("table.csv", decision_table(6), "text/csv")}
        imported = api.post(f"/lines/{made['line_id']}/risk-records/import", "dispatcher", files=files)
        assert imported.status_code == 201, imported.text
        training = trained(api, {"line_id": made["line_id"], "folds": 4})
        model = api.get(f"/risk-models/{training['model_id']}")
    assert run["status"] == "done" and run["layouts"][0]["k"] == 1, run
    assert training["status"] == "done" and training["created"] is True, training
    assert model.status_code == 200 and model.json()["version"].startswith("nb-")


def test_a_killed_planning_worker_has_its_plan_retried_by_another(pg_url: str, tmp_path: Path) -> None:
    """kill -9 of the worker planning a plan: once its heartbeat is missed the tick queues the plan again,
    another worker plans it to done, and the plan says what happened; it is never left running."""
    with engine_api(pg_url) as api, ExitStack() as stack:
        made = small_line(api, towers=6)
        plan_id = post_plan(api, made, time_limit_s=6.0).json()["id"]
        first = stack.enter_context(worker(pg_url, tmp_path / "first.log", queues="planning"))
        wait_for(api, plan_id, {"running"}, timeout=120)
        first.send_signal(signal.SIGKILL)
        first.wait(10)
        stack.enter_context(worker(pg_url, tmp_path / "second.log"))
        plan = wait_for(api, plan_id, {"done", "failed"}, timeout=120)
        assert plan["status"] == "done", plan["status_reason"]
        assert "the worker planning it stopped" in plan["status_reason"]
    job = _job(pg_url, plan_id)
    assert job["status"] == "succeeded" and job["attempts"] == 2  # the engine counts runs ended


def test_a_plan_whose_workers_keep_dying_fails_saying_so(pg_url: str, tmp_path: Path) -> None:
    """With one attempt allowed, a killed worker's plan is failed with the reason, not retried."""
    with engine_api(pg_url) as api, ExitStack() as stack:
        plan_id = post_plan(api, small_line(api, towers=6), time_limit_s=30.0).json()["id"]
        first = stack.enter_context(worker(pg_url, tmp_path / "first.log", queues="planning"))
        wait_for(api, plan_id, {"running"}, timeout=120)
        first.send_signal(signal.SIGKILL)
        first.wait(10)
        stack.enter_context(worker(pg_url, tmp_path / "ticks.log", queues="schedule", plan_attempts="1"))
        plan = wait_for(api, plan_id, {"done", "failed"}, timeout=60)
    assert plan["status"] == "failed"
    assert plan["status_reason"].startswith("interrupted: the worker planning it stopped")
    assert _job(pg_url, plan_id)["status"] == "failed"


def test_every_schedule_slot_runs_once_across_two_workers(pg_url: str, tmp_path: Path) -> None:
    """Ticks for four hourly slots, each deferred twice (as two deferrers would), run by two workers:
    each slot has exactly one run and one plan, and the plans are planned."""
    from procrastinate import App, SyncPsycopgConnector

    with engine_api(pg_url) as api:
        made = small_line(api, towers=3)
        body = {
            "line_id": made["line_id"],
            "uav_profile_id": made["uav_profile_id"],
            "cron": "0 * * * *",
            "time_limit_s": 0.5,
        }
        assert api.post("/schedules", "planner", json=body).status_code == 201
        start = datetime.now(UTC).replace(minute=0, second=0, microsecond=0)
        slots = [start + timedelta(hours=k) for k in range(1, 5)]
        app = App(connector=SyncPsycopgConnector(conninfo=conninfo(pg_url)))
        with app.open():
            tick = app.configure_task("tick", queue="schedule")
            for slot in slots:
                for _ in range(2):
                    tick.defer(timestamp=int((slot + timedelta(seconds=5)).timestamp()))
        with worker(pg_url, tmp_path / "a.log"), worker(pg_url, tmp_path / "b.log"):
            sessions = db.session_factory(db.make_engine(pg_url))
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                with sessions() as session:
                    plans = session.scalars(select(Plan)).all()
                    if len(plans) >= len(slots) and all(p.status == "done" for p in plans):
                        break
                time.sleep(0.2)
            with sessions() as session:
                runs = session.scalars(select(ScheduleRun).order_by(ScheduleRun.slot_time)).all()
                schedule = session.scalars(select(Schedule)).one()
                plans = session.scalars(select(Plan)).all()
    assert [r.slot_time for r in runs] == slots and all(r.schedule_id == schedule.id for r in runs)
    assert len(plans) == len(runs) and {r.plan_id for r in runs} == {p.id for p in plans}
    assert all(p.status == "done" for p in plans), [(p.id, p.status, p.status_reason) for p in plans]


@pytest.fixture
def vehicle() -> Iterator[MockAutopilot]:
    """The mock at 300x, in hangar 1."""
    with mock_vehicle(300) as mock:
        yield mock


def _flight(url: str, mock: MockAutopilot) -> tuple[int, int]:
    """A done plan of a small line, a sortie per tower (planned by a service with the local job queue
    and the stand-in solver), and a vehicle on the mock."""
    with TestClient(create_app(service_settings(url), solve=sortie_per_tower, warm_up=None)) as client:
        api = Api(client, make_keys(url))
        made = small_line(api, towers=3)
        plan_id = post_plan(api, made, start_hangar_id=made["hangar_ids"][0]).json()["id"]
        assert wait_for(api, plan_id, {"done", "failed"})["status"] == "done"
        link = f"udpout://127.0.0.1:{mock.address[1]}"
        body = {"name": "quad 1", "connection_url": link, "uav_profile_id": made["uav_profile_id"]}
        body["home_hangar_id"] = made["hangar_ids"][0]
        return plan_id, api.post("/vehicles", "dispatcher", json=body).json()["id"]


def _dispatch(api: Api, dispatch_id: int) -> dict[str, Any]:
    return dict(api.get(f"/dispatches/{dispatch_id}").json())


def _kinds(api: Api, dispatch_id: int) -> list[str]:
    events = api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
    return [e["kind"] for e in events]


def _until(api: Api, dispatch_id: int, done: Any, timeout_s: float = 120) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while not done(d := _dispatch(api, dispatch_id)):
        assert time.monotonic() < deadline, d
        time.sleep(0.05)
    return d


def test_a_dispatch_flies_in_a_dispatch_worker_and_an_abort_reaches_it(
    pg_url: str, tmp_path: Path, vehicle: MockAutopilot
) -> None:
    """The service defers the flight; a dispatch worker flies it; an abort asked of the service reaches
    the worker through the database and the dispatch ends aborted, landed in a hangar."""
    plan_id, vehicle_id = _flight(pg_url, vehicle)
    with engine_api(pg_url) as api:
        body = {"plan_id": plan_id, "vehicle_id": vehicle_id}
        with worker(pg_url, tmp_path / "dispatch.log", queues="dispatch,schedule"):
            dispatch_id = api.post("/dispatches", "dispatcher", json=body).json()["id"]
            _until(api, dispatch_id, lambda _d: "airborne" in _kinds(api, dispatch_id))
            assert api.post(f"/dispatches/{dispatch_id}/abort", "dispatcher").status_code == 202
            ended = _until(api, dispatch_id, lambda d: d["status"] in FINAL)
            events = api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
    assert ended["status"] == "aborted", ended["error"]
    assert "abort: landed" in [e["kind"] for e in events]


@pytest.mark.parametrize("stop", [signal.SIGKILL, signal.SIGTERM], ids=["kill -9", "SIGTERM"])
def test_a_stopped_dispatch_worker_has_its_flight_resumed_by_another(
    pg_url: str, tmp_path: Path, vehicle: MockAutopilot, stop: signal.Signals
) -> None:
    """The dispatch worker is killed (its heartbeat stops; the tick retries its job) or stopped (it
    hands its flight on) after sortie 1 has landed: another dispatch worker resumes the dispatch from
    its stored state to done, and no sortie is flown twice."""
    plan_id, vehicle_id = _flight(pg_url, vehicle)
    with engine_api(pg_url) as api, ExitStack() as stack:
        first = stack.enter_context(worker(pg_url, tmp_path / "first.log", queues="dispatch"))
        body = {"plan_id": plan_id, "vehicle_id": vehicle_id}
        dispatch_id = api.post("/dispatches", "dispatcher", json=body).json()["id"]
        _until(api, dispatch_id, lambda d: d["state"] is not None and d["state"]["steps"][0] == "done")
        first.send_signal(stop)
        assert first.wait(20) == (-signal.SIGKILL if stop == signal.SIGKILL else 0)
        stack.enter_context(worker(pg_url, tmp_path / "second.log", queues="dispatch,schedule"))
        ended = _until(api, dispatch_id, lambda d: d["status"] in FINAL, timeout_s=180)
        events = api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
    assert ended["status"] == "done", ended["error"]
    assert "dispatch resumed" in [e["kind"] for e in events]
    assert [e["sortie"] for e in events if e["kind"] == "landed"] == [1, 2, 3]
