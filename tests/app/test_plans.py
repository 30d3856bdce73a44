"""Plans: POST queues a job (202), the job builds the instance from the database and stores the
result in one transaction; progress, cancel, failures, and recovery of jobs a restart left behind."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import JSON, column, select, table, text

from app import db
from app.main import create_app
from app.models import Plan, RiskAssessment, Tower
from app.schemas.plan import PlanCreate
from planner.solve import SOLVERS
from tests.app.conftest import BOTH, Api, make_keys, service_settings, small_line
from tests.app.solvers import Blocking, InProcess, failing, malformed

pytestmark = BOTH


def wait_for(api: Api, plan_id: int, statuses: set[str], timeout: float = 30.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        plan = api.get(f"/plans/{plan_id}").json()
        if plan["status"] in statuses:
            return dict(plan)
        time.sleep(0.02)
    raise AssertionError(f"plan {plan_id} never reached {statuses}: {plan}")


def post_plan(api: Api, made: dict[str, Any], **extra: Any) -> Any:
    body = {"line_id": made["line_id"], "uav_profile_id": made["uav_profile_id"], "time_limit_s": 5} | extra
    return api.post("/plans", "planner", json=body)


def test_plan_is_accepted_run_and_stored(api: Api) -> None:
    """POST /plans answers 202 with the plan's URL; polling it ends done with a route over every tower."""
    made = small_line(api, towers=5)
    accepted = post_plan(api, made)
    assert accepted.status_code == 202, accepted.text
    body = accepted.json()
    assert body["url"].endswith(f"/plans/{body['id']}") and accepted.headers["location"] == body["url"]
    plan = wait_for(api, body["id"], {"done", "failed"})
    assert plan["status"] == "done", plan["status_reason"]
    assert plan["progress"] == 1.0 and plan["finished_at"] >= plan["started_at"]
    route = plan["result"]["route"]
    assert sorted(n for n in route if n.isdigit()) == sorted(str(k) for k in range(5))
    assert plan["result"]["feasible"] and plan["metrics"]["unassessed_towers"] == 5
    sorties = api.get(f"/plans/{body['id']}/sorties").json()
    assert [s["towers"] for s in sorties] == [[str(k)] for k in range(5)]
    listed = api.get("/plans", params={"line_id": made["line_id"], "status": "done"}).json()
    assert [p["id"] for p in listed["data"]] == [body["id"]]


def test_a_plan_in_wind_is_priced_in_that_wind(api: Api) -> None:
    """A plan asked for in a 12 m/s wind stores the wind and the 3-D flight model with its instance, and
    the same sorties cost more energy than in calm air; a bad wind is a 422 naming the field."""
    made = small_line(api, towers=4)
    calm = wait_for(api, post_plan(api, made).json()["id"], {"done", "failed"})
    windy_id = post_plan(api, made, wind={"speed_mps": 12.0, "from_deg": 0.0}).json()["id"]
    windy = wait_for(api, windy_id, {"done", "failed"})
    windy_instance = api.get(f"/plans/{windy_id}/instance").json()
    calm_instance = api.get(f"/plans/{calm['id']}/instance").json()
    assert windy_instance["wind"] == {"speed_mps": 12.0, "from_deg": 0.0} and "wind" not in calm_instance
    assert windy_instance["flight"]["transit_height_m"] == 60.0
    energy = [[s["energy_s"] for s in p["result"]["sorties"]] for p in (calm, windy)]
    assert len(energy[0]) == len(energy[1]) and all(w > c for c, w in zip(*energy, strict=True))
    bad = post_plan(api, made, wind={"speed_mps": -1, "from_deg": 0})
    assert bad.status_code == 422 and "wind" in bad.text


