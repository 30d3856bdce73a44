"""Access control: hashed API keys, the role ladder, and the audit log of mutating requests."""

from __future__ import annotations

import re

from sqlalchemy import func, select
from typer.testing import CliRunner

from app import db
from app.cli import cli
from app.models import ApiKey, AuditEntry
from app.models.access import AuditRefusal
from app.services.access import hash_key
from tests.app.conftest import BOTH, Api, small_line
from tests.app.test_risk_and_siting import decision_table, finished, trained

pytestmark = BOTH
MUTATING = {"post", "put", "patch", "delete"}


def _mutating_routes(api: Api) -> list[tuple[str, str]]:
    schema = api.client.get("/openapi.json").json()
    return [
        (method, re.sub(r"\{[^}]+\}", "1", path))
        for path, item in schema["paths"].items()
        for method in item
        if method in MUTATING
    ]


def test_viewer_is_refused_on_every_mutating_endpoint(api: Api) -> None:
    """Every mutating endpoint of the OpenAPI schema answers 403 to a viewer key and 401 to no key."""
    routes = _mutating_routes(api)
    assert len(routes) >= 20
    for method, path in routes:
        as_viewer = api.client.request(method, path, headers=api.headers("viewer"))
        assert as_viewer.status_code == 403, (method, path, as_viewer.text)
        assert as_viewer.headers["content-type"] == "application/problem+json"
        anonymous = api.client.request(method, path)
        assert anonymous.status_code == 401, (method, path)


def test_role_ladder(api: Api) -> None:
    """Planner may not change lines (dispatcher) nor keys (admin); dispatcher and admin may."""
    assert api.post("/lines", "planner", json={"name": "x"}).status_code == 403
    assert api.post("/lines", "dispatcher", json={"name": "x"}).status_code == 201
    assert api.post("/api-keys", "dispatcher", json={"name": "k", "role": "viewer"}).status_code == 403
    assert api.get("/audit-log", "dispatcher").status_code == 403
    assert api.post("/api-keys", "admin", json={"name": "k", "role": "viewer"}).status_code == 201


def test_reads_need_a_valid_key(api: Api) -> None:
    """Reading without a key or with a wrong one is 401; health needs none."""
    assert api.client.get("/lines").status_code == 401
    assert api.client.get("/lines", headers={"X-API-Key": "tp_wrong"}).status_code == 401
    assert api.client.get("/health").json()["status"] == "ok"


def test_keys_are_stored_hashed_and_can_be_revoked(api: Api, db_url: str) -> None:
    """A created key's secret is not in the database, only its SHA-256; after revoking it is refused."""
    made = api.post("/api-keys", "admin", json={"name": "ops", "role": "planner"}).json()
    secret = made["key"]
    sessions = db.session_factory(db.make_engine(db_url))
    with sessions() as session:
        row = session.scalar(select(ApiKey).where(ApiKey.id == made["id"]))
        assert row is not None and row.key_hash == hash_key(secret) and secret not in row.key_hash
    assert api.client.get("/lines", headers={"X-API-Key": secret}).status_code == 200
    assert api.post(f"/api-keys/{made['id']}/revoke", "admin").status_code == 200
    assert api.client.get("/lines", headers={"X-API-Key": secret}).status_code == 401
    assert "key" not in api.get("/api-keys", "admin").json()["data"][0]


def test_audit_log_records_who_did_what(api: Api) -> None:
    """Each mutating request made with a key is logged with the key's name, method, path and status;
    reads are not; one without a key is counted in the refusals instead."""
    api.post("/lines", "dispatcher", json={"name": "audited"})
    api.post("/lines", "viewer", json={"name": "refused"})
    api.client.post("/lines", json={"name": "anonymous"})
    api.get("/lines")
    entries = api.get("/audit-log", "admin").json()["data"]
    seen = [(e["actor"], e["method"], e["path"], e["status_code"]) for e in entries]
    assert seen == [("viewer-key", "POST", "/lines", 403), ("dispatcher-key", "POST", "/lines", 201)]
    refusals = api.get("/audit-log/refusals", "admin").json()
    assert refusals["count"] == 1
    assert {k: refusals["data"][0][k] for k in ("client", "reason", "status_code", "count", "last_path")} == {
        "client": "testclient",
        "reason": "no API key",
        "status_code": 401,
        "count": 1,
        "last_path": "/lines",
    }


