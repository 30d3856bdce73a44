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


def test_compose_wires_db_api_and_workers(compose: dict[str, Any]) -> None:
    """db is postgres:15 with a health check; the api and the workers wait for it and share one database
    URL and the job engine; planning workers (two) take the planning and schedule queues, the dispatch
    worker the dispatch queue; the api is health-checked."""
    services = compose["services"]
    assert set(services) == {"db", "api", "planner", "dispatcher"}
    assert services["db"]["image"] == "postgres:15" and "healthcheck" in services["db"]
    api, planner, dispatcher = services["api"], services["planner"], services["dispatcher"]
    assert api["command"] == ["api"]
    assert planner["command"] == ["worker", "--queues", "planning,schedule"]
    assert planner["deploy"]["replicas"] == 2
    assert dispatcher["command"] == ["worker", "--queues", "dispatch"]
    for service in (api, planner, dispatcher):
        assert service["depends_on"]["db"]["condition"] == "service_healthy"
        assert service["environment"]["TOWERPATROL_DATABASE_URL"].startswith("postgresql+psycopg://")
        assert service["environment"]["TOWERPATROL_JOB_ENGINE"] == "procrastinate"
        assert service["build"]["dockerfile"] == "docker/Dockerfile"
    assert "/health" in " ".join(api["healthcheck"]["test"])


def test_compose_sets_only_known_variables(compose: dict[str, Any]) -> None:
    """Every TOWERPATROL_* variable the compose file sets is a setting of app/settings.py or one the
    entrypoint reads, so that no setting is silently ignored."""
    known = {f"TOWERPATROL_{name.upper()}" for name in Settings.model_fields} | ENTRYPOINT_VARS
    for name in ("api", "planner", "dispatcher"):
        names = set(compose["services"][name]["environment"])
        assert names <= known, names - known


def test_dockerfile_is_slim_non_root_and_health_checked() -> None:
    """The image is python:3.11-slim, installs the project's wheel with the lock file's pins (not
    editable), runs as a user other than root, checks
    /health and starts through the entrypoint script."""
    dockerfile = (DOCKER / "Dockerfile").read_text(encoding="utf-8")
    assert re.search(r"^FROM python:3\.11-slim$", dockerfile, re.M)
    users = re.findall(r"^USER (\S+)$", dockerfile, re.M)
    assert users and users[-1] not in ("root", "0")
    assert re.search(r"^RUN pip install -c constraints\.txt \.", dockerfile, re.M)  # the wheel, locked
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


def _service_env(compose: dict[str, Any], name: str, url: str) -> dict[str, str]:
    """A compose service's environment, on the test's database instead of the `db` service."""
    env = {k: str(v) for k, v in compose["services"][name]["environment"].items()}
    return env | {"TOWERPATROL_DATABASE_URL": url}


def _start(compose: dict[str, Any], name: str, url: str, log: Path, **extra: str) -> subprocess.Popen[bytes]:
    """A compose service's command, run through the image's entrypoint as a process of this machine."""
    env = os.environ | _service_env(compose, name, url) | extra
    env |= {"PYTHONPATH": str(REPO), "TOWERPATROL_CLI": f"{sys.executable} -m app.cli"}
    command = compose["services"][name]["command"]
    with log.open("ab") as out:
        return subprocess.Popen(
            ["bash", str(DOCKER / "entrypoint.sh"), *command], env=env, stdout=out, stderr=out
        )


def test_the_compose_services_run_as_processes_plan_and_fly(
    compose: dict[str, Any], pg_database: str, tmp_path: Path
) -> None:
    """The compose file's api, planner (its replicas) and dispatcher, each started as a process with the
    file's command and environment against PostgreSQL: a plan posted to the api is planned by a planner
    worker, and its dispatch is flown to done on the mock vehicle by the dispatch worker."""
    import httpx

    from mission.mock.autopilot import MockAutopilot
    from mission.plan import UavProfile
    from tests.app.conftest import Api, make_keys, small_line
    from tests.app.test_plans import post_plan

    port = _free_port()
    procs = [
        _start(
            compose,
            "api",
            pg_database,
            tmp_path / "api.log",
            TOWERPATROL_HOST="127.0.0.1",
            TOWERPATROL_PORT=str(port),
        )
    ]
    mock = MockAutopilot("udpin://127.0.0.1:0", (-17.4, -66.149, 0.0), UavProfile(15, 1800, 0.2), speedup=300)
    mock.start()
    try:
        assert _health(port, time.monotonic() + 90, "/health/ready") is not None, (
            tmp_path / "api.log"
        ).read_text()
        replicas = compose["services"]["planner"]["deploy"]["replicas"]
        for k in range(replicas):
            procs.append(_start(compose, "planner", pg_database, tmp_path / f"planner-{k}.log"))
        procs.append(_start(compose, "dispatcher", pg_database, tmp_path / "dispatcher.log"))
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as client:
            api = Api(client, make_keys(pg_database))  # type: ignore[arg-type]
            made = small_line(api, towers=3)
            plan_id = post_plan(api, made, start_hangar_id=made["hangar_ids"][0], time_limit_s=1.0).json()[
                "id"
            ]
            plan = _until(lambda: api.get(f"/plans/{plan_id}").json(), {"done", "failed"}, 180)
            assert plan["status"] == "done", plan["status_reason"]
            link = f"udpout://127.0.0.1:{mock.address[1]}"
            body = {"name": "quad 1", "connection_url": link, "uav_profile_id": made["uav_profile_id"]}
            body["home_hangar_id"] = made["hangar_ids"][0]  # where the mock stands
            vehicle_id = api.post("/vehicles", "dispatcher", json=body).json()["id"]
            accepted = api.post(
                "/dispatches", "dispatcher", json={"plan_id": plan_id, "vehicle_id": vehicle_id}
            )
            assert accepted.status_code == 202, accepted.text
            dispatch_id = accepted.json()["id"]
            dispatch = _until(
                lambda: api.get(f"/dispatches/{dispatch_id}").json(), {"done", "failed", "aborted"}, 180
            )
        assert dispatch["status"] == "done", dispatch["error"]
    finally:
        mock.stop()
        for proc in procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in procs:
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
    assert all(p.returncode in (0, -signal.SIGTERM) for p in procs), [p.returncode for p in procs]


def _until(read: Any, statuses: set[str], timeout_s: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while (got := read())["status"] not in statuses:
        assert time.monotonic() < deadline, got
        time.sleep(0.1)
    return dict(got)
