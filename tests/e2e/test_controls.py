"""The controls a dispatcher reaches for, in a real headless Chromium against the real service and a mock
autopilot flying slowly enough to be stopped: an older plan opened from the plan list and dispatched,
the flight paused, continued and aborted from the Live panel (and then not shown as airborne), nightly
schedules added, edited and deleted from their panel, events and long errors phrased and folded for a
person."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from typing import Any

import pytest

from tests.e2e.test_dashboard import WAIT_MS, Demo, running_demo, shot, sign_in

pytestmark = pytest.mark.slow
# where the map's followed marker stands, from the vehicle's reports: [lat, lon]
FOLLOWED = (
    "(() => { const v = window.tpMap.drawn('vehicles').find((m) => m.id === 'followed');"
    " return [v.lat, v.lon]; })()"
)


@pytest.fixture(scope="module")
def slow(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Demo]:
    """The demo line and a vehicle at its first hangar whose mock flies 20 times faster than life."""
    with running_demo(tmp_path_factory.mktemp("controls"), speedup=20) as running:
        yield running


def planned(demo: Demo, alpha: float) -> dict[str, Any]:
    """A done plan of the line made through the API for the vehicle, from where it stands."""
    with demo.api("planner") as planner:
        profile = planner.get(f"/vehicles/{demo.vehicle_id}").json()["uav_profile_id"]
        body = {"line_id": demo.line_id, "uav_profile_id": profile, "vehicle_id": demo.vehicle_id}
        body |= {"alpha": alpha, "beta": round(1 - alpha, 2), "time_limit_s": 1}
        plan_id = planner.post("/plans", json=body).raise_for_status().json()["id"]
        deadline = time.monotonic() + 60
        while (plan := planner.get(f"/plans/{plan_id}").json())["status"] in ("queued", "running"):
            assert time.monotonic() < deadline, plan
            time.sleep(0.1)
    assert plan["status"] == "done", plan
    return dict(plan)


def confirm(page: Any, button: str) -> str:
    """Press `button` and OK in the confirmation it asks for; the confirmation's text."""
    page.click(button)
    page.locator("#confirm").wait_for(state="visible")
    text: str = page.inner_text("#confirm-text")
    page.click("#confirm-ok")
    return text


def wait_status(page: Any, status: str) -> None:
    """Until the Live panel shows the dispatch's status `status`."""
    page.wait_for_function(
        f"document.querySelector('#dispatch-status').textContent === '{status}'", timeout=WAIT_MS
    )


def test_the_plan_form_starts_where_the_vehicle_stands_or_at_the_hangar_chosen(
    browser: Any, slow: Demo
) -> None:
    """The start hangar defaults to where the chosen vehicle stands, and the plan starts there; another
    start offers the ferry and the plan starts there, with the warning; unticking a hangar sends only
    the hangars ticked. (First in the module: the vehicle has not flown, so its plans are priced by
    the profile, not by the parameters a flight reads.)"""
    with slow.api() as api:
        hangars = {
            h["name"]: h["id"] for h in api.get("/hangars", params={"line_id": slow.line_id}).json()["data"]
        }
    page = sign_in(browser, slow, "planner")
    assert page.locator("#start-hangar option").first.inner_text() == "where quad 1 stands (Alpha)"
    assert page.locator("#plan-hangars input:checked").count() == 2 and not page.is_visible("#ferry-row")
    sent: list[dict[str, Any]] = []
    page.on(
        "request",
        lambda r: sent.append(r.post_data_json) if r.method == "POST" and r.url.endswith("/plans") else None,
    )
    page.fill("#time-limit", "1")

    def plan() -> dict[str, Any]:
        before = len(sent)
        page.click("#plan-btn")
        page.wait_for_function("!document.querySelector('#plan-btn').disabled", timeout=WAIT_MS)
        assert len(sent) == before + 1
        with slow.api() as api:
            return dict(api.get("/plans", params={"line_id": slow.line_id, "limit": 1}).json()["data"][0])

    at_home = plan()
    assert sent[-1]["vehicle_id"] == slow.vehicle_id and "start_hangar_id" not in sent[-1]
    assert at_home["start_hangar_id"] == hangars["Alpha"] and at_home["vehicle_id"] == slow.vehicle_id
    page.select_option("#start-hangar", str(hangars["Bravo"]))
    assert page.is_visible("#ferry-row") and "fly quad 1 from Alpha there first" in page.inner_text(
        "#ferry-row"
    )
    elsewhere = plan()
    assert elsewhere["start_hangar_id"] == hangars["Bravo"] and elsewhere["warnings"]
    assert page.inner_text("#plan-note") == " ".join(elsewhere["warnings"])
    page.select_option("#start-hangar", "")
    page.uncheck(f'#plan-hangars input[value="{hangars["Bravo"]}"]')
    page.click("#plan-btn")
    page.wait_for_function("!document.querySelector('#plan-btn').disabled", timeout=WAIT_MS)
    assert sent[-1]["hangar_ids"] == [hangars["Alpha"]]


