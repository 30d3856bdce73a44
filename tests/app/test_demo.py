"""`towerpatrol demo load` and `towerpatrol run` (what `make run` calls): the demo datasets, loaded once
however often they are loaded, and the whole demo brought up and stopped as a subprocess."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy import func, select

from app import db
from app.models import Hangar, Line, Plan, RiskAssessment, RiskRecord, Tower, Vehicle
from app.services.demo import OSM, PAPER20_LINE, REAL_LINE, DemoDataMissing, load_demo, shared_dir
from tests.app.conftest import REPO, SHARED


def _counts(url: str) -> dict[str, Any]:
    with db.session_factory(db.make_engine(url))() as s:
        return {
            "towers": {
                name: n
                for name, n in s.execute(
                    select(Line.name, func.count(Tower.id)).join(Tower).group_by(Line.name)
                )
            },
            "hangars": s.scalar(select(func.count(Hangar.id))),
            "records": s.scalar(select(func.count(RiskRecord.id))),
            "assessments": s.scalar(select(func.count(RiskAssessment.id))),
            "plans": s.scalar(select(func.count(Plan.id)).where(Plan.status == "done")),
            "vehicles": s.scalar(select(func.count(Vehicle.id))),
            "attribution": s.scalar(select(Line.attribution).where(Line.name == REAL_LINE)),
        }


def test_demo_load_twice_loads_once(tmp_path: Path) -> None:
    """Every dataset is created by the first load and skipped by the second; nothing is doubled."""
    url = f"sqlite:///{tmp_path / 'demo.db'}"
    db.upgrade(url)
    engine = db.make_engine(url)
    first = load_demo(engine, SHARED)
    assert first.skipped == [] and len(first.created) == 5
    counts = _counts(url)
    assert counts["towers"] == {PAPER20_LINE: 20, REAL_LINE: 499}
    assert counts["hangars"] == 3 + 10 and counts["vehicles"] == 1 and counts["plans"] == 1
    assert counts["records"] == 499 and counts["assessments"] == 20 + 499
    assert counts["attribution"] == OSM
    second = load_demo(engine, SHARED)
    assert second.created == [] and second.skipped == first.created
    assert _counts(url) == counts


def test_missing_shared_data_is_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A shared directory without the line files names what it expected and the variable to set."""
    monkeypatch.setenv("TOWERPATROL_SHARED_DIR", str(tmp_path))
    with pytest.raises(DemoDataMissing, match="TOWERPATROL_SHARED_DIR"):
        shared_dir()


def test_run_brings_up_the_demo_and_ctrl_c_stops_it(tmp_path: Path) -> None:
    """`towerpatrol run` prints the dashboard URL and a dispatcher key; the dashboard answers, the key
    lists both demo lines; SIGINT ends it and its two children."""
    env = os.environ | {
        "PYTHONPATH": str(REPO),
        "TOWERPATROL_DATABASE_URL": f"sqlite:///{tmp_path / 'run.db'}",
        "TOWERPATROL_PORT": "0",
        "TOWERPATROL_SHARED_DIR": str(SHARED),
    }
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "run"], stdout=subprocess.PIPE, text=True, env=env, cwd=tmp_path
    )
    try:
        printed: dict[str, str] = {}
        assert proc.stdout is not None
        for line in proc.stdout:
            key, _, value = line.strip().partition(": ")
            printed[key] = value
            if "dispatcher key" in printed:
                break
        url, secret = printed["dashboard"], printed["dispatcher key"]
        page = httpx.get(url, timeout=10)
        assert page.status_code == 200 and "towerpatrol" in page.text.lower()
        listed = httpx.get(f"{url}lines", headers={"X-API-Key": secret}, timeout=10).json()["data"]
        assert sorted((x["name"], x["tower_count"]) for x in listed) == sorted(
            [(PAPER20_LINE, 20), (REAL_LINE, 499)]
        )
        children = [
            int(p) for p in subprocess.check_output(["pgrep", "-P", str(proc.pid)], text=True).split()
        ]
        assert len(children) == 2
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) == 0
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(p) for p in children):
            time.sleep(0.1)
        assert not any(_alive(p) for p in children)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(60)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True