def test_instance_snapshot_uses_latest_assessment_and_overrides(api: Api, db_url: str) -> None:
    """The stored instance takes each tower's newest P_H (1.0 if none), its own inspection time, and
    the hangars' battery sets as departures."""
    made = small_line(api, towers=3)
    sessions = db.session_factory(db.make_engine(db_url))
    with sessions() as session:
        towers = session.query(Tower).filter_by(line_id=made["line_id"]).order_by(Tower.number).all()
        session.add_all(
            [
                RiskAssessment(tower_id=towers[0].id, p_high=0.2, model_version="old"),
                RiskAssessment(tower_id=towers[0].id, p_high=0.7, model_version="new"),
                RiskAssessment(tower_id=towers[1].id, p_high=0.4, model_version="new"),
            ]
        )
        towers[2].inspect_s = 90.0
        session.commit()
    plan_id = post_plan(api, made).json()["id"]
    wait_for(api, plan_id, {"done", "failed"})
    instance = api.get(f"/plans/{plan_id}/instance").json()
    assert instance["crs"] == "wgs84"
    assert [t["risk"] for t in instance["towers"]] == [0.7, 0.4, 1.0]
    assert [t["inspect_s"] for t in instance["towers"]] == [360.0, 360.0, 90.0]
    assert [h["max_departures"] for h in instance["hangars"]] == [20, 20]
    assert instance["start_hangar"] == "test line H1"
    wait_for(api, plan_id, {"done"})


def test_plan_requests_are_validated_against_the_database(api: Api) -> None:
    """Missing line, a line without hangars, a start hangar not in the plan, zero weights: 422 by field."""
    made = small_line(api, towers=2)
    assert post_plan(api, made, line_id=999).json()["errors"][0]["field"] == "line_id"
    bare = api.post("/lines", "dispatcher", json={"name": "bare"}).json()["id"]
    no_hangars = post_plan(api, made, line_id=bare)
    assert no_hangars.status_code == 422 and no_hangars.json()["errors"][0]["field"] == "hangar_ids"
    wrong_start = post_plan(
        api, made, hangar_ids=[made["hangar_ids"][0]], start_hangar_id=made["hangar_ids"][1]
    )
    assert wrong_start.json()["errors"][0]["field"] == "start_hangar_id"
    zero = post_plan(api, made, alpha=0, beta=0)
    assert zero.status_code == 422 and "alpha and beta" in zero.json()["detail"]
    assert api.get("/plans").json()["count"] == 0


@pytest.fixture
def planner_api(db_url: str) -> Iterator[Api]:
    """The service with the real planner behind its jobs (the `api` fixture's stands in for it)."""
    keys = make_keys(db_url)
    with TestClient(create_app(service_settings(db_url))) as client:
        yield Api(client, keys)


def test_unservable_tower_is_named(planner_api: Api) -> None:
    """A tower no hangar can reach within one battery is a verdict, not bad input: the plan ends failed,
    proven infeasible, with the reason naming the tower."""
    api = planner_api
    made = small_line(api, towers=2)
    api.post(
        "/towers", "dispatcher", json={"line_id": made["line_id"], "number": 7, "lat": 10.0, "lon": -66.15}
    )
    response = post_plan(api, made)
    assert response.status_code == 202, response.text
    plan = wait_for(api, response.json()["id"], {"done", "failed"})
    assert plan["status"] == "failed" and plan["status_reason"].startswith("infeasible: tower '7'")
    assert plan["result"]["proven_infeasible"] and plan["metrics"]["feasible"] is False


def test_a_line_too_long_for_its_departures_fails_with_the_count(
    planner_api: Api, capfd: pytest.CaptureFixture[str]
) -> None:
    """Hangars that allow too few departures for the line: the plan fails with the counting reason, a
    verdict the service does not log as a crash (no traceback from the planning process)."""
    api = planner_api
    made = small_line(api, towers=12)
    for hangar_id in made["hangar_ids"]:
        assert api.patch(f"/hangars/{hangar_id}", "dispatcher", json={"battery_sets": 1}).status_code == 200
    plan = wait_for(api, post_plan(api, made).json()["id"], {"done", "failed"})
    assert plan["status"] == "failed", plan
    assert "towers can be served" in plan["status_reason"] and plan["result"]["route"] == []
    assert "Traceback" not in capfd.readouterr().err


