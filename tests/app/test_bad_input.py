"""Inputs that used to reach a 500 (issue 13): each is a 4xx problem+json that names what is at fault,
and nothing of the request is stored."""

from __future__ import annotations

import json
from typing import Any

import pytest

from tests.app.conftest import BOTH, Api, small_line


def _refused(response: Any, field: str, status: int = 422) -> dict[str, Any]:
    """The answer is a problem+json of `status` whose `errors` name `field`; returns the body."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == "application/problem+json"
    body: dict[str, Any] = response.json()
    assert field in {e["field"] for e in body.get("errors", [])}, body
    return body


@BOTH
@pytest.mark.parametrize(
    ("path", "param"),
    [
        ("/lines", "name"),
        ("/towers", "name"),
        ("/uav-profiles", "name"),
        ("/risk-assessments", "model_version"),
    ],
)
def test_nul_in_a_text_filter_is_refused_naming_the_parameter(api: Api, path: str, param: str) -> None:
    """A NUL character in a list route's text filter is a 422 naming the query parameter."""
    _refused(api.get(f"{path}?{param}=a%00b"), f"query.{param}")


@BOTH
@pytest.mark.parametrize(
    ("path", "body", "field"),
    [
        ("/lines", {"name": "a\x00b"}, "body.name"),
        ("/lines", {"name": "ok", "source": "\x00"}, "body.source"),
        (
            "/uav-profiles",
            {"name": "q\x00", "cruise_speed_mps": 10, "endurance_s": 60, "reserve_fraction": 0},
            "body.name",
        ),
    ],
)
def test_nul_in_a_stored_text_field_is_refused(api: Api, path: str, body: dict[str, Any], field: str) -> None:
    """A NUL character in a text field of a body is a 422 naming the field; nothing is stored."""
    _refused(api.post(path, "dispatcher", json=body), field)
    assert api.get(path).json()["count"] == 0


@BOTH
def test_nul_in_a_tower_csv_name_is_refused(api: Api) -> None:
    """A NUL character in a tower file's name cell is a 422 naming the line; no tower is stored."""
    line_id = api.post("/lines", "dispatcher", json={"name": "l"}).json()["id"]
    body = _import_towers(api, line_id, "lat,lon,name\n-17.4,-66.1,a\x00b\n")
    assert "line 2" in body["detail"]
    assert api.get(f"/towers?line_id={line_id}").json()["count"] == 0


def _import_towers(api: Api, line_id: int, content: str | bytes, name: str = "towers.csv") -> dict[str, Any]:
    """Import a tower file expected to be refused; returns the problem body."""
    response = api.post(f"/lines/{line_id}/towers/import", "dispatcher", files={"file": (name, content)})
    return _refused(response, "file")


def _import_records(api: Api, line_id: int, content: str) -> dict[str, Any]:
    response = api.post(
        f"/lines/{line_id}/risk-records/import", "dispatcher", files={"file": ("records.csv", content)}
    )
    return _refused(response, "file")


BROKEN_CSV = {
    "a field over the csv module's limit": "lat,lon,name\n-17.4,-66.1,ok\n-17.5,-66.1,"
    + "x" * 131_073
    + "\n",
    "a repeated column": "lat,lon,lat\n-17.4,-66.1,-17.5\n",
    "an unbalanced quote": 'lat,lon,name\n-17.4,-66.1,ok\n-17.5,-66.1,"open\n',
}
BROKEN_LINE = {"a field over the csv module's limit": 3, "a repeated column": 1, "an unbalanced quote": 3}


@BOTH
@pytest.mark.parametrize("case", sorted(BROKEN_CSV))
def test_broken_tower_csv_is_refused_naming_the_line(api: Api, case: str) -> None:
    """A tower CSV with a cell over 131,072 characters, a repeated column or an open quote is a 422
    naming the line; no tower is stored."""
    line_id = api.post("/lines", "dispatcher", json={"name": "l"}).json()["id"]
    body = _import_towers(api, line_id, BROKEN_CSV[case])
    assert f"line {BROKEN_LINE[case]}" in body["detail"], body
    assert api.get(f"/towers?line_id={line_id}").json()["count"] == 0


RECORDS_HEADER = "tower,observed_on,slope_deg,state\n"
BROKEN_RECORDS = {
    "a field over the csv module's limit": (
        RECORDS_HEADER + "0,2024-01-01,10,normal\n1,2024-01-01," + "9" * 131_073 + ",normal\n",
        3,
    ),
    "a repeated column": ("tower,slope_deg,slope_deg\n0,10,20\n", 1),
    "an unbalanced quote": (RECORDS_HEADER + '0,2024-01-01,10,normal\n1,2024-01-01,"10,normal\n', 3),
    "a superscript digit as the tower": (
        RECORDS_HEADER + "0,2024-01-01,10,normal\n²,2024-01-01,10,normal\n",
        3,
    ),
    "a tower number of 5000 digits": (RECORDS_HEADER + "1" * 5000 + ",2024-01-01,10,normal\n", 2),
}


@BOTH
@pytest.mark.parametrize("case", sorted(BROKEN_RECORDS))
def test_broken_risk_record_csv_is_refused_naming_the_line(api: Api, case: str) -> None:
    """A risk-record CSV with a huge cell, a repeated column, an open quote or a tower cell int() refuses
    is a 422 naming the line; no record is stored."""
    line = small_line(api)
    content, line_number = BROKEN_RECORDS[case]
    body = _import_records(api, line["line_id"], content)
    assert f"line {line_number}" in body["detail"], body
    assert api.get("/risk-records").json()["count"] == 0


