"""A database that goes away: requests are 503 problem+json with `Retry-After`, `/health` stays 200 and
says the database is down, `/health/ready` is 503; once the database is back, requests succeed again and
the plans an outage cut short end done, without restarting the service.

The outages are real: the SQLite file's directory is moved away (new connections cannot open it), or the
PostgreSQL test database stops accepting connections and its backends are terminated."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Protocol

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient
from sqlalchemy import Engine, create_engine, text
from sqlalchemy.engine import make_url
from sqlalchemy.exc import SQLAlchemyError

from app import db
from app.main import create_app
from app.models import Plan
from tests.app.conftest import (
    Api,
    fresh_postgres_database,
    make_keys,
    postgres_url,
    service_settings,
    small_line,
)
from tests.app.solvers import Blocking, sortie_per_tower
from tests.app.test_plans import post_plan, wait_for

SWEEP_S = 0.2


class Outage(Protocol):
    """Takes a migrated database away from a running service and brings it back."""

    url: str

    def down(self, app: FastAPI) -> None: ...

    def up(self) -> None: ...


class SqliteOutage:
    """The directory of the database file is moved away, so no connection can open the file; the
    engine's idle connections are closed (an open one would still read the moved file)."""

    def __init__(self, tmp_path: Path):
        self.home, self.away = tmp_path / "db", tmp_path / "db-away"
        self.url = f"sqlite:///{self.home / 'test.db'}"

    def down(self, app: FastAPI) -> None:
        self.home.rename(self.away)
        app.state.engine.dispose()

    def up(self) -> None:
        if self.away.exists():
            self.away.rename(self.home)


class PostgresOutage:
    """The test database refuses new connections and its backends are terminated (the shared server
    itself keeps running)."""

    def __init__(self, url: str):
        self.url = url
        self.name = make_url(url).database
        self.admin = create_engine(make_url(postgres_url()), isolation_level="AUTOCOMMIT")

    def down(self, app: FastAPI) -> None:
        with self.admin.connect() as conn:
            conn.execute(text(f'ALTER DATABASE "{self.name}" WITH ALLOW_CONNECTIONS false'))
            conn.execute(
                text("SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = :name"),
                {"name": self.name},
            )

    def up(self) -> None:
        with self.admin.connect() as conn:
            conn.execute(text(f'ALTER DATABASE "{self.name}" WITH ALLOW_CONNECTIONS true'))


@pytest.fixture(params=["sqlite", "postgres"])
def outage(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Outage]:
    """A migrated database of each kind that the test can take away; it is back after the test."""
    if request.param == "sqlite":
        sqlite = SqliteOutage(tmp_path)
        sqlite.home.mkdir()
        db.upgrade(sqlite.url)
        yield sqlite
        sqlite.up()
        return
    with fresh_postgres_database("tp_outage") as url:
        db.upgrade(url)
        postgres = PostgresOutage(url)
        try:
            yield postgres
        finally:
            postgres.up()
            postgres.admin.dispose()


def _service(outage: Outage, solve: Any = sortie_per_tower, **settings: Any) -> TestClient:
    app = create_app(service_settings(outage.url, job_sweep_s=SWEEP_S, **settings), solve=solve, warm_up=None)
    return TestClient(app)


def _assert_unavailable(response: Any) -> None:
    assert response.status_code == 503, response.text
    assert response.headers["content-type"] == "application/problem+json"
    assert 1 <= int(response.headers["retry-after"]) <= 30
    assert response.json()["detail"] == "the database is unavailable"


def test_an_outage_is_503_with_retry_after_and_health_stays_live(outage: Outage) -> None:
    """While the database is away a read and a write are 503 with Retry-After, /health is 200 with
    database "down" and /health/ready 503; once it is back the same requests succeed."""
    keys = make_keys(outage.url)
    with _service(outage) as client:
        api = Api(client, keys)
        assert api.get("/lines").status_code == 200
        outage.down(client.app)  # type: ignore[arg-type]
        _assert_unavailable(api.get("/lines"))
        _assert_unavailable(api.post("/lines", "dispatcher", json={"name": "during the outage"}))
        live = client.get("/health")
        assert live.status_code == 200, live.text
        assert live.json() == {
            "status": "ok",
            "schema_revision": None,
            "kernels_ready": True,
            "database": "down",
        }
        _assert_unavailable(client.get("/health/ready"))
        outage.up()
        assert api.get("/lines").status_code == 200
        assert api.post("/lines", "dispatcher", json={"name": "after the outage"}).status_code == 201
        assert client.get("/health").json()["database"] == "up"
        assert client.get("/health/ready").status_code == 200


