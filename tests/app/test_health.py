"""Liveness and readiness: `/health` answers at once while the planner kernels load in the background,
`/health/ready` is 503 problem+json until they are loaded (or for good when loading failed), then 200;
a plan queued while they load is planned."""

from __future__ import annotations

import time

from fastapi.testclient import TestClient

from app.main import create_app
from planner.warmup import ensure_compiled
from tests.app.conftest import Api, make_keys, service_settings, small_line
from tests.app.solvers import GatedWarmUp, no_compiler, sortie_per_tower
from tests.app.test_plans import post_plan, wait_for


def _wait_ready(client: TestClient, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while client.get("/health/ready").status_code != 200:
        assert time.monotonic() < deadline, "never ready"
        time.sleep(0.05)


def test_ready_is_503_until_the_kernels_are_loaded(db_url: str) -> None:
    """The service starts (and /health is 200) while the warm-up still runs; /health/ready is then 503
    with a problem saying so, and 200 with the health fields once it has ended."""
    warm_up = GatedWarmUp()
    with TestClient(create_app(service_settings(db_url), solve=sortie_per_tower, warm_up=warm_up)) as client:
        live = client.get("/health")
        assert live.status_code == 200 and live.json()["kernels_ready"] is False
        assert live.json()["status"] == "ok" and live.json()["schema_revision"]
        not_ready = client.get("/health/ready")
        assert not_ready.status_code == 503
        assert not_ready.headers["content-type"] == "application/problem+json"
        assert not_ready.json()["detail"] == "planner kernels are still loading"
        warm_up.gate.set()
        _wait_ready(client)
        ready = client.get("/health/ready").json()
        assert ready == client.get("/health").json() and ready["kernels_ready"] is True


def test_a_failed_warm_up_stays_not_ready_and_says_why(db_url: str) -> None:
    """A warm-up that raises leaves /health/ready at 503 naming the error; /health stays 200."""
    settings = service_settings(db_url)
    with TestClient(create_app(settings, solve=sortie_per_tower, warm_up=no_compiler)) as client:
        deadline = time.monotonic() + 10
        while "failed" not in (detail := client.get("/health/ready").json()["detail"]):
            assert time.monotonic() < deadline, detail
            time.sleep(0.02)
        assert detail == "planner kernels failed to load: RuntimeError: no compiler"
        assert client.get("/health").status_code == 200


def test_a_plan_queued_while_the_kernels_load_is_planned(db_url: str) -> None:
    """With the real planner, a plan posted while the warm-up has not ended (held back here until the
    plan is queued, then the real one) ends done and feasible, and the service becomes ready."""
    warm_up = GatedWarmUp(ensure_compiled)
    with TestClient(create_app(service_settings(db_url), warm_up=warm_up)) as client:
        api = Api(client, make_keys(db_url))
        made = small_line(api, towers=6)
        assert client.get("/health/ready").status_code == 503
        accepted = post_plan(api, made, time_limit_s=2.0, max_iterations=50)
        assert accepted.status_code == 202, accepted.text
        warm_up.gate.set()
        plan = wait_for(api, accepted.json()["id"], {"done", "failed"}, timeout=120)
        assert plan["status"] == "done" and plan["result"]["feasible"], plan["status_reason"]
        _wait_ready(client)
