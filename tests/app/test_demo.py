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
import numpy as np
import pytest
from sqlalchemy import func, select

from app import db
from app.models import Hangar, Line, Plan, RiskAssessment, RiskRecord, Tower, Vehicle
from app.services.demo import (
    OSM,
    PAPER20_LINE,
    REAL_LINE,
    DemoDataMissing,
    load_demo,
    point_vehicle,
    shared_dir,
    vehicle_name,
)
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
    assert first.skipped == [] and len(first.created) == 7
    counts = _counts(url)
    assert counts["towers"] == {PAPER20_LINE: 20, REAL_LINE: 499}
    assert counts["hangars"] == 3 + 10 and counts["vehicles"] == 3 and counts["plans"] == 1
    assert counts["records"] == 499 and counts["assessments"] == 20 + 499
    assert counts["attribution"] == OSM
    second = load_demo(engine, SHARED)
    assert second.created == [] and second.skipped == first.created
    assert _counts(url) == counts


def test_the_demo_vehicles_stand_in_their_own_hangars(tmp_path: Path) -> None:
    """sim-1 stands in paper20's hangar I; sim-2 and sim-3 in two different hangars of the real line, on
    its ground, near a third and two thirds of it, each pointed at its own URL."""
    url = f"sqlite:///{tmp_path / 'demo.db'}"
    db.upgrade(url)
    engine = db.make_engine(url)
    urls = [f"udpout://127.0.0.1:{p}" for p in (15601, 15602, 15603)]
    assert vehicle_name(3) in load_demo(engine, SHARED, urls).created
    with db.session_factory(engine)() as s:
        sims = [point_vehicle(s, u, vehicle_name(k)) for k, u in enumerate(urls, start=1)]
        homes = {v.name: s.get(Hangar, v.home_hangar_id) for v in s.scalars(select(Vehicle))}
        real_line = s.scalars(select(Line.id).where(Line.name == REAL_LINE)).one()
        towers = s.scalars(select(Tower).where(Tower.line_id == real_line).order_by(Tower.number)).all()
    assert [sim.url for sim in sims] == urls
    assert homes["sim-1"].name == "I" and sims[0].hangar == "hangar I"
    on_line = [homes["sim-2"], homes["sim-3"]]
    assert {h.line_id for h in on_line} == {real_line} and on_line[0].id != on_line[1].id
    for sim, hangar in zip(sims[1:], on_line, strict=True):
        assert sim.home == (hangar.lat, hangar.lon, hangar.elevation_m) and hangar.elevation_m > 2000
    # the tower each hangar is nearest: sim-2's in the line's first half, sim-3's in its second
    lat, lon = np.array([t.lat for t in towers]), np.array([t.lon for t in towers])
    nearest = [int(np.argmin((lat - h.lat) ** 2 + (lon - h.lon) ** 2)) for h in on_line]
    assert nearest[0] < len(towers) / 2 < nearest[1]


def test_a_restarted_demo_vehicle_stands_docked_at_home_again(tmp_path: Path) -> None:
    """A vehicle that landed elsewhere (or was lost) last run stands docked in its home hangar once
    `point_vehicle` points it at its newly started mock, which starts there."""
    url = f"sqlite:///{tmp_path / 'demo.db'}"
    db.upgrade(url)
    engine = db.make_engine(url)
    load_demo(engine, SHARED)
    with db.session_factory(engine)() as s:
        sim = s.scalars(select(Vehicle).where(Vehicle.name == vehicle_name(2))).one()
        elsewhere = s.scalars(select(Hangar).where(Hangar.id != sim.home_hangar_id)).first()
        assert elsewhere is not None
        sim.hangar_id, sim.state = elsewhere.id, "docked"
        lost = s.scalars(select(Vehicle).where(Vehicle.name == vehicle_name(3))).one()
        lost.hangar_id, lost.state = None, "unavailable"
        s.commit()
        for k in (2, 3):
            point_vehicle(s, f"udpout://127.0.0.1:{15600 + k}", vehicle_name(k))
        s.commit()
        for v in s.scalars(select(Vehicle).where(Vehicle.name.in_([vehicle_name(2), vehicle_name(3)]))):
            assert (v.state, v.hangar_id) == ("docked", v.home_hangar_id), v.name