def test_plans_cut_short_by_an_outage_end_done_once_it_is_back(
    outage: Outage, caplog: pytest.LogCaptureFixture
) -> None:
    """One worker: plan A is running and plan B queued behind it when the database goes away. A's job
    ends then without storing its result, and B's job cannot start; once the database is back the sweep
    stores A's result and runs B, both done, with the service never restarted."""
    caplog.set_level(logging.WARNING)
    keys = make_keys(outage.url)
    solver = Blocking()
    with _service(outage, solve=solver) as client:
        api = Api(client, keys)
        made = small_line(api, towers=3)
        first = post_plan(api, made).json()["id"]
        assert solver.started.wait(10)
        second = post_plan(api, made).json()["id"]
        outage.down(client.app)  # type: ignore[arg-type]
        solver.release.set()
        _wait_for_log(caplog, f"plan {first}: the database is unavailable to store")
        _wait_for_log(caplog, f"plan {second} left queued")
        _assert_unavailable(api.get(f"/plans/{first}"))
        outage.up()
        done = wait_for(api, first, {"done", "failed"}, timeout=20)
        assert done["status"] == "done" and done["progress"] == 1.0, done["status_reason"]
        assert len(api.get(f"/plans/{first}/sorties").json()) == 3
        later = wait_for(api, second, {"done", "failed"}, timeout=20)
        assert later["status"] == "done", later["status_reason"]
        assert "database was unavailable" in later["status_reason"]


def _wait_for_log(caplog: pytest.LogCaptureFixture, text: str, timeout_s: float = 20.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not any(text in r.getMessage() for r in caplog.records):
        assert time.monotonic() < deadline, f"never logged: {text}"
        time.sleep(0.02)


def test_the_sweep_settles_plans_whose_job_was_lost(outage: Outage) -> None:
    """A running plan of this replica without a job is failed, saying so, and a queued one without a
    job is run to done, by the sweep of the running service."""
    keys = make_keys(outage.url)
    with _service(outage) as client:
        api = Api(client, keys)
        made = small_line(api, towers=3)
        template = wait_for(api, post_plan(api, made).json()["id"], {"done"})
        sessions = client.app.state.sessions  # type: ignore[attr-defined]
        with sessions() as session:
            source = session.get(Plan, template["id"])
            columns = ("line_id", "uav_profile_id", "start_hangar_id", "alpha", "beta", "risk_term")
            columns += ("solver", "time_limit_s", "seed", "instance")
            base = {c: getattr(source, c) for c in columns}
            lost = [Plan(**base, status=s, replica="test") for s in ("running", "queued")]
            session.add_all(lost)
            session.commit()
        failed = wait_for(api, lost[0].id, {"failed", "done"})
        assert failed["status"] == "failed"
        assert failed["status_reason"].startswith("interrupted: this job ended without storing its outcome")
        assert wait_for(api, lost[1].id, {"failed", "done"})["status"] == "done"


def _engine_error(engine: Engine, sql: str) -> SQLAlchemyError:
    try:
        with engine.connect() as conn:
            conn.execute(text(sql))
    except SQLAlchemyError as exc:
        return exc
    finally:
        engine.dispose()
    raise AssertionError(f"{sql} did not fail")


def test_unavailability_is_told_from_a_statement_at_fault(tmp_path: Path) -> None:
    """An SQLite file that cannot be opened and a PostgreSQL port nobody listens on are unavailable; an
    unknown table is the statement's fault."""
    (tmp_path / "a-file").write_text("")
    cannot_open = create_engine(f"sqlite:///{tmp_path / 'a-file' / 'x.db'}")
    assert db.database_unavailable(_engine_error(cannot_open, "SELECT 1"))
    no_table = create_engine(f"sqlite:///{tmp_path / 'x.db'}")
    assert not db.database_unavailable(_engine_error(no_table, "SELECT * FROM nothing_here"))
    closed_port = db.make_engine("postgresql+psycopg://postgres@127.0.0.1:1/towerpatrol")
    assert db.database_unavailable(_engine_error(closed_port, "SELECT 1"))
