"""Request rate limits per API key and per client address: 429 problem+json with Retry-After."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tests.app.conftest import BOTH, make_keys, service_settings
from tests.app.solvers import sortie_per_tower

LIMIT = 5


@pytest.fixture
def keys(db_url: str) -> dict[str, str]:
    return make_keys(db_url)


@contextmanager
def _clients(settings: Settings) -> Iterator[tuple[TestClient, ...]]:
    """Three clients of one service, from 10.0.0.1, .2 and .3; the first runs the service's lifespan."""
    app = create_app(settings, solve=sortie_per_tower)
    with TestClient(app, client=("10.0.0.1", 1000)) as first:
        yield first, *(TestClient(app, client=(f"10.0.0.{n}", 1000)) for n in (2, 3))


@pytest.fixture
def limited(db_url: str) -> Iterator[tuple[TestClient, ...]]:
    with _clients(service_settings(db_url, rate_limit_per_minute=LIMIT)) as both:
        yield both


def _key(keys: dict[str, str], role: str) -> dict[str, str]:
    return {"X-API-Key": keys[role]}


@BOTH
def test_a_key_over_its_limit_gets_429_with_retry_after(
    limited: tuple[TestClient, ...], keys: dict[str, str]
) -> None:
    """The key's requests past the limit in a minute are 429 problem+json with Retry-After (seconds,
    within the minute), from any address; another key from another address is still served."""
    first, second, _ = limited
    for _ in range(LIMIT):
        assert first.get("/lines", headers=_key(keys, "viewer")).status_code == 200
    over = second.get("/lines", headers=_key(keys, "viewer"))
    assert over.status_code == 429
    assert over.headers["content-type"] == "application/problem+json"
    assert over.json()["status"] == 429 and over.json()["title"] == "Too many requests"
    assert 1 <= int(over.headers["Retry-After"]) <= 60
    assert second.get("/lines", headers=_key(keys, "planner")).status_code == 200


@BOTH
def test_an_address_over_its_limit_gets_429_before_any_key_is_looked_up(
    limited: tuple[TestClient, ...], keys: dict[str, str]
) -> None:
    """An address that sent the limit's worth (with or without keys) is refused even with a fresh key;
    another address is not; health answers regardless."""
    first, second, _ = limited
    for n in range(LIMIT):
        headers = _key(keys, "viewer") if n % 2 else {}
        assert first.get("/lines", headers=headers).status_code in (200, 401)
    assert first.get("/lines", headers=_key(keys, "admin")).status_code == 429
    assert first.get("/lines").status_code == 429
    assert first.get("/health").status_code == 200
    assert second.get("/lines").status_code == 401


@BOTH
def test_refused_writes_are_counted_not_audited_one_by_one(
    limited: tuple[TestClient, ...], keys: dict[str, str]
) -> None:
    """Writes past the limit add no audit entries: they are counted in one refusal row per address and
    reason (the address's limit, or the key's); the writes before them are audited."""
    first, second, third = limited
    dispatcher = _key(keys, "dispatcher")
    for n in range(LIMIT + 20):
        made = first.post("/lines", headers=dispatcher, json={"name": f"line {n}"})
        assert made.status_code == (201 if n < LIMIT else 429)
    for _ in range(3):
        assert second.post("/lines", headers=dispatcher, json={"name": "late"}).status_code == 429
    admin = _key(keys, "admin")
    entries = third.get("/audit-log", headers=admin).json()
    assert entries["count"] == LIMIT and {e["status_code"] for e in entries["data"]} == {201}
    key_id = next(
        k["id"] for k in third.get("/api-keys", headers=admin).json()["data"] if k["role"] == "dispatcher"
    )
    refusals = third.get("/audit-log/refusals", headers=admin).json()["data"]
    assert [(r["client"], r["reason"], r["count"]) for r in refusals] == [
        ("10.0.0.2", f"too many requests with key {key_id}", 3),
        ("10.0.0.1", "too many requests", 20),
    ]


@BOTH
def test_zero_means_no_limit(db_url: str, keys: dict[str, str]) -> None:
    """With the limit 0, far more requests than the others' limit are all served."""
    with _clients(service_settings(db_url, rate_limit_per_minute=0)) as (first, *_):
        assert all(first.get("/lines", headers=_key(keys, "viewer")).status_code == 200 for _ in range(50))


def test_the_default_is_on_and_generous() -> None:
    """By default each key and address may make 1,200 requests a minute (20 a second): a dashboard
    polling a plan every 300 ms needs 200."""
    assert Settings().rate_limit_per_minute == 1200