def test_refusals_add_a_bounded_number_of_rows(api: Api, db_url: str) -> None:
    """1,000 unauthenticated POSTs (no key, a wrong key, an unknown path) add one row per reason, each
    with its count and first and last time; a dispatcher's write after them is audited as before."""
    paths = ["/lines", "/lines", "/no-such-thing"]
    for n in range(1000):
        headers = {"X-API-Key": "tp_wrong"} if n % 3 == 1 else {}
        api.client.post(paths[n % 3], json={"name": "x"}, headers=headers)
    assert api.post("/lines", "dispatcher", json={"name": "audited"}).status_code == 201
    sessions = db.session_factory(db.make_engine(db_url))
    with sessions() as session:
        assert session.scalar(select(func.count()).select_from(AuditRefusal)) == 3
        entries = session.scalars(select(AuditEntry)).all()
    assert [(e.actor, e.path, e.status_code) for e in entries] == [("dispatcher-key", "/lines", 201)]
    rows = api.get("/audit-log/refusals", "admin").json()["data"]
    counts = {(r["reason"], r["status_code"]): r["count"] for r in rows}
    assert counts == {
        ("no API key", 401): 334,
        ("unknown or revoked API key", 401): 333,
        ("status 404 before any key was checked", 404): 333,
    }
    assert all(r["first_time"] < r["last_time"] and r["client"] == "testclient" for r in rows)


def test_hangar_changes_and_uploads_need_a_dispatcher(api: Api) -> None:
    """As the README's role table says: a planner compares hangar layouts but may not apply one, nor
    import, add or delete risk records (403); a dispatcher may; a planner still trains on them."""
    made = small_line(api, towers=6)
    line_id = made["line_id"]
    siting = {"uav_profile_id": made["uav_profile_id"], "k": [1], "fewest": False, "time_limit_s": 0.5}
    assert finished(api, api.post(f"/lines/{line_id}/siting", "planner", json=siting))["status"] == "done"
    applied = siting | {"apply": True}
    refused = api.post(f"/lines/{line_id}/siting", "planner", json=applied)
    assert refused.status_code == 403 and "dispatcher role" in refused.json()["detail"]
    assert len(api.get("/hangars", params={"line_id": line_id}).json()["data"]) == 2
    run = finished(api, api.post(f"/lines/{line_id}/siting", "dispatcher", json=applied))
    assert run["status"] == "done" and len(run["created_hangar_ids"]) == 1, run

    files = {"file": ("table.csv", decision_table(6), "text/csv")}
    assert api.post(f"/lines/{line_id}/risk-records/import", "planner", files=files).status_code == 403
    assert api.post(f"/lines/{line_id}/risk-records/import", "dispatcher", files=files).status_code == 201
    tower_id = api.get("/towers", params={"line_id": line_id}).json()["data"][0]["id"]
    record = {"tower_id": tower_id, "observed_on": "2025-01-02", "hazard_level": "III", "state": "normal"}
    assert api.post("/risk-records", "planner", json=record).status_code == 403
    created = api.post("/risk-records", "dispatcher", json=record)
    assert created.status_code == 201
    assert api.delete(f"/risk-records/{created.json()['id']}", "planner").status_code == 403
    assert api.delete(f"/risk-records/{created.json()['id']}", "dispatcher").status_code == 204
    assert trained(api, {"line_id": line_id, "folds": 4})["status"] == "done"


def test_cli_creates_lists_and_revokes_keys(db_url: str, api: Api) -> None:
    """`towerpatrol apikey create --role planner` prints a secret the API takes as a planner's; `list`
    shows it without the secret; `revoke` ends it; an unknown role is refused."""
    env = {"TOWERPATROL_DATABASE_URL": db_url}
    made = CliRunner().invoke(cli, ["apikey", "create", "--role", "planner", "--name", "cli test"], env=env)
    assert made.exit_code == 0, made.output
    secret = made.stdout.strip()
    headers = {"X-API-Key": secret}
    assert api.client.get("/lines", headers=headers).status_code == 200
    assert api.client.post("/lines", headers=headers, json={"name": "n"}).status_code == 403
    listed = CliRunner().invoke(cli, ["apikey", "list"], env=env).stdout
    assert "cli test" in listed and secret not in listed
    key_id = next(line.split()[0] for line in listed.splitlines() if line.endswith("cli test"))
    assert CliRunner().invoke(cli, ["apikey", "revoke", key_id], env=env).exit_code == 0
    assert api.client.get("/lines", headers=headers).status_code == 401
    bad = CliRunner().invoke(cli, ["apikey", "create", "--role", "root"], env=env)
    assert bad.exit_code == 2 and "--role must be one of" in bad.stderr
