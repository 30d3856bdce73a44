"""The dashboard in a real headless Chromium against the real service (uvicorn subprocess) and the mock
autopilot: sign in, pick a line of real towers, set the weighting, plan, see the route drawn, upload and
start it, and follow the flight to done. Step screenshots go to artifacts/ (the README's
picture is made by `make screenshot`)."""

from __future__ import annotations

import csv
import re
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest

from app import db
from mission.mock.autopilot import MockAutopilot
from mission.plan import UavProfile
from tests.app.conftest import LINE_CSV, REPO, make_keys
from tests.app.test_restart import Service
from tests.app.test_risk_and_siting import decision_table
from tests.e2e.conftest import map_counts

ARTIFACTS = REPO / "artifacts" / "dashboard"
OSM = "© OpenStreetMap contributors"
TOWERS = 16
UAV = {"cruise_speed_mps": 15.0, "endurance_s": 900.0, "reserve_fraction": 0.2}
WAIT_MS = 60_000

pytestmark = pytest.mark.slow


@dataclass
class Demo:
    """The running service, its keys, the demo line and the vehicle standing at its first hangar."""

    url: str
    keys: dict[str, str]
    line_id: int
    vehicle_id: int
    mock: MockAutopilot

    def api(self, role: str = "viewer") -> httpx.Client:
        return httpx.Client(base_url=self.url, headers={"X-API-Key": self.keys[role]}, timeout=30)


def first_towers(n: int) -> list[dict[str, str]]:
    with LINE_CSV.open(encoding="utf-8") as f:
        return list(csv.DictReader(f))[:n]


def load_demo_data(client: httpx.Client, planner: httpx.Client) -> tuple[int, int, dict[str, Any]]:
    """The first towers of the real Santivañez–Palca line, scored by a model trained on a synthetic
    decision table, with a hangar at each end and a UAV profile; returns line, profile and first hangar."""
    line = {
        "name": "Santivañez–Palca 230 kV",
        "voltage_kv": 230,
        "source": "OpenStreetMap",
        "attribution": OSM,
    }
    line_id = client.post("/lines", json=line).raise_for_status().json()["id"]
    rows = first_towers(TOWERS)
    body = "seq,lat,lon\n" + "".join(f"{r['seq']},{r['lat']},{r['lon']}\n" for r in rows)
    files = {"file": ("towers.csv", body, "text/csv")}
    client.post(f"/lines/{line_id}/towers/import", files=files).raise_for_status()
    table = {"file": ("table.csv", decision_table(TOWERS, n=80, abnormal=30), "text/csv")}
    client.post(f"/lines/{line_id}/risk-records/import", files=table).raise_for_status()  # dispatcher
    training = planner.post("/risk-models", json={"line_id": line_id}).raise_for_status().json()
    deadline = time.monotonic() + 60
    while (run := planner.get(training["url"]).raise_for_status().json())["status"] in ("queued", "running"):
        assert time.monotonic() < deadline, run
        time.sleep(0.1)
    assert run["status"] == "done", run["status_reason"]
    planner.post(f"/lines/{line_id}/risk-assessments", json={}).raise_for_status()
    hangars = []
    for name, row, sets in (("Alpha", rows[0], 6), ("Bravo", rows[-1], 8)):
        h = {"name": name, "line_id": line_id, "lat": float(row["lat"]) + 0.0012, "lon": float(row["lon"])}
        hangars.append(client.post("/hangars", json=h | {"battery_sets": sets}).raise_for_status().json())
    # take-off and landing time, so the planner leaves room for the climb and descent the missions fly
    profile = {"name": "quad 15 m/s", **UAV, "inspect_s": 60, "takeoff_s": 40, "landing_s": 40}
    profile_id = client.post("/uav-profiles", json=profile).raise_for_status().json()["id"]
    return line_id, profile_id, hangars[0]


