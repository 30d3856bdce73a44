"""Server-sent event streams hold no database connection: 100 streams of a flying dispatch open at once
against the real service (uvicorn, real HTTP) share one poller, which holds one connection only while it
reads, and a normal request is answered meanwhile."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Iterator

import httpx
import pytest
import uvicorn
from fastapi import FastAPI
from sqlalchemy import insert

from app.main import create_app
from app.models import Dispatch
from tests.app.conftest import BOTH, make_keys, service_settings, small_line
from tests.app.solvers import sortie_per_tower
from tests.app.test_restart import free_port

pytestmark = BOTH
STREAMS = 100


@pytest.fixture
def served(db_url: str) -> Iterator[tuple[FastAPI, str, dict[str, str]]]:
    """The app under uvicorn in a thread of this process (so its pool can be looked at), its URL and keys."""
    keys = make_keys(db_url)
    app = create_app(service_settings(db_url), solve=sortie_per_tower)
    port = free_port()
    # streams still open at the end are closed after 1 s, not waited for (uvicorn waits forever unless told)
    config = uvicorn.Config(
        app, host="127.0.0.1", port=port, log_level="warning", timeout_graceful_shutdown=1
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive(), "uvicorn did not start"
        time.sleep(0.05)
    try:
        yield app, f"http://127.0.0.1:{port}", keys
    finally:
        server.should_exit = True
        thread.join(30)


class Calls:
    """`app`'s API over HTTP with a key per role."""

    def __init__(self, url: str, keys: dict[str, str]):
        self.client = httpx.Client(base_url=url, timeout=30)
        self.keys = keys

    def get(self, path: str, role: str = "viewer", **kw: object) -> httpx.Response:
        return self.client.get(path, headers={"X-API-Key": self.keys[role]}, **kw)  # type: ignore[arg-type]

    def post(self, path: str, role: str, **kw: object) -> httpx.Response:
        return self.client.post(path, headers={"X-API-Key": self.keys[role]}, **kw)  # type: ignore[arg-type]


def test_a_hundred_open_streams_hold_no_connection(served: tuple[FastAPI, str, dict[str, str]]) -> None:
    app, url, keys = served
    api = Calls(url, keys)
    made = small_line(api, towers=2)  # type: ignore[arg-type]
    body = {"line_id": made["line_id"], "uav_profile_id": made["uav_profile_id"], "time_limit_s": 2}
    plan_id = api.post("/plans", "planner", json=body).json()["id"]
    deadline = time.monotonic() + 60
    while api.get(f"/plans/{plan_id}").json()["status"] != "done":
        assert time.monotonic() < deadline
        time.sleep(0.1)
    url_9 = "udpout://127.0.0.1:9"
    vehicle = {"name": "quad", "connection_url": url_9, "uav_profile_id": made["uav_profile_id"]}
    vehicle["home_hangar_id"] = made["hangar_ids"][0]
    vehicle_id = api.post("/vehicles", "dispatcher", json=vehicle).json()["id"]
    with app.state.sessions() as session:  # a dispatch that stays running: nobody flies it
        dispatch_id = session.execute(
            insert(Dispatch)
            .values(plan_id=plan_id, vehicle_id=vehicle_id, status="running", replica="elsewhere")
            .returning(Dispatch.id)
        ).scalar_one()
        session.commit()
    pool = app.state.engine.pool
    assert pool.size() + pool._max_overflow < STREAMS  # more streams than the pool has connections

    async def watch() -> tuple[list[int], float, int]:
        opened = 0
        everyone = asyncio.Event()
        limits = httpx.Limits(max_connections=STREAMS + 10)
        async with httpx.AsyncClient(base_url=url, timeout=60, limits=limits) as client:

            async def stream() -> None:
                nonlocal opened
                headers = {"X-API-Key": keys["viewer"]}
                async with client.stream("GET", f"/dispatches/{dispatch_id}/stream", headers=headers) as r:
                    assert r.status_code == 200
                    async for line in r.aiter_lines():
                        if line == "event: dispatch":
                            opened += 1
                            if opened == STREAMS:
                                everyone.set()
                            await asyncio.sleep(3600)  # keep it open: the server polls on

            tasks = [asyncio.create_task(stream()) for _ in range(STREAMS)]
            await asyncio.wait_for(everyone.wait(), 60)
            checked_out = []
            for _ in range(20):
                checked_out.append(pool.checkedout())
                await asyncio.sleep(0.05)
            t0 = time.perf_counter()
            lines = await client.get("/lines", headers={"X-API-Key": keys["viewer"]})
            answered_s = time.perf_counter() - t0
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
            return checked_out, answered_s, lines.status_code

    checked_out, answered_s, status = asyncio.run(watch())
    assert status == 200
    # one poller reads for all the streams of the dispatch: one connection at most, and only while it reads
    assert max(checked_out) <= 1, checked_out
    print(f"{STREAMS} streams open: GET /lines answered in {answered_s * 1000:.0f} ms; in use {checked_out}")
