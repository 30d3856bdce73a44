"""Bulk import of towers from CSV and GeoJSON, and GeoJSON output of lines."""

from __future__ import annotations

import json

from tests.app.conftest import BOTH, LINE_CSV, Api

pytestmark = BOTH

OSM = "© OpenStreetMap contributors"


def _line(api: Api, name: str = "Santivañez–Palca 230 kV") -> int:
    body = {"name": name, "voltage_kv": 230, "source": "OpenStreetMap way 758630749", "attribution": OSM}
    response = api.post("/lines", "dispatcher", json=body)
    assert response.status_code == 201, response.text
    return int(response.json()["id"])


def test_real_line_imports_in_order_and_exports_as_geojson(api: Api) -> None:
    """The 499-tower OSM line imports whole; its GeoJSON has the line, every tower in order, attribution."""
    line_id = _line(api)
    with LINE_CSV.open("rb") as f:
        done = api.post(f"/lines/{line_id}/towers/import", "dispatcher", files={"file": (LINE_CSV.name, f)})
    assert done.status_code == 201, done.text
    assert done.json()["imported"] == 499
    first = api.get("/towers", params={"line_id": line_id, "limit": 1}).json()["data"][0]
    assert first["external_id"] == "4916824883" and first["height_m"] == 40.0 and first["lat"] == -16.5746788
    doc = api.get(f"/lines/{line_id}/geojson").json()
    assert doc["type"] == "FeatureCollection" and doc["attribution"] == OSM
    (line,) = [f for f in doc["features"] if f["properties"]["kind"] == "line"]
    assert len(line["geometry"]["coordinates"]) == 499
    assert line["geometry"]["coordinates"][0] == [-67.9212381, -16.5746788]
    numbers = [f["properties"]["number"] for f in doc["features"] if f["properties"]["kind"] == "tower"]
    assert numbers == list(range(499))


def test_geojson_import_reads_points_and_properties(api: Api) -> None:
    """A FeatureCollection of Points imports with its properties; a third coordinate is ground elevation."""
    line_id = _line(api, "geo")
    features = [
        {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [-66.1 + k / 1000, -17.4, 2500 + k]},
            "properties": {"number": 10 + k, "name": f"T{k}", "osm_node_id": 77 + k, "height_m": 35},
        }
        for k in range(3)
    ]
    body = json.dumps({"type": "FeatureCollection", "features": features})
    files = {"file": ("t.geojson", body, "application/geo+json")}
    assert api.post(f"/lines/{line_id}/towers/import", "dispatcher", files=files).status_code == 201
    towers = api.get("/towers", params={"line_id": line_id}).json()["data"]
    assert [(t["number"], t["name"], t["external_id"]) for t in towers] == [
        (10, "T0", "77"),
        (11, "T1", "78"),
        (12, "T2", "79"),
    ]
    assert towers[2]["ground_elevation_m"] == 2502 and towers[0]["height_m"] == 35


def test_bad_rows_are_all_named_and_nothing_is_written(api: Api) -> None:
    """A CSV with bad rows is refused with 422 naming each row; no tower of it is stored."""
    line_id = _line(api, "bad")
    text = "seq,lat,lon\n0,-17.4,-66.1\n1,95,-66.1\n2,-17.4,abc\n"
    response = api.post(
        f"/lines/{line_id}/towers/import", "dispatcher", files={"file": ("t.csv", text, "text/csv")}
    )
    assert response.status_code == 422
    problem = response.json()
    assert problem["errors"][0]["field"] == "file"
    messages = " ".join(e["message"] for e in problem["errors"])
    assert "line 3: lat" in messages and "line 4: lon" in messages
    assert api.get("/towers", params={"line_id": line_id}).json()["count"] == 0


def test_import_refuses_numbers_already_on_the_line(api: Api) -> None:
    """Importing the same numbered towers twice is refused the second time and leaves the first."""
    line_id = _line(api, "twice")
    files = {"file": ("t.csv", "seq,lat,lon\n0,1,1\n1,1.001,1\n", "text/csv")}
    assert api.post(f"/lines/{line_id}/towers/import", "dispatcher", files=files).status_code == 201
    again = api.post(f"/lines/{line_id}/towers/import", "dispatcher", files=files)
    assert again.status_code == 422 and "already has towers numbered 0, 1" in again.json()["detail"]
    assert api.get("/towers", params={"line_id": line_id}).json()["count"] == 2


def test_unnumbered_rows_continue_after_the_highest_number(api: Api) -> None:
    """Towers without numbers are numbered in file order after the line's highest number."""
    line_id = _line(api, "append")
    for _ in range(2):
        files = {"file": ("t.csv", "lat,lon\n1,1\n1.001,1\n", "text/csv")}
        assert api.post(f"/lines/{line_id}/towers/import", "dispatcher", files=files).status_code == 201
    towers = api.get("/towers", params={"line_id": line_id}).json()["data"]
    assert [t["number"] for t in towers] == [0, 1, 2, 3]


def test_unknown_format_and_garbage_are_422(api: Api) -> None:
    """A file of unknown kind, non-UTF-8 bytes, or broken JSON is 422 with the reason."""
    line_id = _line(api, "garbage")
    url = f"/lines/{line_id}/towers/import"
    unknown = api.post(url, "dispatcher", files={"file": ("t.bin", b"x", "application/octet-stream")})
    assert unknown.status_code == 422 and "format" in unknown.json()["detail"]
    latin = api.post(url, "dispatcher", params={"format": "csv"}, files={"file": ("t", b"lat,lon\n\xff,1\n")})
    assert latin.status_code == 422 and "UTF-8" in latin.json()["detail"]
    broken = api.post(url, "dispatcher", params={"format": "geojson"}, files={"file": ("t", b"{")})
    assert broken.status_code == 422 and "not JSON" in broken.json()["detail"]
