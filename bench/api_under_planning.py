"""API latency while plans run, and planning throughput, with planning in planning processes.

    .venv/bin/python bench/api_under_planning.py [--workers 2] [--requests 300] [--iterations N]
        [--plans 8] [--quick] [--latency-only] [--niceness N]

A fresh SQLite database (migrated, the demo loaded: the 499-tower Santivañez–Palca line) and the real
service (`towerpatrol serve`, one uvicorn process, `TOWERPATROL_JOB_WORKERS` planning processes):

1. Latency: with 0, 1 and 2 plans of the 499-tower line running (time-limited, cancelled after), the
   p50 and p99 of `--requests` sequential GET /health and GET /towers?line_id=…&limit=100 (one
   keep-alive httpx client), on a service with `--workers` planning processes.
2. Throughput: on a new service with 1, 2 and 4 planning processes, `--plans` plans of the line with a
   fixed iteration budget (`--iterations`) posted at once: plans a minute from the first POST to the last
   plan done, and the mean seconds a plan ran (started to finished).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx

from app import db
from app.services import access
from app.services.demo import REAL_LINE, UAV_NAME, load_demo, shared_dir
from bench.api_load import free_port

REPO = Path(__file__).resolve().parents[1]
READY_TIMEOUT_S = 180.0
LEVELS = (0, 1, 2)
THROUGHPUT_WORKERS = (1, 2, 4)
Plans = list[dict[str, Any]]
ENDED = ("done", "failed", "cancelled")
LATENCY_HEADER = [
    "plans running", "still running after", "workers", "requests",
    "health p50 ms", "health p99 ms", "towers p50 ms", "towers p99 ms",
]  # fmt: skip
THROUGHPUT_HEADER = ["workers", "plans", "max_iterations", "wall s", "plans/min", "mean s a plan ran"]


def prepare(tmp: Path) -> tuple[str, str]:
    """A migrated SQLite database with the demo loaded; returns its URL and a dispatcher key."""
    url = f"sqlite:///{tmp / 'bench.db'}"
    db.upgrade(url)
    engine = db.make_engine(url)
    try:
        load_demo(engine, shared_dir())
        with db.session_factory(engine).begin() as session:
            _, key = access.create_key(session, "bench", "dispatcher")
    finally:
        engine.dispose()
    return url, key


@contextmanager
def service(url: str, workers: int, log: Path, niceness: int | None = None) -> Iterator[str]:
    """`towerpatrol serve` with `workers` planning processes, until ready (kernels loaded); its base URL."""
    port = free_port()
    env = os.environ | {
        "TOWERPATROL_DATABASE_URL": url,
        "TOWERPATROL_JOB_WORKERS": str(workers),
        "TOWERPATROL_SCHEDULER_ENABLED": "false",
        "TOWERPATROL_RATE_LIMIT_PER_MINUTE": "0",
    }
    if niceness is not None:
        env["TOWERPATROL_PLANNING_NICENESS"] = str(niceness)
    cmd = [sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(port)]
    with log.open("ab") as out:
        proc = subprocess.Popen(cmd, env=env, cwd=REPO, stdout=out, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + READY_TIMEOUT_S
        while True:
            if proc.poll() is not None:
                raise SystemExit(f"the service exited with status {proc.returncode}; see {log}")
            if time.monotonic() > deadline:
                raise SystemExit(f"the service was not ready within {READY_TIMEOUT_S:g} s; see {log}")
            try:
                if httpx.get(f"{base}/health/ready", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            time.sleep(0.2)
        yield base
    finally:
        proc.terminate()
        try:
            proc.wait(60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def data(client: httpx.Client, path: str, **params: int) -> list[dict[str, Any]]:
    """The `data` of a list endpoint's answer."""
    rows: list[dict[str, Any]] = client.get(path, params=params).raise_for_status().json()["data"]
    return rows


def plan_body(client: httpx.Client) -> dict[str, Any]:
    """The PlanCreate fields naming the 499-tower line, the demo UAV profile and, as the start, the hangar
    nearest the line's first tower (the service's default; from some other demo hangars the planner finds
    no feasible plan)."""
    line_id = next(x["id"] for x in data(client, "/lines", limit=1000) if x["name"] == REAL_LINE)
    profile_id = next(x["id"] for x in data(client, "/uav-profiles", limit=1000) if x["name"] == UAV_NAME)
    first = data(client, "/towers", line_id=line_id, limit=1)[0]
    hangars = data(client, "/hangars", line_id=line_id, limit=1000)
    start = min(hangars, key=lambda h: (h["lat"] - first["lat"]) ** 2 + (h["lon"] - first["lon"]) ** 2)
    return {"line_id": line_id, "uav_profile_id": profile_id, "start_hangar_id": start["id"]}