@pytest.fixture
def blocking_api(db_url: str) -> Iterator[tuple[Api, Blocking]]:
    solver = Blocking()
    app = create_app(service_settings(db_url), solve=solver)
    with TestClient(app) as client:
        yield Api(client, make_keys(db_url)), solver
        solver.release.set()


def test_running_plan_reports_progress_and_can_be_cancelled(blocking_api: tuple[Api, Blocking]) -> None:
    """A running plan shows progress; cancelling it ends it cancelled; cancelling again is 409."""
    api, solver = blocking_api
    made = small_line(api, towers=2)
    plan_id = post_plan(api, made).json()["id"]
    assert solver.started.wait(10)
    deadline = time.monotonic() + 10
    while api.get(f"/plans/{plan_id}").json()["progress"] == 0 and time.monotonic() < deadline:
        time.sleep(0.02)
    running = api.get(f"/plans/{plan_id}").json()
    assert running["status"] == "running" and 0 < running["progress"] < 1 and running["best_objective"] == 1.0
    assert api.post(f"/plans/{plan_id}/cancel", "planner").json()["cancel_requested"] is True
    plan = wait_for(api, plan_id, {"cancelled", "done", "failed"})
    assert plan["status"] == "cancelled" and plan["result"] is None
    assert api.post(f"/plans/{plan_id}/cancel", "planner").status_code == 409
    assert api.get(f"/plans/{plan_id}/sorties").json() == []


def test_queued_plan_is_cancelled_before_it_starts(blocking_api: tuple[Api, Blocking]) -> None:
    """With the one worker busy, a second plan waits queued; cancelling it ends it without running."""
    api, solver = blocking_api
    made = small_line(api, towers=2)
    first = post_plan(api, made).json()["id"]
    assert solver.started.wait(10)
    second = post_plan(api, made).json()["id"]
    cancelled = api.post(f"/plans/{second}/cancel", "planner").json()
    assert cancelled["status"] == "cancelled" and cancelled["status_reason"] == "cancelled before it started"
    assert cancelled["started_at"] is None
    solver.release.set()
    assert wait_for(api, first, {"done"})["status"] == "done"
    assert api.get(f"/plans/{second}").json()["started_at"] is None


def test_a_plan_runs_in_a_planning_process_and_one_killed_fails_its_plan_only(db_url: str) -> None:
    """The job runs in another process than the API's, at the lower CPU priority asked for; a kill -9
    of that process fails its plan saying so (never left running), and the next plan is planned by a new
    one."""
    solver = InProcess()
    settings = service_settings(db_url, planning_niceness=5)
    with TestClient(create_app(settings, solve=solver, warm_up=None)) as client:
        api = Api(client, make_keys(db_url))
        made = small_line(api, towers=2)
        first = post_plan(api, made).json()["id"]
        assert solver.blocking.started.wait(20)
        pid = int(solver.pid_file.read_text())
        assert pid != os.getpid()
        niceness = os.getpriority(os.PRIO_PROCESS, pid) - os.getpriority(os.PRIO_PROCESS, os.getpid())
        assert niceness == min(5, 19 - os.getpriority(os.PRIO_PROCESS, os.getpid()))
        os.kill(pid, signal.SIGKILL)
        failed = wait_for(api, first, {"failed", "done", "cancelled"})
        assert failed["status"] == "failed", failed
        assert "planning process of this service ended" in failed["status_reason"]
        solver.blocking.release.set()
        second = wait_for(api, post_plan(api, made).json()["id"], {"failed", "done"})
        assert second["status"] == "done", second["status_reason"]
        assert int(solver.pid_file.read_text()) not in (pid, os.getpid())


