"""The container files, tested without Docker: the compose file parses and wires PostgreSQL, the API and
the worker through environment variables only; the Dockerfile is slim, non-root and health-checked; the
image's entrypoint script, run with bash against a real PostgreSQL, migrates and serves, and its worker
starts on the migrated schema."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from app.settings import Settings
from tests.app.conftest import fresh_postgres_database

REPO = Path(__file__).resolve().parents[2]
DOCKER = REPO / "docker"
ENTRYPOINT_VARS = {"TOWERPATROL_HOST", "TOWERPATROL_PORT", "TOWERPATROL_CLI", "TOWERPATROL_DB_WAIT_TRIES"}


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load((DOCKER / "compose.yaml").read_text(encoding="utf-8"))
    return doc


def test_compose_wires_db_api_and_worker(compose: dict[str, Any]) -> None:
    """db is postgres:15 with a health check; api and worker wait for it, share one database URL, and only
    the worker runs the scheduler; the api is health-checked."""
    services = compose["services"]
    assert set(services) == {"db", "api", "worker"}
    assert services["db"]["image"] == "postgres:15" and "healthcheck" in services["db"]
    api, worker = services["api"], services["worker"]
    assert api["command"] == ["api"] and worker["command"] == ["worker"]
    for service in (api, worker):
        assert service["depends_on"]["db"]["condition"] == "service_healthy"
        assert service["environment"]["TOWERPATROL_DATABASE_URL"].startswith("postgresql+psycopg://")
        assert service["build"]["dockerfile"] == "docker/Dockerfile"
    assert api["environment"]["TOWERPATROL_SCHEDULER_ENABLED"] == "false"
    assert "TOWERPATROL_SCHEDULER_ENABLED" not in worker["environment"]
    assert "/health" in " ".join(api["healthcheck"]["test"])


def test_compose_sets_only_known_variables(compose: dict[str, Any]) -> None:
    """Every TOWERPATROL_* variable the compose file sets is a setting of app/settings.py or one the
    entrypoint reads, so that no setting is silently ignored."""
    known = {f"TOWERPATROL_{name.upper()}" for name in Settings.model_fields} | ENTRYPOINT_VARS
    for name in ("api", "worker"):
        names = set(compose["services"][name]["environment"])
        assert names <= known, names - known


def test_dockerfile_is_slim_non_root_and_health_checked() -> None:
    """The image is python:3.11-slim, installs the project, runs as a user other than root, checks
    /health and starts through the entrypoint script."""
    dockerfile = (DOCKER / "Dockerfile").read_text(encoding="utf-8")
    assert re.search(r"^FROM python:3\.11-slim$", dockerfile, re.M)
    users = re.findall(r"^USER (\S+)$", dockerfile, re.M)
    assert users and users[-1] not in ("root", "0")
    assert re.search(r"^RUN pip install (-e )?\.", dockerfile, re.M)
    assert re.search(r"^HEALTHCHECK .*\n?.*/health", dockerfile, re.M)
    assert "entrypoint" in re.search(r"^ENTRYPOINT (.+)$", dockerfile, re.M).group(1)  # type: ignore[union-attr]


def test_dockerfile_bakes_the_planner_kernels_for_its_user(compose: dict[str, Any]) -> None:
    """The image compiles the planner kernels at build time (`towerpatrol warmup`) as its non-root user,
    into NUMBA_CACHE_DIR, which is made that user's (the source tree is root's, so numba could not cache
    beside it); the image's and the compose file's health checks wait for readiness, /health/ready."""
    dockerfile = (DOCKER / "Dockerfile").read_text(encoding="utf-8")
    lines = dockerfile.splitlines()
    user = re.findall(r"^USER (\S+)$", dockerfile, re.M)[-1]
    assert re.search(r"^ENV NUMBA_CACHE_DIR=/\S+$", dockerfile, re.M)
    chown = re.compile(rf'^RUN .*chown {user}\S* "\$NUMBA_CACHE_DIR"')
    owned = next(i for i, line in enumerate(lines) if chown.match(line))
    warmed = lines.index("RUN towerpatrol warmup")
    assert owned < lines.index(f"USER {user}") < warmed
    assert "/health/ready" in re.search(r"^HEALTHCHECK .*\n.*", dockerfile, re.M).group(0)  # type: ignore[union-attr]
    assert "/health/ready" in " ".join(compose["services"]["api"]["healthcheck"]["test"])


@pytest.fixture
def pg_database() -> Iterator[str]:
    """A fresh, empty PostgreSQL database on the test server (required under CI=true)."""
    with fresh_postgres_database("tp_docker") as url:
        yield url


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _entrypoint(command: str, url: str, port: int, capture: bool = False) -> subprocess.Popen[str]:
    env = os.environ | {
        "PYTHONPATH": str(REPO),
        "TOWERPATROL_DATABASE_URL": url,
        "TOWERPATROL_CLI": f"{sys.executable} -m app.cli",
        "TOWERPATROL_HOST": "127.0.0.1",
        "TOWERPATROL_PORT": str(port),
        "TOWERPATROL_DB_WAIT_TRIES": "30",
        "TOWERPATROL_SCHEDULER_TICK_S": "1",
    }
    return subprocess.Popen(
        ["bash", str(DOCKER / "entrypoint.sh"), command],
        env=env,
        stderr=subprocess.PIPE if capture else None,
        text=True,
    )


def _health(port: int, deadline: float, path: str = "/health") -> dict[str, Any] | None:
    """The body of the first 200 from `path` before `deadline` (a 503 is retried), or None."""
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=2) as response:
                body: dict[str, Any] = yaml.safe_load(response.read())
                return body
        except OSError:
            time.sleep(0.2)
    return None


def test_entrypoint_migrates_serves_and_runs_the_worker(pg_database: str) -> None:
    """On an empty PostgreSQL database `entrypoint.sh api` applies the migrations, serves /health at the
    newest revision and becomes ready (/health/ready, the planner kernels loaded); `entrypoint.sh worker`
    then starts; both stop on SIGTERM."""
    port = _free_port()
    api = _entrypoint("api", pg_database, port)
    worker = None
    try:
        health = _health(port, time.monotonic() + 60)
        assert health is not None and health["status"] == "ok"
        assert health["schema_revision"] is not None
        ready = _health(port, time.monotonic() + 120, "/health/ready")
        assert ready is not None and ready["kernels_ready"] is True
        worker = _entrypoint("worker", pg_database, _free_port(), capture=True)
        deadline = time.monotonic() + 30
        assert worker.stderr is not None
        started = ""
        while time.monotonic() < deadline and worker.poll() is None and "schedules checked" not in started:
            started += worker.stderr.readline()
        assert "worker" in started and "schedules checked" in started, started
    finally:
        for proc in (api, worker):
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
    assert api.wait(30) in (0, -signal.SIGTERM)  # uvicorn re-raises the signal after a clean shutdown
    assert worker is not None and worker.wait(30) == 0