def test_an_older_plan_is_opened_dispatched_and_aborted(browser: Any, slow: Demo) -> None:
    """An older plan opened from the list is the one uploaded; while it flies the Live panel offers
    Pause and Abort; Pause, confirmed, holds the vehicle where it is until Continue; Abort, confirmed,
    lands the vehicle and the panel says "aborted in sortie k of n", never "airborne"; the events read as
    sentences (battery and what is needed, the upload checked)."""
    older, newer = planned(slow, 1.0), planned(slow, 0.2)
    page = sign_in(browser, slow, "dispatcher")
    page.wait_for_function(
        f"document.querySelector('#plan-title').textContent.startsWith('Plan #{newer['id']} ')"
    )
    assert page.locator(f'.plan-row[data-id="{older["id"]}"] .p-open').count() == 1
    page.click(f'.plan-row[data-id="{older["id"]}"] .p-open')
    page.wait_for_function(
        f"document.querySelector('#plan-title').textContent.startsWith('Plan #{older['id']} ')"
    )
    assert "active" in (page.get_attribute(f'.plan-row[data-id="{older["id"]}"]', "class") or "")
    assert f"plan #{older['id']}" in confirm(page, "#upload-btn")
    page.wait_for_function(
        "document.querySelector('#dispatch-sortie').textContent.includes('airborne')", timeout=WAIT_MS
    )
    with slow.api() as api:
        (dispatch,) = api.get("/dispatches", params={"vehicle_id": slow.vehicle_id}).json()["data"]
    assert dispatch["plan_id"] == older["id"] and page.inner_text("#dispatch-id") == f"#{dispatch['id']}"
    assert page.is_visible("#pause-btn") and not page.is_visible("#continue-btn")
    details = dict(
        zip(
            page.locator("#events .kind").all_inner_texts(),
            page.locator("#events .detail").all_inner_texts(),
            strict=True,
        )
    )
    assert re.fullmatch(
        r"battery \d+ %, \d+ % needed \(the sortie and its reserve\)", details["pre-flight ok"]
    )
    assert details["uploaded"] in (
        "mission uploaded, read back and checked",
        "mission uploaded; not read back to check it",
    )

    # Pause, confirmed: the vehicle holds where it is (its reports stop moving) and Continue is offered
    assert f"Pause dispatch #{dispatch['id']}?" in confirm(page, "#pause-btn")
    wait_status(page, "paused")
    page.wait_for_selector("#continue-btn", state="visible", timeout=WAIT_MS)
    assert not page.is_visible("#pause-btn") and page.is_visible("#abort-btn")
    held = page.evaluate(FOLLOWED)
    time.sleep(1.5)  # at 20x, 30 s of a vehicle in the air: a flying one moves hundreds of metres
    assert page.evaluate(FOLLOWED) == pytest.approx(held, abs=2e-4)
    confirm(page, "#continue-btn")
    wait_status(page, "running")
    page.wait_for_function(
        f"(h) => {{ const v = {FOLLOWED}; return Math.hypot(v[0] - h[0], v[1] - h[1]) > 1e-3; }}",
        arg=held,
        timeout=WAIT_MS,
    )
    assert page.is_visible("#pause-btn") and not page.is_visible("#continue-btn")

    assert f"Abort dispatch #{dispatch['id']}?" in confirm(page, "#abort-btn")
    wait_status(page, "aborted")
    assert re.fullmatch(r"aborted in sortie \d+ of \d+", page.inner_text("#dispatch-sortie"))
    assert "airborne" not in page.inner_text("#dispatch-sortie") + page.inner_text("#dispatch-list")
    assert not page.is_visible("#abort-btn") and not page.is_visible("#pause-btn")
    flown = page.locator(f'.plan-row[data-id="{older["id"]}"]')
    assert flown.locator(".p-delete").count() == 0  # the record of what was flown stays
    assert page.locator(f'.plan-row[data-id="{newer["id"]}"] .p-delete').count() == 1
    page.wait_for_function("document.querySelector('#events .kind').textContent === 'dispatch aborted'")
    assert "abort: landed" in page.locator("#events .kind").all_inner_texts()
    shot(page, "controls-aborted")
    with slow.api() as api:
        assert api.get(f"/dispatches/{dispatch['id']}").json()["status"] == "aborted"


