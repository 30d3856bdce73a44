"""API load: requests per second and p50/p99 latency with 20 concurrent clients for reading a 500-tower
line's GeoJSON and for listing plans, on SQLite and on PostgreSQL.

Usage: python bench/api_load.py [--postgres-url URL] [--seconds S] [--clients N]
Each database is fresh: migrated, then seeded through the service functions with the real
Santivañez–Palca line (499 towers, © OpenStreetMap contributors), a hangar beside every 8th tower,
one plan made by the real planner and copied to 100 plans. The service runs as `towerpatrol serve`
(one uvicorn process) and the clients (httpx, asyncio) run on the same machine."""

from __future__ import annotations

import argparse
import asyncio
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

import httpx
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from app import db  # noqa: E402
from app.jobs.planning import planner_solve, run_plan  # noqa: E402
from app.models import Hangar, Line, Plan, UavProfile  # noqa: E402
from app.schemas.plan import PlanCreate  # noqa: E402
from app.services import access, tower_import  # noqa: E402
from app.services import lines as line_service  # noqa: E402
from app.services import plans as plan_service  # noqa: E402

SHARED = next(
    (p / "shared" for p in REPO.parents if (p / "shared" / "data").is_dir()), REPO.parent / "shared"
)
LINE_CSV = SHARED / "data" / "lines" / "santivanez_palca_230kv.csv"
PLANS = 100


class _NoQueue:
    """Plans are run synchronously by the seeding code, so the queue only records."""

    def submit(self, plan_id: int) -> None: ...
    def site(self, siting_id: int) -> None: ...
    def cancel(self, plan_id: int) -> None: ...
    def recover_on_start(self) -> list[int]:
        return []

    def shutdown(self) -> None: ...


def seed(url: str) -> tuple[str, int, int]:
    """Migrate and fill the database; returns a viewer key, the line id and the number of plans."""
    db.upgrade(url)
    sessions = db.session_factory(db.make_engine(url))
    with sessions() as session:
        line = Line(
            name="Santivañez–Palca 230 kV", voltage_kv=230, attribution="© OpenStreetMap contributors"
        )
        session.add(line)
        session.commit()
        towers = tower_import.parse_towers(LINE_CSV.read_bytes(), "csv", line.id, 0)
        line_service.add_towers(session, line.id, towers)
        for k, t in enumerate(towers[::8]):
            session.add(Hangar(name=f"H{k}", line_id=line.id, lat=t.lat + 0.0013, lon=t.lon, battery_sets=50))
        profile = UavProfile(name="paper UAV", cruise_speed_mps=20, endurance_s=2280, reserve_fraction=0.2)
        session.add(profile)
        session.commit()
        request = PlanCreate(
            line_id=line.id, uav_profile_id=profile.id, time_limit_s=3.0, alpha=1.0, beta=0.0
        )
        plan = plan_service.create_plan(session, request, _NoQueue(), "bench")
        session.commit()
        run_plan(sessions, plan.id, threading.Event(), planner_solve)
        session.expire_all()
        done = session.get(Plan, plan.id)
        assert done is not None and done.status == "done", done and done.status_reason
        columns = {c.name: getattr(done, c.name) for c in Plan.__table__.columns if c.name != "id"}
        session.add_all([Plan(**columns) for _ in range(PLANS - 1)])
        session.commit()
        _, key = access.create_key(session, "bench", "viewer")
        session.commit()
        line_id = line.id
    return key, line_id, PLANS


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_service(url: str) -> tuple[subprocess.Popen[bytes], str]:
    port = free_port()
    env = {
        **os.environ,
        "PYTHONPATH": str(REPO),
        "TOWERPATROL_DATABASE_URL": url,
        "TOWERPATROL_SCHEDULER_ENABLED": "false",
        # the per-key rate limit (1200 a minute) would answer most of the load 429
        "TOWERPATROL_RATE_LIMIT_PER_MINUTE": "0",
    }
    cmd = [sys.executable, "-m", "app.cli", "serve", "--port", str(port)]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    for _ in range(600):  # ready: the planner kernels loaded, so that their warm-up is not measured
        try:
            if httpx.get(f"{base}/health/ready", timeout=1).status_code == 200:
                return proc, base
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    proc.kill()
    raise SystemExit("the service did not start")


async def load(
    base: str, path: str, key: str, clients: int, seconds: float
) -> tuple[float, float, float, int]:
    """Requests per second, p50 and p99 latency (ms) and the count, `clients` callers for `seconds`."""
    latencies: list[float] = []
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(
        base_url=base, headers={"X-API-Key": key}, limits=limits, timeout=60
    ) as client:
        for _ in range(5):
            (await client.get(path)).raise_for_status()
        stop = time.perf_counter() + seconds

        async def caller() -> None:
            while time.perf_counter() < stop:
                t0 = time.perf_counter()
                response = await client.get(path)
                response.raise_for_status()
                latencies.append(time.perf_counter() - t0)

        started = time.perf_counter()
        await asyncio.gather(*(caller() for _ in range(clients)))
        elapsed = time.perf_counter() - started
    q = statistics.quantiles(latencies, n=100, method="inclusive")
    return len(latencies) / elapsed, q[49] * 1000, q[98] * 1000, len(latencies)


def fresh_postgres(url: str) -> tuple[str, str]:
    base = make_url(url)
    name = f"bench_{uuid.uuid4().hex[:8]}"
    with create_engine(base, isolation_level="AUTOCOMMIT").connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    return base.set(database=name).render_as_string(hide_password=False), name


def drop_postgres(url: str, name: str) -> None:
    with create_engine(make_url(url), isolation_level="AUTOCOMMIT").connect() as conn:
        conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--postgres-url", default=os.environ.get("TOWERPATROL_TEST_POSTGRES_URL"))
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--clients", type=int, default=20)
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="towerpatrol-bench-"))
    targets = [("SQLite", f"sqlite:///{tmp / 'bench.db'}", None)]
    if args.postgres_url:
        url, name = fresh_postgres(args.postgres_url)
        targets.append(("PostgreSQL", url, name))
    print("| database | request | clients | requests | req/s | p50 ms | p99 ms |")
    print("|---|---|---|---|---|---|---|")
    for label, url, pg_name in targets:
        key, line_id, _ = seed(url)
        proc, base = start_service(url)
        try:
            for what, path in (
                ("GET line GeoJSON (499 towers)", f"/lines/{line_id}/geojson"),
                ("GET plans (limit 20)", "/plans?limit=20"),
            ):
                rps, p50, p99, n = asyncio.run(load(base, path, key, args.clients, args.seconds))
                print(f"| {label} | {what} | {args.clients} | {n} | {rps:.1f} | {p50:.1f} | {p99:.1f} |")
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(30)
            if pg_name is not None:
                drop_postgres(args.postgres_url, pg_name)


if __name__ == "__main__":
    main()
