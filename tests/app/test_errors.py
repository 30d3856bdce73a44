"""Errors: problem+json everywhere, 422 naming the field at fault, body size limits."""

from __future__ import annotations

from fastapi.testclient import TestClient

from app.main import create_app
from tests.app.conftest import BOTH, Api, make_keys, service_settings
from tests.app.solvers import sortie_per_tower

pytestmark = BOTH


def test_invalid_body_names_the_field(api: Api) -> None:
    """A tower with a latitude of 91 is 422 and the error names body.lat."""
    line_id = api.post("/lines", "dispatcher", json={"name": "l"}).json()["id"]
    bad = api.post("/towers", "dispatcher", json={"line_id": line_id, "number": 0, "lat": 91, "lon": 0})
    assert bad.status_code == 422
    assert bad.headers["content-type"] == "application/problem+json"
    problem = bad.json()
    assert problem["status"] == 422 and problem["title"] == "Invalid input"
    assert [e["field"] for e in problem["errors"]] == ["body.lat"]


def test_unknown_fields_nan_and_broken_json_are_422(api: Api) -> None:
    """Unknown fields, NaN and unparsable JSON are each refused with 422, never a 500."""
    unknown = api.post("/lines", "dispatcher", json={"name": "l", "colour": "red"})
    assert unknown.status_code == 422 and unknown.json()["errors"][0]["field"] == "body.colour"
    nan = api.post(
        "/hangars",
        "dispatcher",
        content=b'{"name": "h", "lat": NaN, "lon": 0}',
        headers={"content-type": "application/json"},
    )
    assert nan.status_code == 422
    broken = api.post("/lines", "dispatcher", content=b"{", headers={"content-type": "application/json"})
    assert broken.status_code == 422


def test_text_a_database_cannot_store_is_422(api: Api) -> None:
    """A NUL character or a lone surrogate in a name is 422, not a database error."""
    nul = api.post("/lines", "dispatcher", json={"name": "a\x00b"})
    assert nul.status_code == 422 and nul.json()["errors"][0]["field"] == "body.name"
    surrogate = api.post(
        "/lines", "dispatcher", content=b'{"name": "\\ud800"}', headers={"content-type": "application/json"}
    )
    assert surrogate.status_code == 422


def test_out_of_range_ids_and_unknown_routes(api: Api) -> None:
    """A path id beyond the integer range is 422; an unknown path is a problem+json 404."""
    assert api.get(f"/lines/{2**63}").status_code == 422
    missing = api.get("/no-such-thing")
    assert missing.status_code == 404 and missing.headers["content-type"] == "application/problem+json"
    assert api.client.put("/lines").status_code == 405


def test_body_over_the_limit_is_413(db_url: str) -> None:
    """A body over max_body_bytes is refused with 413, by declared length and when streamed."""
    keys = make_keys(db_url)
    app = create_app(service_settings(db_url, max_body_bytes=2048), solve=sortie_per_tower)
    headers = {"X-API-Key": keys["dispatcher"], "content-type": "application/json"}
    with TestClient(app) as client:
        big = client.post("/lines", headers=headers, content=b'{"name": "' + b"x" * 4000 + b'"}')
        assert big.status_code == 413 and big.headers["content-type"] == "application/problem+json"

        def chunks():  # type: ignore[no-untyped-def]
            yield b'{"name": "'
            for _ in range(10):
                yield b"y" * 500
            yield b'"}'

        streamed = client.post("/lines", headers=headers, content=chunks())
        assert streamed.status_code == 413
        assert client.post("/lines", headers=headers, content=b'{"name": "fits"}').status_code == 201