def test_a_failing_solver_fails_the_plan_with_the_reason(db_url: str) -> None:
    """A planner exception marks the plan failed with the exception's message."""
    with TestClient(create_app(service_settings(db_url), solve=failing)) as client:
        api = Api(client, make_keys(db_url))
        plan_id = post_plan(api, small_line(api, towers=2)).json()["id"]
        plan = wait_for(api, plan_id, {"failed", "done"})
    assert plan["status"] == "failed" and "solver exploded" in plan["status_reason"]


def test_a_result_that_is_not_the_plan_result_json_fails_the_plan_naming_the_fields(db_url: str) -> None:
    """The result is checked against the plan-result JSON before it is stored: a missing and an unknown
    field fail the plan, each named, and nothing of it is stored."""
    with TestClient(create_app(service_settings(db_url), solve=malformed)) as client:
        api = Api(client, make_keys(db_url))
        plan_id = post_plan(api, small_line(api, towers=2)).json()["id"]
        plan = wait_for(api, plan_id, {"failed", "done"})
    assert plan["status"] == "failed" and plan["result"] is None
    assert plan["status_reason"].startswith("the planner's result is malformed"), plan["status_reason"]
    assert "feasible: Field required" in plan["status_reason"] and "score: Extra" in plan["status_reason"]


def test_the_result_survives_a_downgrade_to_the_sorties_table_and_back(api: Api, db_url: str) -> None:
    """Migration 0015 stores the result once: down to 0014 the sorties table and the metrics are made
    again from it, and up again the plan reads as before (the towers the plan was made without risk
    figures and the dispatch it continues kept)."""
    made = small_line(api, towers=3)
    plan_id = post_plan(api, made).json()["id"]
    before = wait_for(api, plan_id, {"done", "failed"})
    assert before["status"] == "done" and before["metrics"]["sorties"] == 3
    db.downgrade(db_url, "0014")
    engine = db.make_engine(db_url)
    with engine.connect() as conn:
        sql = "SELECT seq, from_hangar FROM sorties WHERE plan_id = :p ORDER BY seq"
        rows = conn.execute(text(sql), {"p": plan_id}).all()
        metrics = conn.execute(
            select(column("metrics", JSON)).select_from(table("plans")).where(column("id") == plan_id)
        ).scalar_one()
    engine.dispose()
    sorties = before["result"]["sorties"]
    assert [tuple(r) for r in rows] == [(k, s["from"]) for k, s in enumerate(sorties, start=1)]
    assert metrics["sorties"] == 3 and metrics["unassessed_towers"] == 3
    assert metrics["distance_m"] == before["metrics"]["distance_m"]
    db.upgrade(db_url)
    after = api.get(f"/plans/{plan_id}").json()
    assert after == before


def test_restart_recovery_settles_this_replicas_plans(db_url: str) -> None:
    """On start, this replica's running plans are failed with the reason, its queued ones are run, and
    another replica's plans are left alone."""
    with TestClient(create_app(service_settings(db_url), solve=Blocking())) as client:
        api = Api(client, make_keys(db_url))
        made = small_line(api, towers=2)
    sessions = db.session_factory(db.make_engine(db_url))
    base = {
        "line_id": made["line_id"],
        "uav_profile_id": made["uav_profile_id"],
        "start_hangar_id": made["hangar_ids"][0],
        "alpha": 0.5,
        "beta": 0.5,
        "risk_term": "ratio",
        "solver": "hgs",
        "time_limit_s": 1.0,
        "seed": 0,
    }
    with TestClient(create_app(service_settings(db_url), solve=failing)) as client:
        api = Api(client, api.keys)
        instance_of = post_plan(api, made).json()["id"]
        wait_for(api, instance_of, {"failed"})
        instance = api.get(f"/plans/{instance_of}/instance").json()
    with sessions() as session:
        ids = {}
        for name, status, replica in (
            ("running", "running", "test"),
            ("queued", "queued", "test"),
            ("other", "running", "other-replica"),
        ):
            plan = Plan(**base, instance=instance, status=status, replica=replica)
            session.add(plan)
            session.flush()
            ids[name] = plan.id
        session.commit()
    from tests.app.solvers import sortie_per_tower

    with TestClient(create_app(service_settings(db_url), solve=sortie_per_tower)) as client:
        api = Api(client, api.keys)
        failed = api.get(f"/plans/{ids['running']}").json()
        assert failed["status"] == "failed" and failed["status_reason"].startswith("interrupted")
        requeued = wait_for(api, ids["queued"], {"done", "failed"})
        assert requeued["status"] == "done" and "queued again" in requeued["status_reason"]
        assert api.get(f"/plans/{ids['other']}").json()["status"] == "running"