def test_schedules_are_added_edited_and_deleted_from_their_panel(browser: Any, slow: Demo) -> None:
    """A cron out of range is refused naming the field; one added in La Paz shows its zone and its next
    run at 01:30 there; edited it is off with no next run; deleted, after the dialog, it is gone."""
    page = sign_in(browser, slow, "planner")
    page.fill("#cron", "61 1 * * *")
    page.click("#schedule-btn")
    page.wait_for_function("document.querySelector('#schedule-error').textContent !== ''")
    assert page.inner_text("#schedule-error") == "cron: '61 1 * * *': the minute '61' is not in 0-59"
    page.fill("#cron", "30 1 * * *")
    page.fill("#zone", "America/La_Paz")
    page.click("#schedule-btn")
    row = page.locator(".schedule-row")
    row.wait_for()
    assert page.inner_text("#schedule-error") == ""
    assert (
        row.locator(".s-cron").inner_text() == "30 1 * * *"
        and row.locator(".s-zone").inner_text() == "America/La_Paz"
    )
    assert re.fullmatch(r"next \w{3} \d+ \w{3} 01:30", row.locator(".s-next").inner_text())
    assert row.locator(".s-last").inner_text() == "last: not run yet"
    shot(page, "controls-schedule")

    row.locator(".s-edit").click()
    page.fill(".schedule-edit .e-cron", "45 3 * * 1")
    page.uncheck(".schedule-edit .e-enabled")
    page.click(".schedule-edit .e-save")
    page.wait_for_function("document.querySelector('.schedule-row .s-cron')?.textContent === '45 3 * * 1'")
    assert (
        row.locator(".badge").inner_text() == "off"
        and row.locator(".s-next").inner_text() == "next: none (off)"
    )
    with slow.api() as api:
        (schedule,) = api.get("/schedules", params={"line_id": slow.line_id}).json()["data"]
    assert (schedule["cron"], schedule["time_zone"], schedule["enabled"]) == (
        "45 3 * * 1",
        "America/La_Paz",
        False,
    )

    row.locator(".s-delete").click()
    page.locator("#confirm").wait_for(state="visible")
    assert "45 3 * * 1" in page.inner_text("#confirm-text")
    page.click("#confirm-ok")
    page.wait_for_function("document.querySelector('#schedules').textContent === 'None for this line.'")
    with slow.api() as api:
        assert api.get("/schedules", params={"line_id": slow.line_id}).json()["count"] == 0


def test_a_long_error_is_folded_and_events_read_as_sentences(browser: Any, slow: Demo) -> None:
    """A 5,000-character list of problems shows its first and folds the rest in a closed <details>;
    "pre-flight ok" with battery 1 and needed 0.882 reads "battery 100 %, 88 % needed …"; a landing and a
    schedule's last run read as sentences."""
    page = sign_in(browser, slow, "viewer")
    problems = "; ".join(f"tower {k}: no hangar within one battery" for k in range(120))
    shown = page.evaluate(
        """async (message) => {
          const m = await import('/dashboard/dispatches.js');
          const box = document.createElement('p');
          document.body.append(box);
          m.foldedError(box, message);
          return { text: box.innerText, open: box.querySelector('details').open,
                   items: box.querySelectorAll('details li').length,
                   said: m.eventText('pre-flight ok', { battery: 1, needed: 0.882 }),
                   landed: m.eventText('landed', { hangar: 'Bravo', battery: 0.41, battery_min: 0.34,
                     planned_s: 600, flown_s: 630, planned_battery: 0.667, flown_battery: 0.59 }),
                   runs: await import('/dashboard/schedules.js').then((s) => [
                     s.lastRunText({ plan_id: null, plan_status: null, error: 'no active hangars' }),
                     s.lastRunText({ plan_id: 7, plan_status: 'done', error: null })]) };
        }""",
        problems,
    )
    assert len(problems) > 4000 and shown["items"] == 119 and not shown["open"]
    assert shown["text"].startswith("tower 0: no hangar within one battery") and len(shown["text"]) < 100
    assert shown["runs"] == ["no plan: no active hangars", "plan #7 done"]
    assert shown["said"] == "battery 100 %, 88 % needed (the sortie and its reserve)"
    assert shown["landed"] == (
        "at hangar Bravo, battery 41 % left, lowest 34 %, used 59 % of the 67 % planned, "
        "flew 10.5 min (10.0 min planned)"
    )
