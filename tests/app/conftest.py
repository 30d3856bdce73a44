"""Fixtures for the service tests: a fresh migrated database on SQLite and on PostgreSQL, an app with a
test client, one API key per role, and small named lines."""

from __future__ import annotations

import os
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from app import db
from app.main import create_app
from app.models import ROLES
from app.services import access
from app.settings import Settings
from mission.mock.autopilot import MockAutopilot
from mission.plan import UavProfile
from tests.app.solvers import sortie_per_tower

POSTGRES_ENV = "TOWERPATROL_TEST_POSTGRES_URL"
REPO = Path(__file__).resolve().parents[2]
# The shared data sits next to the main checkout (../shared); a worktree is one level further down.
SHARED = next(
    (p / "shared" for p in REPO.parents if (p / "shared" / "data").is_dir()), REPO.parent / "shared"
)
LINE_CSV = SHARED / "data" / "lines" / "santivanez_palca_230kv.csv"


def postgres_url() -> str:
    """The test server's URL; skips without one, but fails under CI, where PostgreSQL is required."""
    url = os.environ.get(POSTGRES_ENV)
    if not url:
        if os.environ.get("CI") == "true":
            pytest.fail(f"{POSTGRES_ENV} is not set: CI needs a PostgreSQL server (see .ci/run)")
        pytest.skip(f"{POSTGRES_ENV} not set (start PostgreSQL as .ci/run does)")
    return url