def test_the_real_planner_plans_a_line_and_the_route_maps(db_url: str) -> None:
    """With `planner.solve`, a posted plan ends done and feasible, and its GeoJSON draws every sortie
    from hangar to hangar over the stored coordinates."""
    with TestClient(create_app(service_settings(db_url))) as client:
        api = Api(client, make_keys(db_url))
        made = small_line(api, towers=8)
        plan_id = post_plan(api, made, time_limit_s=1.0, max_iterations=200, seed=3).json()["id"]
        plan = wait_for(api, plan_id, {"done", "failed"}, timeout=60)
        assert plan["status"] == "done", plan["status_reason"]
        assert (
            plan["result"]["feasible"] and plan["result"]["solver"] == "hgs" and plan["result"]["seed"] == 3
        )
        doc = api.get(f"/plans/{plan_id}/geojson").json()
    sorties = [f for f in doc["features"] if f["properties"]["kind"] == "sortie"]
    assert len(sorties) == len(plan["result"]["sorties"]) >= 1
    hangars = {(-66.149, -17.4), (-66.149, round(-17.4 + 0.0027 * 7, 6))}
    for feature in sorties:
        ends = feature["geometry"]["coordinates"][0], feature["geometry"]["coordinates"][-1]
        assert all((lon, round(lat, 6)) in hangars for lon, lat in ends)
    towers = [f for f in doc["features"] if f["properties"]["kind"] == "tower"]
    assert sorted(f["properties"]["id"] for f in towers) == sorted(str(k) for k in range(8))


def test_unknown_solver_is_422(api: Api) -> None:
    """A solver name the planner does not have, or an unknown risk term, is refused naming the field and
    the allowed values."""
    made = small_line(api, towers=2)
    response = post_plan(api, made, solver="magic")
    assert response.status_code == 422 and response.headers["content-type"] == "application/problem+json"
    [error] = response.json()["errors"]
    assert error["field"] == "body.solver" and all(f"'{name}'" in error["message"] for name in SOLVERS)
    assert response.json()["detail"].startswith("solver: Input should be 'hgs', 'exact'")
    risk = post_plan(api, made, risk_term="worst")
    assert risk.status_code == 422
    assert risk.json()["errors"] == [
        {"field": "body.risk_term", "message": "Input should be 'ratio' or 'latency'"}
    ]


def test_openapi_lists_the_solvers_and_risk_terms(api: Api) -> None:
    """`PlanCreate.solver` and `.risk_term` are enums in OpenAPI: the planner's registry and risk terms."""
    spec = api.client.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]

    def resolved(model: str, field: str) -> dict[str, Any]:
        prop = schemas[model]["properties"][field]
        return dict(schemas[prop["$ref"].removeprefix("#/components/schemas/")])

    for model in ("PlanCreate", "ScheduleCreate", "ScheduleUpdate", "RouteEvaluate"):
        assert resolved(model, "risk_term")["enum"] == ["ratio", "latency"]
    for model in ("PlanCreate", "ScheduleCreate", "ScheduleUpdate"):
        assert resolved(model, "solver")["enum"] == list(SOLVERS)
    assert "hgs" in SOLVERS and "aco+split" in SOLVERS
    assert schemas["PlanCreate"]["properties"]["solver"]["default"] == "hgs"


