"""`/docs` in headless Chromium with the network off: Swagger UI comes from the package, so the page lists
the API's operations without any outside request; ReDoc, CDN-only, is not offered."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from app import db
from tests.app.test_restart import Service
from tests.e2e.conftest import outside_requests


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    url = f"sqlite:///{Path(tmp_path_factory.mktemp('docs')) / 'towerpatrol.db'}"
    db.upgrade(url)
    running = Service(url)
    running.start()
    try:
        yield running
    finally:
        running.stop()


def test_docs_render_offline(browser: Any, service: Service) -> None:
    """The page draws every route group and the operations' paths, its script and style from here."""
    page = browser.new_page()
    outside = outside_requests(page)
    page.goto(service.url + "/docs")
    page.wait_for_selector(".opblock-summary-path", timeout=30_000)
    paths = page.eval_on_selector_all(".opblock-summary-path", "els => els.map(e => e.textContent)")
    assert "/lines" in paths and "/plans/{plan_id}" in paths
    assert "towerpatrol" in page.inner_text(".info .title")
    assert outside == []
    page.close()


def test_only_swagger_ui_is_served_and_redoc_is_not(service: Service) -> None:
    """The two vendored files are served; another name under /docs and ReDoc are a 404."""
    assert httpx.get(service.url + "/docs/swagger-ui.css").headers["content-type"].startswith("text/css")
    assert httpx.get(service.url + "/docs/swagger-ui-bundle.js").status_code == 200
    missing = httpx.get(service.url + "/docs/LICENSE")
    assert missing.status_code == 404 and "LICENSE" in missing.json()["detail"]
    assert httpx.get(service.url + "/redoc").status_code == 404
