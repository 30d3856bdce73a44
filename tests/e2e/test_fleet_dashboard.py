"""The dashboard's fleet view in a real headless Chromium against the real service and one mock process
of two vehicles standing at the two ends of a stretch of the real Santivañez–Palca line: the Fleet panel
lists both, the page plans them as a fleet and flies it at once, both markers move on the map and both
end done in the panel; the Campaign panel shows the calendar of a campaign made through the API."""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import datetime
from typing import Any
from zoneinfo import ZoneInfo

import httpx
import pytest

from app import db
from mission.mock.fleet import MockFleet
from mission.plan import UavProfile
from tests.app.conftest import make_keys
from tests.app.test_restart import Service
from tests.e2e.conftest import map_counts
from tests.e2e.test_dashboard import TOWERS, UAV, WAIT_MS, load_demo_data, shot

pytestmark = pytest.mark.slow
LA_PAZ = "America/La_Paz"


@dataclass
class Fleet:
    """The running service, its keys, the line, the profile, the two vehicles and their mock process."""

    url: str
    keys: dict[str, str]
    line_id: int
    profile_id: int
    vehicle_ids: list[int]
    mocks: MockFleet

    def api(self, role: str = "viewer") -> httpx.Client:
        return httpx.Client(base_url=self.url, headers={"X-API-Key": self.keys[role]}, timeout=30)


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Fleet]:
    url = f"sqlite:///{tmp_path_factory.mktemp('fleet') / 'towerpatrol.db'}"
    db.upgrade(url)
    keys = make_keys(url)
    service = Service(url)
    service.env["TOWERPATROL_TELEMETRY_INTERVAL_S"] = "0.2"
    service.start()
    try:
        with (
            httpx.Client(
                base_url=service.url, headers={"X-API-Key": keys["dispatcher"]}, timeout=30
            ) as client,
            httpx.Client(base_url=service.url, headers={"X-API-Key": keys["planner"]}, timeout=30) as planner,
        ):
            line_id, profile_id, _ = load_demo_data(client, planner)
            hangars = client.get("/hangars", params={"line_id": line_id}).json()["data"]
            uav = UavProfile(UAV["cruise_speed_mps"], UAV["endurance_s"], UAV["reserve_fraction"])
            homes = [("udpin://127.0.0.1:0", (h["lat"], h["lon"], 0.0)) for h in hangars]
            mocks = MockFleet(homes, uav, speedup=300, swap_s=30).start()
            vehicle_ids = []
            for name, hangar, mock in zip(("quad A", "quad B"), hangars, mocks.vehicles, strict=True):
                body = {"name": name, "connection_url": f"udpout://127.0.0.1:{mock.address[1]}"}
                body |= {"uav_profile_id": profile_id, "home_hangar_id": hangar["id"]}
                vehicle_ids.append(client.post("/vehicles", json=body).raise_for_status().json()["id"])
        try:
            yield Fleet(service.url, keys, line_id, profile_id, vehicle_ids, mocks)
        finally:
            mocks.stop()
    finally:
        service.stop()


def sign_in(browser: Any, fleet: Fleet, role: str) -> Any:
    page = browser.new_page(viewport={"width": 1600, "height": 960})
    page.goto(fleet.url + "/")
    page.fill("#key-input", fleet.keys[role])
    page.click("#login-btn")
    page.wait_for_selector("#console", state="visible")
    page.click(f'.line-item[data-id="{fleet.line_id}"]')
    page.wait_for_function(f"window.tpMap.counts().towers === {TOWERS}")
    page.wait_for_function("document.querySelectorAll('#fleet .vehicle-row').length === 2")
    return page


# Collected on every frame while the page flies: each flying marker's distinct positions, and whether both
# were flying at once.
SEEN = """names => {
  const seen = (window.__seen ||= {});
  const flying = window.tpMap.drawn('vehicles').filter((v) => v.state === 'flying');
  for (const v of flying) (seen[v.name] ||= new Set()).add(`${v.lat},${v.lon}`);
  if (flying.length === names.length) window.__together = true;
  return window.__together === true && names.every((n) => (seen[n]?.size || 0) >= 3);
}"""