def test_solver_and_risk_term_are_stored_as_their_names(api: Api, db_url: str) -> None:
    """The columns hold the plain names ("ga+split", not "Solver.ga+split"), and the plan shows them."""
    accepted = post_plan(api, small_line(api, towers=2), solver="ga+split", risk_term="latency")
    assert accepted.status_code == 202, accepted.text
    plan = wait_for(api, accepted.json()["id"], {"done", "failed"})
    assert (plan["solver"], plan["risk_term"]) == ("ga+split", "latency")
    engine = db.make_engine(db_url)
    with engine.connect() as conn:
        row = conn.execute(text("SELECT solver, risk_term FROM plans WHERE id = :id"), {"id": plan["id"]})
        assert tuple(row.one()) == ("ga+split", "latency")
    engine.dispose()
    request = PlanCreate(line_id=1, uav_profile_id=1, solver="pso", risk_term="latency")
    assert type(request.solver) is str and type(request.risk_term) is str
    assert request.model_dump()["solver"] == "pso"
    assert type(PlanCreate(line_id=1, uav_profile_id=1).solver) is str  # the default too


def test_any_route_is_scored_against_the_line(api: Api) -> None:
    """A route in the paper's printed form is scored with the line's data; a broken one lists its faults;
    an unknown node is 422 naming the route."""
    made = small_line(api, towers=3)
    url = f"/lines/{made['line_id']}/evaluate"
    body = {"uav_profile_id": made["uav_profile_id"], "alpha": 1, "beta": 0}
    good = api.post(url, "planner", json=body | {"route": "test line H1 → 0 → 1 → 2 → test line H2"})
    assert good.status_code == 200, good.text
    scored = good.json()
    assert scored["feasible"] and [s["towers"] for s in scored["sorties"]] == [["0", "1", "2"]]
    assert scored["distance_m"] > 2 * 300
    missing_tower = api.post(url, "planner", json=body | {"route": ["test line H1", "0", "test line H1"]})
    assert missing_tower.status_code == 200 and not missing_tower.json()["feasible"]
    assert any("'1'" in v for v in missing_tower.json()["violations"])
    unknown = api.post(url, "planner", json=body | {"route": ["test line H1", "99", "test line H1"]})
    assert unknown.status_code == 422 and unknown.json()["errors"][0]["field"] == "route"
    not_a_hangar = api.post(url, "planner", json=body | {"route": ["0", "1", "2"]})
    assert not_a_hangar.status_code == 422 and not_a_hangar.json()["errors"][0]["field"] == "route"


def test_the_job_builds_the_instance_and_a_line_that_cannot_be_planned_fails_it(
    blocking_api: tuple[Api, Blocking],
) -> None:
    """POST /plans stores the request, not the instance: while the plan waits its instance is 409; a
    hangar deleted before its job starts fails the plan, naming the hangar."""
    api, solver = blocking_api
    made = small_line(api, towers=2)
    first = post_plan(api, made).json()["id"]
    assert solver.started.wait(10)
    second = post_plan(api, made, hangar_ids=made["hangar_ids"]).json()["id"]
    waiting = api.get(f"/plans/{second}/instance")
    assert waiting.status_code == 409 and "built when its job starts" in waiting.json()["detail"]
    gone = made["hangar_ids"][1]
    assert api.delete(f"/hangars/{gone}", "dispatcher").status_code == 204
    solver.release.set()
    assert wait_for(api, first, {"done"})["status"] == "done"
    failed = wait_for(api, second, {"done", "failed"})
    assert failed["status"] == "failed", failed
    assert failed["status_reason"] == f"the line cannot be planned so: hangar_ids: no hangar {gone}"
