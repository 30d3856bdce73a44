"""End to end through HTTP with keys of the right roles: import the real line and risk records, train,
assess, site hangars, plan with the real planner, poll to done, fetch the plan's GeoJSON."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from tests.app.conftest import BOTH, LINE_CSV, Api, make_keys, service_settings
from tests.app.test_risk_and_siting import decision_table, finished, trained

pytestmark = BOTH
OSM = "© OpenStreetMap contributors"


@pytest.fixture
def real_api(db_url: str) -> Iterator[Api]:
    with TestClient(create_app(service_settings(db_url))) as client:
        yield Api(client, make_keys(db_url))


def test_real_line_from_import_to_plan_geojson(real_api: Api) -> None:
    """The 499-tower line is imported and its hangars sited (dispatcher/planner), a synthetic decision
    table imported, a model trained and the line assessed (planner), planned with the real planner,
    and read back as GeoJSON (viewer); a viewer may do none of the writes."""
    api = real_api
    line = api.post("/lines", "dispatcher", json={"name": "Santivañez–Palca", "attribution": OSM}).json()
    with LINE_CSV.open("rb") as f:
        files = {"file": (LINE_CSV.name, f)}
        imported = api.post(f"/lines/{line['id']}/towers/import", "dispatcher", files=files)
    assert imported.json()["imported"] == 499
    paper_uav = {"name": "paper UAV", "cruise_speed_mps": 20, "endurance_s": 2280, "reserve_fraction": 0.2}
    profile = api.post("/uav-profiles", "dispatcher", json=paper_uav).json()

    table = {"file": ("table.csv", decision_table(499, n=600, abnormal=250), "text/csv")}
    assert api.post(f"/lines/{line['id']}/risk-records/import", "viewer", files=table).status_code == 403
    assert api.post(f"/lines/{line['id']}/risk-records/import", "planner", files=table).status_code == 403
    assert api.post(f"/lines/{line['id']}/risk-records/import", "dispatcher", files=table).status_code == 201
    assert trained(api, {"line_id": line["id"]})["status"] == "done"
    assessed = api.post(f"/lines/{line['id']}/risk-assessments", "planner", json={}).json()
    assert assessed["assessed"] == 499 and assessed["unassessed_towers"] == []

    # k-means with 10 hangars serves every tower of this line (bench/README.md, "Hangar siting").
    siting = {"uav_profile_id": profile["id"], "k": [10], "fewest": False, "time_limit_s": 1}
    run = finished(
        api,
        api.post(
            f"/lines/{line['id']}/siting", "dispatcher", json=siting | {"apply": True, "battery_sets": 60}
        ),
    )
    assert run["status"] == "done" and len(run["created_hangar_ids"]) == 10, run

    body = {"line_id": line["id"], "uav_profile_id": profile["id"], "time_limit_s": 3, "alpha": 1, "beta": 0}
    assert api.post("/plans", "viewer", json=body).status_code == 403
    accepted = api.post("/plans", "planner", json=body)
    assert accepted.status_code == 202
    deadline = time.monotonic() + 120
    plan = api.get(accepted.json()["url"]).json()
    while plan["status"] in ("queued", "running") and time.monotonic() < deadline:
        time.sleep(0.2)
        plan = api.get(accepted.json()["url"]).json()
    assert plan["status"] == "done", plan["status_reason"]
    assert plan["result"]["feasible"] and plan["metrics"]["unassessed_towers"] == 0
    visited = [n for s in plan["result"]["sorties"] for n in s["towers"]]
    assert sorted(visited, key=int) == [str(k) for k in range(499)]
    doc = api.get(f"/plans/{plan['id']}/geojson").json()
    assert doc["attribution"] == OSM
    sorties = [f for f in doc["features"] if f["properties"]["kind"] == "sortie"]
    assert len(sorties) == len(plan["result"]["sorties"])
    assert sum(len(f["geometry"]["coordinates"]) - 2 for f in sorties) == 499
    line_doc = api.get(f"/lines/{line['id']}/geojson").json()
    assert all(
        f["properties"]["p_high"] is not None
        for f in line_doc["features"]
        if f["properties"]["kind"] == "tower"
    )
