"""Property-based API testing with schemathesis against the OpenAPI schema: no 5xx for any generated
input, and every answer conforms to the schema (status code, content type, body). Bounded in examples."""

from __future__ import annotations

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
from tests.app.conftest import make_keys, service_settings
from tests.app.solvers import sortie_per_tower

CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_schema_conformance]


# schemathesis reads the schema (and starts the app) at import, so the database, a file in a temporary
# directory, is migrated and given an admin key here; the module fixture removes it afterwards.
DB_DIR = Path(tempfile.mkdtemp(prefix="towerpatrol-schemathesis-"))
DB_URL = f"sqlite:///{DB_DIR / 'api.db'}"
db.upgrade(DB_URL)
ADMIN_KEY = make_keys(DB_URL)["admin"]
# The stand-in solver needs no planner kernels (warm_up=None): ready at once, /health/ready is never 503.
APP = create_app(service_settings(DB_URL), solve=sortie_per_tower, warm_up=None)
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@pytest.fixture(scope="module")
def admin_key() -> Iterator[str]:
    yield ADMIN_KEY
    shutil.rmtree(DB_DIR, ignore_errors=True)


@schema.parametrize()
@settings(max_examples=8, deadline=None, suppress_health_check=list(HealthCheck))
def test_api_conforms_and_never_fails(case: Any, admin_key: str) -> None:
    """Generated requests with an admin key: never a 5xx, always a documented, schema-valid answer."""
    case.call_and_validate(headers={"X-API-Key": admin_key}, checks=CHECKS)