def test_missing_shared_data_is_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A shared directory without the line files names what it expected and the variable to set."""
    monkeypatch.setenv("TOWERPATROL_SHARED_DIR", str(tmp_path))
    with pytest.raises(DemoDataMissing, match="TOWERPATROL_SHARED_DIR"):
        shared_dir()


def test_run_brings_up_the_demo_and_ctrl_c_stops_it(tmp_path: Path) -> None:
    """`towerpatrol run` prints the dashboard URL, a dispatcher key and the three vehicles of its one mock
    process; the dashboard answers, the key lists both demo lines and the three vehicles, each pointed at
    its mock; SIGINT ends it and its children (the mock and the service)."""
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
            if "vehicle sim-3" in printed:
                break
        url, secret = printed["dashboard"], printed["dispatcher key"]
        page = httpx.get(url, timeout=10)
        assert page.status_code == 200 and "towerpatrol" in page.text.lower()
        listed = httpx.get(f"{url}lines", headers={"X-API-Key": secret}, timeout=10).json()["data"]
        assert sorted((x["name"], x["tower_count"]) for x in listed) == sorted(
            [(PAPER20_LINE, 20), (REAL_LINE, 499)]
        )
        fleet = httpx.get(f"{url}vehicles", headers={"X-API-Key": secret}, timeout=10).json()["data"]
        for v in fleet:
            port = v["connection_url"].rsplit(":", 1)[1]
            assert f"udp 127.0.0.1:{port}," in printed[f"vehicle {v['name']}"]
        assert sorted(v["name"] for v in fleet) == ["sim-1", "sim-2", "sim-3"]
        children = [
            int(p) for p in subprocess.check_output(["pgrep", "-P", str(proc.pid)], text=True).split()
        ]
        commands = [Path(f"/proc/{p}/cmdline").read_bytes().split(b"\0") for p in children]
        # besides the two, the demo load's planning left multiprocessing's forkserver (it ends with us)
        assert sum(b"mock-autopilot" in c or b"serve" in c for c in commands) == 2, commands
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


def test_the_demo_line_planned_with_defaults_dispatches_without_a_mission_check_failure(
    tmp_path: Path,
) -> None:
    """The Santivañez–Palca demo line (499 towers, 2,500-4,500 m AMSL) planned through the API with the
    defaults: every sortie of the plan passes the pre-upload checks (the dispatch uploads sortie 1, which
    it does only after checking all), at altitudes over the towers' real ground; then it is aborted."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.models import UavProfile
    from mission.mock.autopilot import MockAutopilot
    from mission.plan import UavProfile as MockUav
    from tests.app.conftest import Api, make_keys, service_settings

    url = f"sqlite:///{tmp_path / 'demo.db'}"
    db.upgrade(url)
    load_demo(db.make_engine(url), SHARED)
    with db.session_factory(db.make_engine(url))() as s:
        line_id = s.scalar(select(Line.id).where(Line.name == REAL_LINE))
        profile = s.scalars(select(UavProfile)).one()
        uav = MockUav(profile.cruise_speed_mps, profile.endurance_s, profile.reserve_fraction)
    keys = make_keys(url)
    with TestClient(create_app(service_settings(url))) as client:
        api = Api(client, keys)
        body = {"line_id": line_id, "uav_profile_id": profile.id, "time_limit_s": 5}
        plan_id = api.post("/plans", "planner", json=body).json()["id"]
        deadline = time.monotonic() + 120
        while (plan := api.get(f"/plans/{plan_id}").json())["status"] in ("queued", "running"):
            assert time.monotonic() < deadline, plan
            time.sleep(0.2)
        assert plan["status"] == "done" and plan["result"]["feasible"], plan["status_reason"]
        start = next(h for h in api.get("/hangars", params={"limit": 1000}).json()["data"]
                     if h["id"] == plan["start_hangar_id"])  # fmt: skip
        assert start["elevation_m"] > 2000  # the hangars stand on the line's real ground
        rates = {"MPC_Z_V_AUTO_UP": profile.climb_rate_mps, "MPC_Z_VEL_MAX_UP": profile.climb_rate_mps,
                 "MPC_Z_V_AUTO_DN": profile.descent_rate_mps, "MPC_Z_VEL_MAX_DN": profile.descent_rate_mps,
                 "MPC_XY_VEL_MAX": profile.cruise_speed_mps}  # fmt: skip
        home = (start["lat"], start["lon"], start["elevation_m"])
        mock = MockAutopilot("udpin://127.0.0.1:0", home, uav, speedup=50, params=rates)
        mock.start()
        try:
            vehicle = {"name": "quad", "connection_url": f"udpout://127.0.0.1:{mock.address[1]}",
                       "uav_profile_id": profile.id, "home_hangar_id": start["id"]}  # fmt: skip
            vehicle_id = api.post("/vehicles", "dispatcher", json=vehicle).json()["id"]
            dispatch = {"plan_id": plan_id, "vehicle_id": vehicle_id}
            dispatch_id = api.post("/dispatches", "dispatcher", json=dispatch).json()["id"]
            deadline = time.monotonic() + 60
            while True:
                d = api.get(f"/dispatches/{dispatch_id}").json()
                kinds = [e["kind"] for e in api.get(f"/dispatches/{dispatch_id}/events").json()["data"]]
                if "uploaded" in kinds or d["status"] not in ("pending", "running"):
                    break
                assert time.monotonic() < deadline, (d, kinds)
                time.sleep(0.1)
            assert d["status"] == "running" and "uploaded" in kinds, d["error"]
            assert "longer than the battery as the vehicle flies it" not in kinds  # the same model
            api.post(f"/dispatches/{dispatch_id}/abort", "dispatcher")
            while api.get(f"/dispatches/{dispatch_id}").json()["status"] == "running":
                time.sleep(0.1)
            takeoff = mock.log.missions[0][0]
            assert takeoff.z == pytest.approx(start["elevation_m"] + 60.0, abs=0.5)  # AMSL over its pad
        finally:
            mock.stop()
