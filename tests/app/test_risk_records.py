"""Risk records: the decision table is stored, imported from CSV per line, filtered; assessments and
models are listed."""

from __future__ import annotations

from app import db
from app.models import RiskAssessment, RiskModel, Tower
from tests.app.conftest import BOTH, Api, small_line

pytestmark = BOTH
HEADER = "tower,observed_on,abnormal_freq_per_year,slope_deg,residential_km,river_km,footing_tilt_permille,"
HEADER += "hazard_level,state\n"


def test_decision_table_imports_and_filters(api: Api) -> None:
    """A CSV decision table imports with tower numbers mapped to the line's towers and levels normalised."""
    made = small_line(api, towers=3)
    rows = "0,2025-05-01,2,15,0.5,1.2,3,II,abnormal\n1,,0,5,3,,1,4,normal\n2,2025-05-02,,,,,,,\n"
    files = {"file": ("r.csv", HEADER + rows, "text/csv")}
    done = api.post(f"/lines/{made['line_id']}/risk-records/import", "dispatcher", files=files)
    assert done.status_code == 201, done.text
    assert done.json()["imported"] == 3
    records = api.get("/risk-records", params={"line_id": made["line_id"]}).json()["data"]
    assert [(r["hazard_level"], r["state"]) for r in records] == [
        ("II", "abnormal"),
        ("IV", "normal"),
        (None, None),
    ]
    assert records[1]["river_km"] is None and records[0]["slope_deg"] == 15
    abnormal = api.get("/risk-records", params={"state": "abnormal"}).json()
    assert abnormal["count"] == 1 and abnormal["data"][0]["observed_on"] == "2025-05-01"


def test_bad_rows_are_named_and_nothing_is_stored(api: Api) -> None:
    """A slope over 90°, an unknown tower number and an unknown state are each named by file line."""
    made = small_line(api, towers=2)
    rows = "0,2025-05-01,1,95,1,1,1,I,normal\n7,2025-05-01,1,5,1,1,1,I,normal\n1,2025-05-01,1,5,1,1,1,I,odd\n"
    response = api.post(
        f"/lines/{made['line_id']}/risk-records/import",
        "dispatcher",
        files={"file": ("r.csv", HEADER + rows, "text/csv")},
    )
    assert response.status_code == 422
    messages = [e["message"] for e in response.json()["errors"]]
    assert any(m.startswith("line 2: slope_deg") for m in messages)
    assert any(m.startswith("line 3: tower") for m in messages)
    assert any(m.startswith("line 4: state") for m in messages)
    assert api.get("/risk-records").json()["count"] == 0


def test_single_record_crud_and_roles(api: Api) -> None:
    """A record is created by a dispatcher (not a viewer or planner), read back, and deleted."""
    made = small_line(api, towers=1)
    tower_id = api.get("/towers", params={"line_id": made["line_id"]}).json()["data"][0]["id"]
    body = {
        "tower_id": tower_id,
        "observed_on": "2025-01-02",
        "hazard_level": "level III",
        "state": "high-risk",
    }
    assert api.post("/risk-records", "viewer", json=body).status_code == 403
    made_record = api.post("/risk-records", "dispatcher", json=body)
    assert made_record.status_code == 201
    record = made_record.json()
    assert record["hazard_level"] == "III" and record["state"] == "abnormal"
    assert api.get(f"/risk-records/{record['id']}").json() == record
    assert api.delete(f"/risk-records/{record['id']}", "dispatcher").status_code == 204
    assert api.get(f"/risk-records/{record['id']}").status_code == 404
    missing = api.post("/risk-records", "dispatcher", json=body | {"tower_id": 999})
    assert missing.status_code == 422 and missing.json()["errors"][0]["field"] == "tower_id"


def test_assessments_and_models_are_listed(api: Api, db_url: str) -> None:
    """Assessments list newest first and filter by line and version; models list and show."""
    made = small_line(api, towers=2)
    sessions = db.session_factory(db.make_engine(db_url))
    with sessions() as session:
        towers = session.query(Tower).filter_by(line_id=made["line_id"]).order_by(Tower.number).all()
        session.add(RiskModel(version="nb-1", parameters={"a": 1}, metrics={"auc": 0.8}))
        session.add_all(
            [
                RiskAssessment(tower_id=t.id, p_high=0.1 * (k + 1), model_version="nb-1")
                for k, t in enumerate(towers)
            ]
        )
        session.commit()
    listed = api.get("/risk-assessments", params={"line_id": made["line_id"], "model_version": "nb-1"}).json()
    assert [a["p_high"] for a in listed["data"]] == [0.2, 0.1]
    assert api.get("/risk-assessments", params={"model_version": "other"}).json()["count"] == 0
    models = api.get("/risk-models").json()
    assert [m["version"] for m in models["data"]] == ["nb-1"]
    assert api.get(f"/risk-models/{models['data'][0]['id']}").json()["metrics"] == {"auc": 0.8}
