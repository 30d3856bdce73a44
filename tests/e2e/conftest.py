"""Shared by the browser tests: the service fixtures of tests/app (a migrated SQLite database, an app with a
key per role), and Debian's headless Chromium with the network off: every host but this machine fails to
resolve, so a page that needs a CDN or a tile server shows it here."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import pytest
from playwright import sync_api

from tests.app.conftest import api, db_url, empty_db_url

__all__ = ["api", "browser", "db_url", "empty_db_url", "map_counts", "outside_requests"]

CHROMIUM = Path("/usr/bin/chromium")
LOCAL = ("127.0.0.1", "localhost")
IN_PAGE = ("blob", "data")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    # the network off: no name but this machine's resolves
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1, EXCLUDE localhost",
]


def chromium() -> Path:
    """Debian's chromium; missing it fails under CI and skips (with the reason) elsewhere."""
    if not CHROMIUM.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{CHROMIUM} is missing: CI needs Debian's chromium (see .ci/run)")
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    return CHROMIUM


@pytest.fixture
def browser() -> Iterator[Any]:
    path = chromium()
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(path), args=CHROMIUM_ARGS)
        yield b
        b.close()


def outside_requests(page: Any) -> list[str]:
    """The URLs the page asks of any host but this machine, from now on (they fail: the network is off);
    `blob:` and `data:` URLs are the page's own memory."""
    seen: list[str] = []

    def asked(url: str) -> None:
        parts = urlsplit(url)
        if parts.scheme not in IN_PAGE and parts.hostname not in LOCAL:
            seen.append(url)

    page.on("request", lambda r: asked(r.url))
    return seen


def map_counts(page: Any) -> dict[str, Any]:
    """What the dashboard's map draws (LineMap.counts): towers, hangars, hangarLabels, sorties, vehicles,
    tracks and flown."""
    counts: dict[str, Any] = page.evaluate("window.tpMap.counts()")
    return counts