@contextmanager
def running_demo(folder: Path, speedup: float, **mock: Any) -> Iterator[Demo]:
    """The service on a new SQLite database in `folder` with the demo line, and a vehicle standing at its
    first hangar whose mock (`mock`: MockAutopilot's options) flies `speedup` times faster than life."""
    url = f"sqlite:///{folder / 'towerpatrol.db'}"
    db.upgrade(url)
    keys = make_keys(url)
    service = Service(url)
    service.env["TOWERPATROL_TELEMETRY_INTERVAL_S"] = "0.2"  # the mock flies faster than life
    service.env["TOWERPATROL_VEHICLE_CONNECT_TIMEOUT_S"] = "3"  # a dispatch to a dead link fails soon
    service.start()
    try:
        with (
            httpx.Client(
                base_url=service.url, headers={"X-API-Key": keys["dispatcher"]}, timeout=30
            ) as client,
            httpx.Client(base_url=service.url, headers={"X-API-Key": keys["planner"]}, timeout=30) as planner,
        ):
            line_id, profile_id, home = load_demo_data(client, planner)
            uav = UavProfile(UAV["cruise_speed_mps"], UAV["endurance_s"], UAV["reserve_fraction"])
            autopilot = MockAutopilot(
                "udpin://127.0.0.1:0", (home["lat"], home["lon"], 0.0), uav, speedup=speedup, **mock
            )
            autopilot.start()
            vehicle = {
                "name": "quad 1",
                "connection_url": f"udpout://127.0.0.1:{autopilot.address[1]}",
                "uav_profile_id": profile_id,
                "home_hangar_id": home["id"],  # where the mock stands
            }
            vehicle_id = client.post("/vehicles", json=vehicle).raise_for_status().json()["id"]
        try:
            yield Demo(service.url, keys, line_id, vehicle_id, autopilot)
        finally:
            autopilot.stop()
    finally:
        service.stop()


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Demo]:
    with running_demo(tmp_path_factory.mktemp("dashboard"), speedup=400, swap_s=30) as running:
        yield running


def sign_in(browser: Any, demo: Demo, role: str) -> Any:
    page = browser.new_page(viewport={"width": 1600, "height": 960})
    page.goto(demo.url + "/")
    page.fill("#key-input", demo.keys[role])
    page.click("#login-btn")
    page.wait_for_selector("#console", state="visible")
    page.click(f'.line-item[data-id="{demo.line_id}"]')
    page.wait_for_function(f"window.tpMap.counts().towers === {TOWERS}")
    return page


def plan_with(page: Any, slider: int) -> None:
    """Set the weighting slider, press Plan and wait until the new plan is shown."""
    before = page.inner_text("#plan-title")
    page.eval_on_selector("#weight", f"e => {{ e.value = {slider}; e.dispatchEvent(new Event('input')); }}")
    page.click("#plan-btn")
    page.wait_for_function(
        "t => { const h = document.querySelector('#plan-title').textContent;"
        " return h.startsWith('Plan #') && h !== t; }",
        arg=before,
        timeout=WAIT_MS,
    )


def shot(page: Any, name: str) -> None:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"))