def post_plans(client: httpx.Client, body: dict[str, Any], n: int) -> list[int]:
    """Post `n` plans (seeds 0..n-1); their ids."""
    return [client.post("/plans", json=body | {"seed": s}).raise_for_status().json()["id"] for s in range(n)]


def wait_for(client: httpx.Client, ids: list[int], statuses: tuple[str, ...], timeout_s: float) -> Plans:
    """Poll the plans until each has one of `statuses`; the plans as last read."""
    deadline = time.monotonic() + timeout_s
    while True:
        plans = [client.get(f"/plans/{i}").raise_for_status().json() for i in ids]
        if all(p["status"] in statuses for p in plans):
            return plans
        ended = [p for p in plans if p["status"] in ENDED and p["status"] not in statuses]
        if ended or time.monotonic() > deadline:
            raise SystemExit(f"plans not {'/'.join(statuses)}: {[(p['id'], p['status']) for p in plans]}")
        time.sleep(0.2)


def latencies_ms(client: httpx.Client, path: str, n: int) -> tuple[float, float]:
    """p50 and p99 in ms of `n` sequential GETs of `path` (after 5 not counted)."""
    for _ in range(5):
        client.get(path).raise_for_status()
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        client.get(path).raise_for_status()
        times.append((time.perf_counter() - t0) * 1000)
    q = statistics.quantiles(times, n=100, method="inclusive")
    return q[49], q[98]


def latency_rows(base: str, key: str, workers: int, requests: int) -> list[list[object]]:
    """One row per load level: plans running, then p50/p99 of /health and of /towers."""
    rows: list[list[object]] = []
    with httpx.Client(base_url=base, headers={"X-API-Key": key}, timeout=60) as client:
        body = plan_body(client) | {"time_limit_s": 600.0}
        towers = f"/towers?line_id={body['line_id']}&limit=100"
        for k in LEVELS:
            ids = post_plans(client, body, k)
            wait_for(client, ids, ("running",), 120)
            health = latencies_ms(client, "/health", requests)
            listing = latencies_ms(client, towers, requests)
            still = sum(p["status"] == "running" for p in wait_for(client, ids, ("running", *ENDED), 10))
            for i in ids:
                client.post(f"/plans/{i}/cancel").raise_for_status()
            wait_for(client, ids, ENDED, 60)
            rows.append([k, still, workers, requests, *(f"{v:.1f}" for v in health + listing)])
    return rows


def throughput_row(base: str, key: str, workers: int, plans: int, iterations: int) -> list[object]:
    """`plans` plans of `iterations` iterations posted at once: workers, wall s, plans/min, mean s a plan."""
    with httpx.Client(base_url=base, headers={"X-API-Key": key}, timeout=60) as client:
        body = plan_body(client) | {"time_limit_s": 3600.0, "max_iterations": iterations}
        began = time.perf_counter()
        ids = post_plans(client, body, plans)
        done = wait_for(client, ids, ("done",), 3600)
        wall = time.perf_counter() - began
    ran = [
        (datetime.fromisoformat(p["finished_at"]) - datetime.fromisoformat(p["started_at"])).total_seconds()
        for p in done
    ]
    rate = plans / wall * 60
    return [workers, plans, iterations, f"{wall:.1f}", f"{rate:.2f}", f"{statistics.mean(ran):.1f}"]


def table(header: list[str], rows: list[list[object]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2, help="planning processes for the latency runs")
    parser.add_argument("--requests", type=int, default=300, help="requests per endpoint and load level")
    parser.add_argument("--plans", type=int, default=8, help="plans per throughput run")
    parser.add_argument("--iterations", type=int, default=200, help="max_iterations of a throughput plan")
    parser.add_argument("--quick", action="store_true", help="50 requests, 4 plans, 1/4 the iterations")
    parser.add_argument("--latency-only", action="store_true", help="skip the throughput runs")
    parser.add_argument("--niceness", type=int, help="TOWERPATROL_PLANNING_NICENESS (default: the service's)")
    args = parser.parse_args()
    if args.quick:
        args.requests, args.plans, args.iterations = 50, 4, max(1, args.iterations // 4)
    tmp = Path(tempfile.mkdtemp(prefix="towerpatrol-bench-"))
    log = tmp / "serve.log"
    url, key = prepare(tmp)
    with service(url, args.workers, log, args.niceness) as base:
        latency = latency_rows(base, key, args.workers, args.requests)
    print(table(LATENCY_HEADER, latency))
    print()
    if args.latency_only:
        return
    throughput: list[list[object]] = []
    for workers in THROUGHPUT_WORKERS:
        with service(url, workers, log, args.niceness) as base:
            throughput.append(throughput_row(base, key, workers, args.plans, args.iterations))
    print(table(THROUGHPUT_HEADER, throughput))
    print(f"\n(database and service log in {tmp})")


if __name__ == "__main__":
    main()