@contextmanager
def fresh_postgres_database(prefix: str) -> Iterator[str]:
    """A new, empty database on the test PostgreSQL server, dropped afterwards; yields its URL."""
    base = make_url(postgres_url())
    name = f"{prefix}_{uuid.uuid4().hex[:12]}"
    admin = create_engine(base, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        yield base.set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


@pytest.fixture
def empty_db_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A URL of an empty database of the kind the test is parametrised with."""
    kind = getattr(request, "param", "sqlite")
    if kind == "sqlite":
        yield f"sqlite:///{tmp_path / 'test.db'}"
        return
    with fresh_postgres_database("tp") as url:
        yield url


@pytest.fixture
def db_url(empty_db_url: str) -> str:
    """A database migrated to the newest revision."""
    db.upgrade(empty_db_url)
    return empty_db_url


BOTH = pytest.mark.parametrize("empty_db_url", ["sqlite", "postgres"], indirect=True)


def service_settings(url: str, **overrides: Any) -> Settings:
    values: dict[str, Any] = {
        "database_url": url,
        "scheduler_enabled": False,
        "progress_interval_s": 0.0,
        "replica_name": "test",
        # a vehicle that goes away (a stopped mock) fails its dispatch in seconds, not after 10 minutes
        "link_timeout_s": 3.0,
        "link_wait_s": 2.0,
    }
    return Settings(**(values | overrides))


@dataclass
class Api:
    """A test client and one key per role."""

    client: TestClient
    keys: dict[str, str]

    def headers(self, role: str) -> dict[str, str]:
        return {"X-API-Key": self.keys[role]}

    def call(
        self, method: str, path: str, role: str, headers: dict[str, str] | None = None, **kw: Any
    ) -> Any:
        return self.client.request(method, path, headers=self.headers(role) | (headers or {}), **kw)

    def get(self, path: str, role: str = "viewer", **kw: Any) -> Any:
        return self.call("GET", path, role, **kw)

    def post(self, path: str, role: str, **kw: Any) -> Any:
        return self.call("POST", path, role, **kw)

    def patch(self, path: str, role: str, **kw: Any) -> Any:
        return self.call("PATCH", path, role, **kw)

    def delete(self, path: str, role: str, **kw: Any) -> Any:
        return self.call("DELETE", path, role, **kw)


def make_keys(url: str) -> dict[str, str]:
    sessions = db.session_factory(db.make_engine(url))
    with sessions.begin() as session:
        return {role: access.create_key(session, f"{role}-key", role)[1] for role in ROLES}


@pytest.fixture
def api(db_url: str) -> Iterator[Api]:
    keys = make_keys(db_url)
    app = create_app(service_settings(db_url), solve=sortie_per_tower)
    with TestClient(app) as client:
        yield Api(client, keys)


def small_line(api: Api, towers: int = 6, name: str = "test line", east_deg: float = 0.0) -> dict[str, Any]:
    """A straight line of towers 300 m apart near Cochabamba (`east_deg` further east), a hangar at each
    end, and a UAV profile."""
    line = api.post("/lines", "dispatcher", json={"name": name, "source": "test", "attribution": "test data"})
    assert line.status_code == 201, line.text
    line_id = line.json()["id"]
    rows = "\n".join(f"{k},{-17.4 + 0.0027 * k:.6f},{-66.15 + east_deg:.6f}" for k in range(towers))
    imported = api.post(
        f"/lines/{line_id}/towers/import",
        "dispatcher",
        files={"file": ("towers.csv", f"seq,lat,lon\n{rows}\n", "text/csv")},
    )
    assert imported.status_code == 201, imported.text
    hangars = []
    for k, lat in enumerate((-17.4, -17.4 + 0.0027 * (towers - 1))):
        h = api.post(
            "/hangars",
            "dispatcher",
            json={"name": f"{name} H{k + 1}", "line_id": line_id, "lat": lat, "lon": -66.149 + east_deg}
            | {"battery_sets": 20},
        )
        assert h.status_code == 201, h.text
        hangars.append(h.json()["id"])
    profile = api.post(
        "/uav-profiles",
        "dispatcher",
        json={"name": f"{name} quad", "cruise_speed_mps": 15, "endurance_s": 1800, "reserve_fraction": 0.2},
    )
    assert profile.status_code == 201, profile.text
    return {"line_id": line_id, "hangar_ids": hangars, "uav_profile_id": profile.json()["id"]}


HOME = (-17.4, -66.149, 0.0)  # hangar 1 of the small test line


@contextmanager
def mock_vehicle(speedup: float) -> Iterator[MockAutopilot]:
    """A mock quadrotor `speedup` times faster than life, standing in hangar 1 of the small test line."""
    mock = MockAutopilot("udpin://127.0.0.1:0", HOME, UavProfile(15, 1800, 0.2), speedup=speedup, swap_s=30)
    mock.start()
    try:
        yield mock
    finally:
        mock.stop()


def fly_setup(api: Api, mock: MockAutopilot, towers: int) -> tuple[dict[str, Any], int, int]:
    """A small line of `towers` towers, a done plan of it, and `mock` registered as its vehicle."""
    from tests.app.test_plans import post_plan, wait_for  # imports this module: not at its top

    made = small_line(api, towers=towers)
    plan_id = post_plan(api, made, start_hangar_id=made["hangar_ids"][0]).json()["id"]
    assert wait_for(api, plan_id, {"done", "failed"})["status"] == "done"
    url = f"udpout://127.0.0.1:{mock.address[1]}"
    body = {"name": "quad 1", "connection_url": url, "uav_profile_id": made["uav_profile_id"]}
    body["home_hangar_id"] = made["hangar_ids"][0]  # where the mock stands
    vehicle_id = api.post("/vehicles", "dispatcher", json=body).json()["id"]
    return made, plan_id, vehicle_id


def wait_dispatch(api: Api, dispatch_id: int, until: set[str], timeout: float = 90) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        d = api.get(f"/dispatches/{dispatch_id}").json()
        if d["status"] in until:
            return dict(d)
        time.sleep(0.05)
    raise AssertionError(f"dispatch {dispatch_id} never reached {until}: {d}")


def dispatch_until(api: Api, plan_id: int, vehicle_id: int, kind: str) -> tuple[int, list[str]]:
    """Start a dispatch and wait (60 s at most) until it has an event of `kind`; its id and event kinds."""
    body = {"plan_id": plan_id, "vehicle_id": vehicle_id}
    dispatch_id = int(api.post("/dispatches", "dispatcher", json=body).json()["id"])
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        kinds = [e["kind"] for e in api.get(f"/dispatches/{dispatch_id}/events").json()["data"]]
        if kind in kinds:
            break
        time.sleep(0.02)
    return dispatch_id, kinds
