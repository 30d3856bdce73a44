"""Property-based API testing with schemathesis against the OpenAPI schema: no 5xx for any generated
input, and every answer conforms to the schema (status code, content type, body), on an empty database
and on one with the demo data. Bounded in examples: more under CI (`CI=true`)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from app import db
from app.main import create_app
from app.services.demo import load_demo
from tests.app.conftest import SHARED, make_keys, service_settings
from tests.app.solvers import sortie_per_tower

CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_schema_conformance]


# schemathesis reads the schema (and starts the app) at import, so the databases, files in a temporary
# directory, are migrated (one loaded with the demo data) and given an admin key here; the module fixture
# removes them afterwards.
DB_DIR = Path(tempfile.mkdtemp(prefix="towerpatrol-schemathesis-"))
EXAMPLES = 15 if os.environ.get("CI") == "true" else 8


def _app(name: str, demo: bool) -> tuple[Any, str]:
    """An app on a new database (with the demo data if `demo`) and an admin key for it."""
    url = f"sqlite:///{DB_DIR / name}"
    db.upgrade(url)
    if demo:
        load_demo(db.make_engine(url), SHARED)
    # The stand-in solver needs no planner kernels (warm_up=None): ready at once, /health/ready is never 503;
    # no rate limit, as generated requests come faster than any client should.
    app = create_app(service_settings(url, rate_limit_per_minute=0), solve=sortie_per_tower, warm_up=None)
    return schemathesis.openapi.from_asgi("/openapi.json", app), make_keys(url)["admin"]


schema, ADMIN_KEY = _app("empty.db", demo=False)
demo_schema, DEMO_ADMIN_KEY = _app("demo.db", demo=True)


@pytest.fixture(scope="module", autouse=True)
def _remove_databases() -> Iterator[None]:
    yield
    shutil.rmtree(DB_DIR, ignore_errors=True)


@schema.parametrize()
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
def test_api_conforms_and_never_fails(case: Any) -> None:
    """Generated requests with an admin key on an empty database: never a 5xx, always a documented,
    schema-valid answer."""
    case.call_and_validate(headers={"X-API-Key": ADMIN_KEY}, checks=CHECKS)


@demo_schema.parametrize()
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
def test_api_conforms_and_never_fails_on_the_demo(case: Any) -> None:
    """The same on the demo data (two lines, hangars, risk records, a done plan, a vehicle)."""
    case.call_and_validate(headers={"X-API-Key": DEMO_ADMIN_KEY}, checks=CHECKS)