def test_plan_upload_and_follow_a_dispatch_to_done(browser: Any, demo: Demo) -> None:
    """A dispatcher plans with the slider's weights, sees each sortie drawn and tabled, confirms the upload
    in the dialog naming vehicle and plan, and the page follows the flight until it says done."""
    page = sign_in(browser, demo, "dispatcher")
    assert page.inner_text("#role") == "dispatcher"
    assert page.inner_text("#attribution") == OSM
    assert map_counts(page)["hangarLabels"] == ["Alpha · 6 sets", "Bravo · 8 sets"]
    risks = {t["risk"] for t in page.evaluate("window.tpMap.drawn('towers')")}
    assert "risk-none" not in risks  # every tower was assessed, so coloured by its risk
    page.fill("#time-limit", "2")
    shot(page, "1-line")

    plan_with(page, 0)  # shortest
    assert page.inner_text("#weight-out") == "α 1.00 · β 0.00"
    assert "no previous plan" in page.inner_text("#compare")
    plan_with(page, 80)  # mostly riskiest first
    assert page.inner_text("#weight-out") == "α 0.20 · β 0.80"
    with demo.api() as api:
        first, plan = sorted(
            api.get("/plans", params={"line_id": demo.line_id}).json()["data"], key=lambda p: p["id"]
        )
        plan = api.get(f"/plans/{plan['id']}").json()
    assert (first["alpha"], first["beta"]) == (1.0, 0.0)
    assert (plan["alpha"], plan["beta"], plan["time_limit_s"]) == (0.2, 0.8, 2.0)
    assert f"vs. previous plan #{first['id']}" in page.inner_text("#compare")
    gap = f"{100 * plan['result']['gap']:.1f} %"  # the plan's distance against the planner's lower bound
    assert f"gap to bound\n{gap}" in page.inner_text("#compare").lower()
    sorties = plan["result"]["sorties"]
    assert map_counts(page)["sorties"] == len(sorties) >= 2
    assert page.locator("#sorties tbody tr").count() == len(sorties)
    assert page.locator("#sorties tbody tr td").nth(2).inner_text() == " · ".join(sorties[0]["towers"])
    assert sum(s["arrows"] for s in page.evaluate("window.tpMap.drawn('sorties')")) > 0  # direction arrows
    shot(page, "2-planned")

    page.fill("#cron", "30 1 * * *")
    page.click("#schedule-btn")
    page.wait_for_selector("#schedules code")
    assert page.locator("#schedules code").all_inner_texts() == ["30 1 * * *"]
    with demo.api() as api:
        (schedule,) = api.get("/schedules", params={"line_id": demo.line_id}).json()["data"]
    assert (schedule["cron"], schedule["alpha"], schedule["beta"]) == ("30 1 * * *", 0.2, 0.8)

    page.click("#upload-btn")
    dialog = page.locator("#confirm")
    dialog.wait_for(state="visible")
    text = page.inner_text("#confirm-text")
    assert f"plan #{plan['id']}" in text and "quad 1" in text
    shot(page, "3-confirm")
    page.click("#confirm-ok")
    page.wait_for_function(  # the live position, from the vehicle's telemetry
        "document.querySelector('#dispatch-position').textContent.startsWith('in air · ')", timeout=WAIT_MS
    )
    in_air = page.inner_text("#dispatch-position")
    assert re.fullmatch(r"in air · \d+ m AMSL · ((\d+ m|[\d.]+ km) from )?(tower|hangar) \S+", in_air), in_air
    page.wait_for_function(
        "['done', 'failed', 'aborted'].includes(document.querySelector('#dispatch-status').textContent)",
        timeout=WAIT_MS,
    )
    assert page.inner_text("#dispatch-status") == "done", page.inner_text("#dispatch-error")
    assert page.inner_text("#dispatch-sortie") == f"all {len(sorties)} done"
    kinds = page.locator("#events .kind").all_inner_texts()
    assert kinds[0] == "dispatch done"
    assert kinds.count("tower inspected") == TOWERS
    assert [v["id"] for v in page.evaluate("window.tpMap.drawn('vehicles')")].count("followed") == 1
    last = page.inner_text("#dispatch-position")  # the dispatch ended: the vehicle's last report
    assert re.fullmatch(rf"last report \d\d:\d\d:\d\d · on ground · hangar {sorties[-1]['to']}", last), last
    assert page.locator("#flown tbody tr").count() == len(sorties)  # planned against flown, per sortie
    assert re.fullmatch(r"S1\t[\d.]+ min\t[\d.]+ min\t[+−][\d.]+ %", page.inner_text("#flown tbody tr")), (
        page.inner_text("#flown tbody tr")
    )
    assert not page.is_visible("#resume-btn")
    assert len(demo.mock.log.missions) == len(sorties)
    shot(page, "4-done")

    with demo.api() as api:
        qgc = api.get(f"/plans/{plan['id']}/missions/1", params={"format": "plan"})
        wpl = api.get(f"/plans/{plan['id']}/missions/1", params={"format": "wpl"})
    assert qgc.json()["fileType"] == "Plan" and qgc.json()["mission"]["items"]
    assert wpl.text.startswith("QGC WPL 110\n")
    assert "plan-" in wpl.headers["content-disposition"]


