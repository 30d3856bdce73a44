"""A refused request reads for a person: no "body.cron: Value error", no malformed JSON named "body.13",
no "Extra inputs are not permitted"; `errors` still names each field by its place for a program."""

from __future__ import annotations

from tests.app.conftest import Api, small_line


def test_a_bad_cron_says_what_a_cron_is_without_pydantic_words(api: Api) -> None:
    """A six-field cron is 422 whose detail starts with the field's own name and says the five fields."""
    made = small_line(api, towers=2)
    body = {"line_id": made["line_id"], "uav_profile_id": made["uav_profile_id"], "cron": "0 2 * * * *"}
    refused = api.post("/schedules", "planner", json=body)
    assert refused.status_code == 422, refused.text
    problem = refused.json()
    assert problem["detail"] == (
        "cron: '0 2 * * * *' is not a five-field cron expression (minute hour day month weekday)"
    )
    assert problem["errors"] == [{"field": "body.cron", "message": problem["detail"].removeprefix("cron: ")}]


def test_broken_json_is_said_as_json_not_as_a_field_named_by_a_number(api: Api) -> None:
    """A body that breaks at character 13 is "the body is not valid JSON: … at character 13", field body."""
    broken = api.post(
        "/lines", "dispatcher", content=b'{"name": "a",,}', headers={"content-type": "application/json"}
    )
    assert broken.status_code == 422, broken.text
    problem = broken.json()
    assert (
        problem["detail"].startswith("the body is not valid JSON: ")
        and "at character 13" in problem["detail"]
    )
    assert "body.13" not in broken.text
    assert problem["errors"] == [{"field": "body", "message": problem["detail"]}]


def test_unknown_and_missing_fields_and_query_parameters_are_named_plainly(api: Api) -> None:
    """An unknown field, a missing one and a bad query parameter are each named as a person says them."""
    refused = api.post("/hangars", "dispatcher", json={"name": "h", "lat": 0, "colour": "red"})
    assert refused.status_code == 422, refused.text
    detail = refused.json()["detail"]
    assert "lon: required, and missing" in detail and "colour: unknown field" in detail, detail
    assert "Extra inputs" not in refused.text and "Field required" not in refused.text
    assert {e["field"] for e in refused.json()["errors"]} == {"body.lon", "body.colour"}
    limit = api.get("/plans", params={"limit": 0})
    assert limit.status_code == 422 and limit.json()["detail"].startswith("query parameter limit: "), (
        limit.text
    )
