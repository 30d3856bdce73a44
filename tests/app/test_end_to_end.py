"""End to end through HTTP with keys of the right roles: import the real line, place hangars, plan it
with the real planner, poll to done, fetch the plan's GeoJSON."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from tests.app.conftest import BOTH, LINE_CSV, Api, make_keys, service_settings

pytestmark = BOTH
OSM = "© OpenStreetMap contributors"


@pytest.fixture
def real_api(db_url: str) -> Iterator[Api]:
    with TestClient(create_app(service_settings(db_url))) as client:
        yield Api(client, make_keys(db_url))


def test_real_line_from_import_to_plan_geojson(real_api: Api) -> None:
    """The 499-tower line is imported (dispatcher), planned (planner) and read back (viewer)."""
    api = real_api
    line = api.post("/lines", "dispatcher", json={"name": "Santivañez–Palca", "attribution": OSM}).json()
    with LINE_CSV.open("rb") as f:
        imported = api.post(
            f"/lines/{line['id']}/towers/import", "dispatcher", files={"file": (LINE_CSV.name, f)}
        )
    assert imported.json()["imported"] == 499
    towers = api.get("/towers", params={"line_id": line["id"], "limit": 1000}).json()["data"]
    for k, tower in enumerate(towers[::8]):
        body = {"name": f"H{k}", "line_id": line["id"], "lat": tower["lat"] + 0.001, "lon": tower["lon"]}
        assert api.post("/hangars", "dispatcher", json=body | {"battery_sets": 40}).status_code == 201
    paper_uav = {"name": "paper UAV", "cruise_speed_mps": 20, "endurance_s": 2280, "reserve_fraction": 0.2}
    profile = api.post("/uav-profiles", "dispatcher", json=paper_uav).json()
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
    assert plan["result"]["feasible"] and plan["metrics"]["unassessed_towers"] == 499
    visited = [n for s in plan["result"]["sorties"] for n in s["towers"]]
    assert sorted(visited, key=int) == [str(k) for k in range(499)]
    doc = api.get(f"/plans/{plan['id']}/geojson").json()
    assert doc["attribution"] == OSM
    sorties = [f for f in doc["features"] if f["properties"]["kind"] == "sortie"]
    assert len(sorties) == len(plan["result"]["sorties"])
    assert sum(len(f["geometry"]["coordinates"]) - 2 for f in sorties) == 499
