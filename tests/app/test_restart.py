"""The real service under uvicorn, killed with SIGKILL during a planning job and started again: the plan
is marked with what happened, and nothing else in the database changed."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy import MetaData, select

from app import db
from tests.app.conftest import BOTH, REPO, make_keys

pytestmark = BOTH


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Service:
    """`towerpatrol serve` as a subprocess on a free port."""

    def __init__(self, db_url: str):
        self.port = free_port()
        self.env = {
            **os.environ,
            "PYTHONPATH": str(REPO),
            "TOWERPATROL_DATABASE_URL": db_url,
            "TOWERPATROL_REPLICA_NAME": "restart-test",
            "TOWERPATROL_SCHEDULER_ENABLED": "false",
        }
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        cmd = [sys.executable, "-m", "app.cli", "serve", "--port", str(self.port)]
        self.proc = subprocess.Popen(cmd, env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{self.url}/health", timeout=1).status_code == 200:
                    return
            except httpx.TransportError:
                time.sleep(0.1)
        raise AssertionError("the service did not come up")

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def kill(self) -> None:
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(30)


@pytest.fixture
def service(db_url: str) -> Iterator[Service]:
    svc = Service(db_url)
    yield svc
    svc.stop()


def snapshot(db_url: str) -> dict[str, list[tuple[Any, ...]]]:
    """Every row of every table but plans, in primary-key order."""
    engine = db.make_engine(db_url)
    meta = MetaData()
    meta.reflect(engine)
    with engine.connect() as conn:
        rows = {
            name: [tuple(r) for r in conn.execute(select(table).order_by(*table.primary_key.columns))]
            for name, table in meta.tables.items()
            if name != "plans"
        }
    engine.dispose()
    return rows


def descendants(pid: int) -> set[int]:
    """The processes under `pid` (children, their children, ...), from /proc."""
    parents: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parents[int(stat.parent.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _running(pid: int) -> bool:
    """Alive and not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


PLAN_INPUT = (
    "line_id",
    "uav_profile_id",
    "start_hangar_id",
    "alpha",
    "beta",
    "solver",
    "time_limit_s",
)


def test_sigkill_during_a_job_marks_the_plan_and_changes_nothing_else(service: Service, db_url: str) -> None:
    """SIGKILL while a long job runs; after restart the plan is failed as interrupted, other tables equal."""
    keys = make_keys(db_url)
    service.start()
    client = httpx.Client(base_url=service.url, timeout=30)
    dispatcher = {"X-API-Key": keys["dispatcher"]}
    line_id = client.post("/lines", headers=dispatcher, json={"name": "restart line"}).json()["id"]
    rows = "\n".join(f"{k},{-17.4 + 0.0027 * k:.6f},-66.15" for k in range(30))
    client.post(
        f"/lines/{line_id}/towers/import",
        headers=dispatcher,
        files={"file": ("t.csv", f"seq,lat,lon\n{rows}\n", "text/csv")},
    ).raise_for_status()
    for k, lat in enumerate((-17.4, -17.33)):
        hangar = {"name": f"R{k}", "line_id": line_id, "lat": lat, "lon": -66.149, "battery_sets": 30}
        client.post("/hangars", headers=dispatcher, json=hangar).raise_for_status()
    profile = {"name": "restart quad", "cruise_speed_mps": 15, "endurance_s": 1800, "reserve_fraction": 0.2}
    profile_id = client.post("/uav-profiles", headers=dispatcher, json=profile).json()["id"]
    body = {"line_id": line_id, "uav_profile_id": profile_id, "time_limit_s": 600}
    plan_id = client.post("/plans", headers={"X-API-Key": keys["planner"]}, json=body).json()["id"]
    viewer = {"X-API-Key": keys["viewer"]}
    deadline = time.monotonic() + 120
    plan = client.get(f"/plans/{plan_id}", headers=viewer).json()
    while not (plan["status"] == "running" and plan["progress"] > 0) and time.monotonic() < deadline:
        time.sleep(0.1)
        plan = client.get(f"/plans/{plan_id}", headers=viewer).json()
    assert plan["status"] == "running", plan
    before = snapshot(db_url)
    instance = client.get(f"/plans/{plan_id}/instance", headers=viewer).json()
    assert service.proc is not None
    planning = descendants(service.proc.pid)
    assert planning, "the plan runs in a process of the service's"
    service.kill()
    deadline = time.monotonic() + 15  # the planning processes end with the service, not 600 s later
    while any(Path(f"/proc/{pid}").exists() for pid in planning) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in planning if _running(pid)], "a planning process outlived its service"

    service.start()
    after_restart = client.get(f"/plans/{plan_id}", headers=viewer).json()
    assert after_restart["status"] == "failed"
    assert after_restart["status_reason"].startswith(
        "interrupted: the service stopped while this job was running"
    )
    assert after_restart["finished_at"] is not None and after_restart["result"] is None
    assert {k: after_restart[k] for k in PLAN_INPUT} == {k: plan[k] for k in PLAN_INPUT}
    assert client.get(f"/plans/{plan_id}/instance", headers=viewer).json() == instance
    assert snapshot(db_url) == before
    client.close()