def _feature(props: dict[str, Any], coordinates: str = "[-66.1, -17.4]") -> str:
    geometry = f'{{"type": "Point", "coordinates": {coordinates}}}'
    return f'{{"type": "Feature", "geometry": {geometry}, "properties": {json.dumps(props)}}}'


@BOTH
@pytest.mark.parametrize(
    "content",
    [
        '{"type": "FeatureCollection", "features": ['
        + _feature({"name": "x"}).replace('"x"', "[" * 100_000 + "]" * 100_000)
        + "]}",
        '{"type": "FeatureCollection", "features": ['
        + _feature({}, "[-66.1, -17.4, " + "1" * 5000 + "]")
        + "]}",
    ],
    ids=["deeply nested", "an integer of 5000 digits"],
)
def test_geojson_python_cannot_read_is_refused(api: Api, content: str) -> None:
    """Deeply nested GeoJSON (RecursionError) and an integer over Python's 4,300-digit conversion limit
    (ValueError) are a 422 on the file; no tower is stored."""
    line_id = api.post("/lines", "dispatcher", json={"name": "l"}).json()["id"]
    _import_towers(api, line_id, content, "towers.geojson")
    assert api.get(f"/towers?line_id={line_id}").json()["count"] == 0


def test_a_wpl_mission_file_is_documented_as_text(api: Api) -> None:
    """The mission file route lists both of its media types: JSON (.plan) and text (WPL 110)."""
    spec = api.client.get("/openapi.json").json()
    content = spec["paths"]["/plans/{plan_id}/missions/{sortie}"]["get"]["responses"]["200"]["content"]
    assert {"application/json", "text/plain"} <= set(content)


NOT_NULL = [
    ("/lines", "line_id", "name"),
    ("/towers", "tower_id", "lat"),
    ("/towers", "tower_id", "name"),
    ("/hangars", "hangar_id", "battery_sets"),
    ("/hangars", "hangar_id", "landing_target"),
    ("/uav-profiles", "uav_profile_id", "endurance_s"),
    ("/vehicles", "vehicle_id", "connection_url"),
    ("/schedules", "schedule_id", "cron"),
]


def _resources(api: Api) -> dict[str, int]:
    """One of each resource that has a PATCH route, by the name of its id."""
    line = small_line(api)
    ids = {"line_id": line["line_id"], "hangar_id": line["hangar_ids"][0]}
    ids["uav_profile_id"] = line["uav_profile_id"]
    ids["tower_id"] = api.get(f"/towers?line_id={line['line_id']}").json()["data"][0]["id"]
    vehicle = {
        "name": "v",
        "connection_url": "udp://127.0.0.1:14550",
        "uav_profile_id": ids["uav_profile_id"],
    }
    ids["vehicle_id"] = api.post("/vehicles", "dispatcher", json=vehicle).json()["id"]
    schedule = {"line_id": line["line_id"], "uav_profile_id": ids["uav_profile_id"]}
    ids["schedule_id"] = api.post("/schedules", "planner", json=schedule).json()["id"]
    return ids


@BOTH
def test_patch_with_null_where_the_server_refuses_it(api: Api) -> None:
    """PATCH with null for a field that cannot be empty is a 422 naming the field, and the OpenAPI schema
    does not offer null for it (it stays optional to leave out)."""
    ids = _resources(api)
    spec = api.client.get("/openapi.json").json()
    for path, id_name, field in NOT_NULL:
        role = "planner" if path == "/schedules" else "dispatcher"
        _refused(api.patch(f"{path}/{ids[id_name]}", role, json={field: None}), f"body.{field}")
        item = next(p for p in spec["paths"] if p.startswith(f"{path}/{{") and p.count("/") == 2)
        ref = spec["paths"][item]["patch"]["requestBody"]["content"]["application/json"]
        schema = spec["components"]["schemas"][ref["schema"]["$ref"].rsplit("/", 1)[1]]
        assert "null" not in json.dumps(schema["properties"][field]), (path, field)
        assert field not in schema.get("required", [])


@BOTH
def test_patch_with_null_where_null_means_empty(api: Api) -> None:
    """null is still taken (and documented) where the column may be empty: a line's voltage."""
    line = small_line(api)
    answer = api.patch(f"/lines/{line['line_id']}", "dispatcher", json={"voltage_kv": None})
    assert answer.status_code == 200, answer.text
    assert answer.json()["voltage_kv"] is None


@pytest.mark.parametrize(
    ("path", "method"), [("/lines", "POST"), ("/lines/1", "PATCH"), ("/plans", "POST"), ("/me", "GET")]
)
def test_options_allow_lists_every_method_of_the_path(api: Api, path: str, method: str) -> None:
    """OPTIONS is a 405 problem whose Allow header lists every method the path has."""
    answer = api.call("OPTIONS", path, "viewer")
    assert answer.status_code == 405
    assert answer.headers["content-type"] == "application/problem+json"
    assert method in {m.strip() for m in answer.headers["allow"].split(",")}


@BOTH
def test_booleans_are_not_numbers(api: Api) -> None:
    """`false` for a number of seconds and `true` for an id are a 422 naming the field."""
    line = small_line(api)
    tower = api.get(f"/towers?line_id={line['line_id']}").json()["data"][0]
    _refused(api.patch(f"/towers/{tower['id']}", "dispatcher", json={"inspect_s": False}), "body.inspect_s")
    _refused(
        api.post(f"/lines/{line['line_id']}/risk-assessments", "planner", json={"model_id": True}),
        "body.model_id",
    )
    tower_body = {"line_id": line["line_id"], "number": True, "lat": -17.0, "lon": -66.0}
    _refused(api.post("/towers", "dispatcher", json=tower_body), "body.number")
