"""Risk through the API (train on stored records in a job, assess a line, plans take the scores) and
hangar siting for a line (compare layouts, apply the chosen one)."""

from __future__ import annotations

import time
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy import func, select

from app import db
from app.main import create_app
from app.models import TrainingRun
from app.schemas.risk import TrainRequest
from planner.risk import RiskModel, score
from planner.risk.io import format_table
from planner.risk.synthetic import synthetic_records
from tests.app.conftest import BOTH, Api, service_settings, small_line
from tests.app.test_plans import post_plan, wait_for

pytestmark = BOTH


def decision_table(towers: int, n: int = 80, abnormal: int = 30) -> str:
    """A synthetic decision table (labelled SYN in planner.risk) spread over the line's towers in turn,
    each row dated so that a tower's last row is its newest."""
    lines = format_table(synthetic_records(n, abnormal, seed=3)).splitlines()
    header, rows = lines[0].split(","), [r.split(",") for r in lines[1:]]
    out = ["tower,observed_on," + ",".join(header[1:])]
    for k, row in enumerate(rows):
        out.append(f"{k % towers},2025-{1 + k // (towers * 2):02d}-{1 + k % 28:02d}," + ",".join(row[1:]))
    return "\n".join(out) + "\n"


def _import(api: Api, line_id: int, table: str) -> None:
    files = {"file": ("table.csv", table, "text/csv")}
    response = api.post(f"/lines/{line_id}/risk-records/import", "dispatcher", files=files)
    assert response.status_code == 201, response.text


def finished(api: Api, accepted: Any, timeout_s: float = 120) -> dict[str, Any]:
    """The run (siting, training) a 202 queued, once its job has ended."""
    assert accepted.status_code == 202, accepted.text
    assert accepted.headers["location"] == accepted.json()["url"]
    return run_at(api, accepted.json()["url"], timeout_s)


def run_at(api: Api, url: str, timeout_s: float = 120) -> dict[str, Any]:
    """The run at `url`, once its job has ended."""
    deadline = time.monotonic() + timeout_s
    while (run := api.get(url).json())["status"] in ("queued", "running"):
        assert time.monotonic() < deadline, run
        time.sleep(0.05)
    return dict(run)


def trained(api: Api, body: dict[str, Any]) -> dict[str, Any]:
    """The training run `POST /risk-models` queued for `body`, once its job has ended."""
    return finished(api, api.post("/risk-models", "planner", json=body))


def test_train_assess_and_plan_with_the_scores(api: Api) -> None:
    """Training is a job: the 202 names the run to poll, done with the model. That model, trained on the
    line's records, scores each tower from its newest record; a plan takes those scores as risk;
    training the same data again is done with the same model, not created again."""
    made = small_line(api, towers=6)
    line_id = made["line_id"]
    table = decision_table(6)
    _import(api, line_id, table)
    accepted = api.post("/risk-models", "planner", json={"line_id": line_id, "folds": 4})
    assert accepted.status_code == 202 and accepted.json()["status"] == "queued", accepted.text
    assert accepted.headers["location"].endswith(f"/risk-trainings/{accepted.json()['id']}")
    training = finished(api, accepted)
    assert training["status"] == "done" and training["created"] is True, training["status_reason"]
    assert training["request"]["line_id"] == line_id and training["finished_at"] is not None
    model = api.get(f"/risk-models/{training['model_id']}").json()
    assert model["version"].startswith("nb-") and "cross_validation" in model["metrics"]
    again = trained(api, {"line_id": line_id, "folds": 4})
    assert again["id"] != training["id"] and again["status"] == "done", again["status_reason"]
    assert again["created"] is False and again["model_id"] == model["id"]
    run = api.post(f"/lines/{line_id}/risk-assessments", "planner", json={})
    assert run.status_code == 201, run.text
    assert run.json() == {
        "line_id": line_id,
        "model_version": model["version"],
        "assessed": 6,
        "unassessed_towers": [],
    }
    towers = api.get("/towers", params={"line_id": line_id}).json()["data"]
    p_by_number = {}
    for t in towers:
        (a,) = api.get("/risk-assessments", params={"tower_id": t["id"]}).json()["data"]
        p_by_number[str(t["number"])] = a["p_high"]
    newest = {}
    for row in table.splitlines()[1:]:
        tower, observed, *factors = row.split(",")
        newest[tower] = max(newest.get(tower, ("", [])), (observed, factors))
    names = table.splitlines()[0].split(",")[2:]
    rows = [{"tower_id": n, **dict(zip(names, f, strict=True))} for n, (_, f) in newest.items()]
    expected = {s.tower_id: s.p_high for s in score(RiskModel.from_dict(model["parameters"]), rows)}
    assert p_by_number == expected
    plan_id = post_plan(api, made).json()["id"]
    assert wait_for(api, plan_id, {"done"})["metrics"]["unassessed_towers"] == 0
    instance = api.get(f"/plans/{plan_id}/instance").json()
    assert {t["id"]: t["risk"] for t in instance["towers"]} == expected


def test_bad_training_requests_are_422_at_once_and_store_no_run(api: Api, db_url: str) -> None:
    """An unknown line, thresholds that do not increase or thresholds of the ordinal factor are 422 at
    once, naming what is wrong, and no training run is stored."""
    unknown = api.post("/risk-models", "planner", json={"line_id": 999_999})
    assert unknown.status_code == 422 and unknown.json()["errors"][0]["field"] == "line_id"
    decreasing = api.post("/risk-models", "planner", json={"thresholds": {"slope_deg": [15.0, 5.0]}})
    assert decreasing.status_code == 422
    assert "thresholds of 'slope_deg' must be finite and strictly increasing" in decreasing.json()["detail"]
    ordinal = api.post("/risk-models", "planner", json={"thresholds": {"hazard_level": [1.0]}})
    assert ordinal.status_code == 422 and "not a continuous factor" in ordinal.json()["detail"]
    engine = db.make_engine(db_url)
    with db.session_factory(engine)() as session:
        assert session.scalar(select(func.count()).select_from(TrainingRun)) == 0
    engine.dispose()


