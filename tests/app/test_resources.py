"""CRUD with pagination and filters for lines, towers, hangars, UAV profiles and vehicles."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.app.conftest import BOTH, Api, small_line

pytestmark = BOTH


def test_line_crud_round_trip(api: Api) -> None:
    """A line is created, read, changed, listed by name and deleted, with its towers."""
    made = small_line(api, towers=4)
    line_id = made["line_id"]
    got = api.get(f"/lines/{line_id}").json()
    assert got["name"] == "test line" and got["tower_count"] == 4 and got["attribution"] == "test data"
    changed = api.patch(f"/lines/{line_id}", "dispatcher", json={"voltage_kv": 230}).json()
    assert changed["voltage_kv"] == 230 and changed["name"] == "test line"
    assert api.get("/lines", params={"name": "test"}).json()["count"] == 1
    assert api.get("/lines", params={"name": "nothing like it"}).json()["count"] == 0
    assert api.delete(f"/lines/{line_id}", "dispatcher").status_code == 204
    assert api.get(f"/lines/{line_id}").status_code == 404
    assert api.get("/towers", params={"line_id": line_id}).json()["count"] == 0


def test_pagination_covers_every_tower_once(api: Api) -> None:
    """Pages of towers at any size cover the line's towers exactly once, in line order."""
    line_id = small_line(api, towers=13)["line_id"]
    numbers = []
    for offset in range(0, 13, 5):
        page = api.get("/towers", params={"line_id": line_id, "offset": offset, "limit": 5}).json()
        assert page["count"] == 13
        numbers += [t["number"] for t in page["data"]]
    assert numbers == list(range(13))


def test_duplicate_names_and_numbers_conflict(api: Api) -> None:
    """A second line with the same name and a second tower with the same number are refused with 409."""
    line_id = small_line(api, towers=2)["line_id"]
    again = api.post("/lines", "dispatcher", json={"name": "test line"})
    assert again.status_code == 409 and again.headers["content-type"] == "application/problem+json"
    tower = api.post("/towers", "dispatcher", json={"line_id": line_id, "number": 1, "lat": 1, "lon": 1})
    assert tower.status_code == 409
    assert "tower number 1" in tower.json()["detail"]


def test_references_to_missing_rows_name_the_field(api: Api) -> None:
    """A hangar on a missing line and a vehicle with a missing profile are 422 naming the field."""
    hangar = api.post("/hangars", "dispatcher", json={"name": "h", "line_id": 999, "lat": 0, "lon": 0})
    assert hangar.status_code == 422
    assert hangar.json()["errors"][0]["field"] == "line_id"
    vehicle = api.post(
        "/vehicles",
        "dispatcher",
        json={"name": "v", "connection_url": "udp://127.0.0.1:1", "uav_profile_id": 999},
    )
    assert vehicle.status_code == 422 and vehicle.json()["errors"][0]["field"] == "uav_profile_id"


def test_vehicle_and_hangar_filters(api: Api) -> None:
    """Vehicles filter by profile and home hangar; hangars by line and status."""
    made = small_line(api, towers=2)
    h1, h2 = made["hangar_ids"]
    for k, home in enumerate((h1, h2, h2)):
        body = {
            "name": f"v{k}",
            "connection_url": "udp://127.0.0.1:14600",
            "uav_profile_id": made["uav_profile_id"],
        }
        assert api.post("/vehicles", "dispatcher", json=body | {"home_hangar_id": home}).status_code == 201
    assert api.get("/vehicles", params={"home_hangar_id": h2}).json()["count"] == 2
    assert api.get("/vehicles", params={"uav_profile_id": made["uav_profile_id"]}).json()["count"] == 3
    api.patch(f"/hangars/{h1}", "dispatcher", json={"status": "maintenance"})
    active = api.get("/hangars", params={"line_id": made["line_id"], "status": "active"}).json()
    assert [h["id"] for h in active["data"]] == [h2]


def test_patch_refuses_null_for_required_fields(api: Api) -> None:
    """PATCH with null for a required field is 422 naming it; null clears an optional one."""
    made = small_line(api, towers=1)
    profile = f"/uav-profiles/{made['uav_profile_id']}"
    bad = api.patch(profile, "dispatcher", json={"endurance_s": None})
    assert bad.status_code == 422 and "endurance_s" in bad.json()["detail"]
    ok = api.patch(profile, "dispatcher", json={"max_towers_per_sortie": None})
    assert ok.status_code == 200 and ok.json()["max_towers_per_sortie"] is None


def test_delete_of_a_referenced_profile_is_a_conflict(api: Api) -> None:
    """A UAV profile a vehicle flies cannot be deleted (409), and stays."""
    made = small_line(api, towers=1)
    body = {"name": "v", "connection_url": "udp://127.0.0.1:14600", "uav_profile_id": made["uav_profile_id"]}
    assert api.post("/vehicles", "dispatcher", json=body).status_code == 201
    assert api.delete(f"/uav-profiles/{made['uav_profile_id']}", "dispatcher").status_code == 409
    assert api.get(f"/uav-profiles/{made['uav_profile_id']}").status_code == 200


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(offset=st.integers(0, 12), limit=st.integers(1, 12))
def test_any_page_is_a_slice_of_the_whole(api: Api, offset: int, limit: int) -> None:
    """Every (offset, limit) page of hangars equals the same slice of the full list."""
    if api.get("/hangars").json()["count"] == 0:
        for k in range(7):
            api.post("/hangars", "dispatcher", json={"name": f"p{k}", "lat": k, "lon": k})
    whole = [h["id"] for h in api.get("/hangars", params={"limit": 1000}).json()["data"]]
    page = api.get("/hangars", params={"offset": offset, "limit": limit}).json()
    assert [h["id"] for h in page["data"]] == whole[offset : offset + limit]
    assert page["count"] == len(whole)