def test_two_vehicles_planned_and_flown_as_a_fleet_from_the_page(browser: Any, fleet: Fleet) -> None:
    """The Fleet panel lists both vehicles docked in their hangars; ticking both and Plan fleet shows
    each one's share and the makespan as the API has them; Fly fleet (confirmed) starts both at once,
    both markers move on the map at the same time, and both dispatches end done in the panel with
    every tower inspected once between them."""
    page = sign_in(browser, fleet, "dispatcher")
    rows = page.locator("#fleet .vehicle-row")
    assert rows.locator(".v-name").all_inner_texts() == ["quad A", "quad B"]
    assert rows.locator(".v-state").all_inner_texts() == ["docked", "docked"]
    assert rows.locator(".v-hangar").all_inner_texts() == ["hangar Alpha", "hangar Bravo"]
    docked = "window.tpMap.drawn('vehicles').filter((v) => v.state === 'docked').length === 2"
    page.wait_for_function(docked)  # at their hangars
    assert page.is_disabled("#fleet-plan-btn")
    for k in range(2):
        rows.nth(k).locator(".pick").check()
    page.fill("#time-limit", "2")
    page.click("#fleet-plan-btn")
    page.wait_for_function(
        "document.querySelector('#fleet-title').textContent.startsWith('Fleet plan #')", timeout=WAIT_MS
    )
    plan_id = int(page.inner_text("#fleet-title").split("#")[1].split(" ")[0])
    with fleet.api() as api:
        plan = api.get(f"/plans/{plan_id}").json()
    parts = plan["result"]["fleet"]["vehicles"]
    assert [p["vehicle_id"] for p in parts] == fleet.vehicle_ids
    assert all(p["towers"] > 0 for p in parts), parts
    table = page.locator("#fleet-parts tbody tr")
    assert table.count() == 2
    for row, part in zip(table.all(), parts, strict=True):
        cells = row.locator("td").all_inner_texts()
        assert cells[0].strip() == part["vehicle"] and cells[1] == part["start"]
        assert (int(cells[2]), int(cells[3])) == (part["sorties"], part["towers"])
    assert "makespan" in page.inner_text("#fleet-title")
    assert map_counts(page)["tracks"] == 2  # each vehicle's planned route
    shot(page, "fleet-1-planned")

    page.click("#fly-fleet-btn")
    page.locator("#confirm").wait_for(state="visible")
    assert page.inner_text("#confirm-title") == "Fly the fleet?"
    assert "quad A" in page.inner_text("#confirm-text") and "quad B" in page.inner_text("#confirm-text")
    page.click("#confirm-ok")
    page.wait_for_function(SEEN, arg=["quad A", "quad B"], timeout=WAIT_MS, polling="raf")
    assert map_counts(page)["tracks"] == 2
    shot(page, "fleet-2-flying")
    page.wait_for_function(
        "document.querySelectorAll('#fleet .v-dispatch').length === 2 && [...document.querySelectorAll("
        "'#fleet .v-dispatch')].every((e) => !/ (pending|running|held)/.test(e.textContent))",
        timeout=WAIT_MS,
    )
    summaries = rows.locator(".v-dispatch").all_inner_texts()
    with fleet.api() as api:
        dispatches = [
            api.get("/dispatches", params={"vehicle_id": v}).json()["data"][0] for v in fleet.vehicle_ids
        ]
    for summary, d, part in zip(summaries, dispatches, parts, strict=True):
        assert d["status"] == "done", d["error"]
        n, towers = part["sorties"], part["towers"]
        assert summary == f"dispatch #{d['id']} done · all {n} sorties · {towers} of {towers} towers"
    assert sum(len(d["state"]["inspected"]) for d in dispatches) == TOWERS
    states = "[...document.querySelectorAll('#fleet .v-state')].map((e) => e.textContent).join()"
    page.wait_for_function(f"{states} == 'docked,docked'")
    assert map_counts(page)["flown"] == 2  # the tracks they flew stay drawn
    assert [len(m.log.missions) for m in fleet.mocks.vehicles] == [p["sorties"] for p in parts]
    shot(page, "fleet-3-done")


def test_the_campaign_panel_shows_the_calendar_of_a_campaign(browser: Any, fleet: Fleet) -> None:
    """A campaign made through the API shows in its line's Campaign panel: one row per day with its
    window in the line's time, planned sorties and towers, flown and due towers as the API's calendar
    says, today highlighted; Plan the next day queues that day's plan."""
    today = datetime.now(ZoneInfo(LA_PAZ)).date()
    body = {"name": "week one", "line_id": fleet.line_id, "uav_profile_id": fleet.profile_id,
            "vehicle_ids": fleet.vehicle_ids, "time_zone": LA_PAZ, "window_start": "08:00",
            "window_end": "17:00", "start_date": today.isoformat(), "days": 3, "time_limit_s": 2,
            "max_iterations": 50}  # fmt: skip
    with fleet.api("dispatcher") as api, fleet.api("planner") as planner:
        for vehicle_id in fleet.vehicle_ids:  # each back in its own hangar, wherever it landed (one pad each)
            home = api.get(f"/vehicles/{vehicle_id}").json()["home_hangar_id"]
            api.patch(f"/vehicles/{vehicle_id}", json={"hangar_id": home}).raise_for_status()
        made = planner.post("/campaigns", json=body)
        assert made.status_code == 201, made.text
        campaign = made.json()
        deadline = time.monotonic() + 60
        while any(p["status"] in ("queued", "running") for p in planner.get("/plans").json()["data"]):
            assert time.monotonic() < deadline
            time.sleep(0.2)
        calendar = planner.get(f"/campaigns/{campaign['id']}").json()["calendar"]
    page = sign_in(browser, fleet, "planner")
    page.wait_for_function("document.querySelectorAll('#calendar tbody tr').length === 3", timeout=WAIT_MS)
    assert "week one" in page.inner_text("#campaign")
    rows = page.locator("#calendar tbody tr")
    for row, day in zip(rows.all(), calendar, strict=True):
        cells = row.locator("td").all_inner_texts()
        due = "–" if day["due_towers"] is None else str(day["due_towers"])
        planned = f"{day['planned_sorties']} · {day['planned_towers']}"
        assert cells == [day["date"][5:], "08:00–17:00", planned, str(day["flown_towers"]), due]
    assert page.locator("#calendar tr.today").get_attribute("data-date") == today.isoformat()
    shot(page, "fleet-4-campaign")
    page.click("#campaign-plan-btn")
    page.wait_for_function(
        "/queued for the next day|No tower is due/.test(document.querySelector('#toast').textContent)"
    )