def test_a_failed_dispatch_is_resumed_from_the_page(browser: Any, demo: Demo) -> None:
    """A dispatch to a vehicle whose link is wrong fails; the page shows why and offers Resume; with the
    link mended, Resume flies the plan to done ("dispatch resumed") and tables each sortie's times."""
    lat, lon = demo.mock.locked(lambda m: (m.flight.lat, m.flight.lon))  # type: ignore[attr-defined]
    with demo.api("dispatcher") as api, demo.api("planner") as planner:
        vehicle = api.get(f"/vehicles/{demo.vehicle_id}").json()
        hangars = api.get("/hangars", params={"line_id": demo.line_id}).json()["data"]
        start = min(hangars, key=lambda h: (h["lat"] - lat) ** 2 + (h["lon"] - lon) ** 2)  # where it stands
        body = {"line_id": demo.line_id, "uav_profile_id": vehicle["uav_profile_id"]}
        body |= {"start_hangar_id": start["id"], "time_limit_s": 1}
        plan_id = planner.post("/plans", json=body).raise_for_status().json()["id"]
        for _ in range(600):
            plan = api.get(f"/plans/{plan_id}").json()
            if plan["status"] != "queued" and plan["status"] != "running":
                break
            time.sleep(0.1)
        assert plan["status"] == "done", plan
        api.patch(f"/vehicles/{demo.vehicle_id}", json={"connection_url": "udpout://127.0.0.1:9"})
        dispatch = {"plan_id": plan_id, "vehicle_id": demo.vehicle_id}
        api.post("/dispatches", json=dispatch).raise_for_status()
        page = sign_in(browser, demo, "dispatcher")  # shows the line's newest plan and its dispatch
        page.wait_for_function(
            "document.querySelector('#dispatch-status').textContent === 'failed'", timeout=WAIT_MS
        )
        assert "no autopilot heard" in page.inner_text("#dispatch-error")
        assert page.is_visible("#resume-btn")
        api.patch(f"/vehicles/{demo.vehicle_id}", json={"connection_url": vehicle["connection_url"]})
    page.click("#resume-btn")
    page.wait_for_function(
        "['done', 'aborted'].includes(document.querySelector('#dispatch-status').textContent)",
        timeout=WAIT_MS,
    )
    assert page.inner_text("#dispatch-status") == "done", page.inner_text("#dispatch-error")
    assert page.inner_text("#dispatch-error") == "" and not page.is_visible("#resume-btn")
    kinds = page.locator("#events .kind").all_inner_texts()
    assert kinds[0] == "dispatch done" and "dispatch resumed" in kinds and "dispatch failed" in kinds
    assert page.locator("#flown tbody tr").count() == len(plan["result"]["sorties"])


def test_a_viewer_sees_the_map_but_may_not_plan_or_upload(browser: Any, demo: Demo) -> None:
    """A viewer key signs in and sees the line, but Plan is disabled and Upload is not offered."""
    page = sign_in(browser, demo, "viewer")
    assert page.inner_text("#role") == "viewer"
    assert page.is_disabled("#plan-btn")
    assert not page.is_visible("#upload-btn")
    assert not page.is_visible("#schedule-form")


def test_a_bad_key_is_refused_with_the_reason(browser: Any, demo: Demo) -> None:
    """An unknown key stays on the sign-in form and shows the service's reason."""
    page = browser.new_page()
    page.goto(demo.url + "/")
    page.fill("#key-input", "tp_not-a-key")
    page.click("#login-btn")
    page.wait_for_function("document.querySelector('#login-error').textContent !== ''")
    assert "unknown or revoked" in page.inner_text("#login-error")
    assert not page.is_visible("#console")
