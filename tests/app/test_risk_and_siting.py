"""Risk through the API (train on stored records, assess a line, plans take the scores) and hangar
siting for a line (compare layouts, apply the chosen one)."""

from __future__ import annotations

import time
from typing import Any

from planner.risk import RiskModel, score
from planner.risk.io import format_table
from planner.risk.synthetic import synthetic_records
from tests.app.conftest import BOTH, Api, small_line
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


def test_train_assess_and_plan_with_the_scores(api: Api) -> None:
    """A model trained on the line's records scores each tower from its newest record; a plan takes those
    scores as risk; training the same data again returns the same model."""
    made = small_line(api, towers=6)
    line_id = made["line_id"]
    table = decision_table(6)
    _import(api, line_id, table)
    trained = api.post("/risk-models", "planner", json={"line_id": line_id, "folds": 4})
    assert trained.status_code == 201, trained.text
    model = trained.json()
    assert model["version"].startswith("nb-") and "cross_validation" in model["metrics"]
    again = api.post("/risk-models", "planner", json={"line_id": line_id, "folds": 4})
    assert again.status_code == 200 and again.json()["id"] == model["id"]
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


def test_training_and_assessing_need_data(api: Api) -> None:
    """Training without records, or assessing without a model, is 422 with the reason."""
    made = small_line(api, towers=2)
    no_model = api.post(f"/lines/{made['line_id']}/risk-assessments", "planner", json={})
    assert no_model.status_code == 422 and no_model.json()["errors"][0]["field"] == "model_id"
    empty = api.post("/risk-models", "planner", json={"line_id": made["line_id"]})
    assert empty.status_code == 422
    bad = api.post("/risk-models", "planner", json={"thresholds": {"hazard_level": [1.0]}})
    assert bad.status_code == 422 and "not a continuous factor" in bad.json()["detail"]


def _site(api: Api, made: dict[str, Any], **extra: Any) -> Any:
    body = {"uav_profile_id": made["uav_profile_id"], "k": [1, 2], "time_limit_s": 0.5} | extra
    role = "dispatcher" if extra.get("apply") else "planner"  # applying a layout changes hangars
    return api.post(f"/lines/{made['line_id']}/siting", role, json=body)


def sited(api: Api, accepted: Any, timeout_s: float = 120) -> dict[str, Any]:
    """The siting run a 202 queued, once its job has ended."""
    assert accepted.status_code == 202, accepted.text
    assert accepted.headers["location"] == accepted.json()["url"]
    deadline = time.monotonic() + timeout_s
    while (run := api.get(accepted.json()["url"]).json())["status"] in ("queued", "running"):
        assert time.monotonic() < deadline, run
        time.sleep(0.05)
    return dict(run)


def test_siting_compares_layouts_and_applies_the_chosen_one(api: Api) -> None:
    """Siting a 10-tower line is a job that compares k = 1, 2 and the fewest hangars; applied, the chosen
    layout becomes the line's hangars, and a plan over just those hangars is done and feasible; siting
    it again the same way fails, naming the hangars in the way."""
    made = small_line(api, towers=10)
    result = sited(api, _site(api, made, apply=True, battery_sets=10))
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
    again = sited(api, _site(api, made, apply=True))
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
    not_made = sited(api, _site(api, made, k=[1], choose_k=5))
    assert not_made["status"] == "failed"
    assert not_made["status_reason"] == "choose_k: no layout with k = 5 was compared"