def test_records_that_cannot_train_fail_the_run_saying_why(api: Api) -> None:
    """No records, or records of one state only, are found by the job: the run fails with the reason and
    stores no model, so assessing the line is still 422 for want of one."""
    made = small_line(api, towers=2)
    empty = trained(api, {"line_id": made["line_id"]})
    assert empty["status"] == "failed" and empty["model_id"] is None and empty["created"] is None
    assert empty["status_reason"] == (
        "the records cannot train a model: the decision table is empty: training needs records of both states"
    )
    _import(api, made["line_id"], decision_table(2, n=20, abnormal=0))
    normal_only = trained(api, {"line_id": made["line_id"]})
    assert normal_only["status"] == "failed" and normal_only["model_id"] is None
    assert "the decision table has only 'normal' records (20)" in normal_only["status_reason"]
    no_model = api.post(f"/lines/{made['line_id']}/risk-assessments", "planner", json={})
    assert no_model.status_code == 422 and no_model.json()["errors"][0]["field"] == "model_id"


def test_a_restart_settles_this_replicas_training_runs(api: Api, db_url: str) -> None:
    """At a start the service fails its runs left running (their job died with it), runs its queued ones
    and leaves another replica's alone."""
    made = small_line(api, towers=6)
    _import(api, made["line_id"], decision_table(6))
    request = TrainRequest(line_id=made["line_id"], folds=4).model_dump(mode="json")
    engine = db.make_engine(db_url)
    with db.session_factory(engine)() as session:
        runs = {
            name: TrainingRun(request=request, status=status, replica=replica)
            for name, status, replica in (
                ("running", "running", "test"),
                ("queued", "queued", "test"),
                ("other", "running", "other-replica"),
            )
        }
        session.add_all(runs.values())
        session.commit()
    engine.dispose()
    # training needs no planner kernels: none are loaded
    with TestClient(create_app(service_settings(db_url), warm_up=None)) as client:
        again = Api(client, api.keys)
        failed = again.get(f"/risk-trainings/{runs['running'].id}").json()
        assert failed["status"] == "failed" and failed["status_reason"].startswith("interrupted")
        queued = run_at(again, f"/risk-trainings/{runs['queued'].id}")
        assert queued["status"] == "done" and queued["model_id"] is not None, queued["status_reason"]
        assert again.get(f"/risk-trainings/{runs['other'].id}").json()["status"] == "running"


def _site(api: Api, made: dict[str, Any], **extra: Any) -> Any:
    body = {"uav_profile_id": made["uav_profile_id"], "k": [1, 2], "time_limit_s": 0.5} | extra
    role = "dispatcher" if extra.get("apply") else "planner"  # applying a layout changes hangars
    return api.post(f"/lines/{made['line_id']}/siting", role, json=body)


def test_siting_compares_layouts_and_applies_the_chosen_one(api: Api) -> None:
    """Siting a 10-tower line is a job that compares k = 1, 2 and the fewest hangars; applied, the chosen
    layout becomes the line's hangars, and a plan over just those hangars is done and feasible; siting
    it again the same way fails, naming the hangars in the way."""
    made = small_line(api, towers=10)
    result = finished(api, _site(api, made, apply=True, battery_sets=10))
    assert result["status"] == "done", result["status_reason"]
    assert [layout["k"] for layout in result["layouts"]][:2] == [1, 2]
    chosen = result["layouts"][result["chosen"]]
    assert chosen["serves_all"] and len(result["created_hangar_ids"]) == chosen["k"]
    hangars = [api.get(f"/hangars/{h}").json() for h in result["created_hangar_ids"]]
    assert [(round(h["lat"], 9), round(h["lon"], 9)) for h in hangars] == [
        (round(h["lat"], 9), round(h["lon"], 9)) for h in chosen["hangars"]
    ]
    assert all(h["line_id"] == made["line_id"] and h["battery_sets"] == 10 for h in hangars)
    plan_id = post_plan(api, made, hangar_ids=result["created_hangar_ids"]).json()["id"]
    assert wait_for(api, plan_id, {"done", "failed"})["result"]["feasible"]
    again = finished(api, _site(api, made, apply=True))
    assert again["status"] == "failed" and "exist: delete them" in again["status_reason"]
    assert again["created_hangar_ids"] is None


def test_siting_validation(api: Api) -> None:
    """A missing profile, nothing to compare, a k not compared or more hangars than tower groups is 422
    at once; a choice among layouts the job did not make fails the run, saying so."""
    made = small_line(api, towers=3)
    assert _site(api, made, uav_profile_id=999).json()["errors"][0]["field"] == "uav_profile_id"
    assert _site(api, made, k=[], fewest=False).json()["errors"][0]["field"] == "k"
    assert _site(api, made, k=[1], fewest=False, choose_k=5).json()["errors"][0]["field"] == "choose_k"
    too_many = _site(api, made, k=[2])
    assert too_many.status_code == 422 and "k=2 is larger" in too_many.json()["detail"]
    not_made = finished(api, _site(api, made, k=[1], choose_k=5))
    assert not_made["status"] == "failed"
    assert not_made["status_reason"] == "choose_k: no layout with k = 5 was compared"
