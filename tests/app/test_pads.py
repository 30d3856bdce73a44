"""Landing pads: the database gives each pad to one vehicle at a time. Two vehicles racing for the last
pad of a hangar get it once; a dispatch whose sortie lands where another vehicle stands is held on the
ground, saying who holds the pad, and flies once the pad is free."""

from __future__ import annotations

import threading
import time

from app import db
from app.services import pads
from tests.app.conftest import BOTH, Api, mock_vehicle, small_line, wait_dispatch
from tests.app.test_plans import post_plan, wait_for


def vehicle(
    api: Api, made: dict[str, object], name: str, hangar: int, url: str = "udpout://127.0.0.1:9"
) -> int:
    body = {
        "name": name,
        "connection_url": url,
        "uav_profile_id": made["uav_profile_id"],
        "home_hangar_id": hangar,
    }
    answer = api.post("/vehicles", "dispatcher", json=body)
    assert answer.status_code == 201, answer.text
    return int(answer.json()["id"])


@BOTH
def test_two_vehicles_racing_for_the_last_pad_get_it_once(api: Api, db_url: str) -> None:
    made = small_line(api, towers=2)
    one, two = made["hangar_ids"]
    a, b = vehicle(api, made, "a", one), vehicle(api, made, "b", one)  # hangar 1 has one pad: b overflows
    sessions = db.session_factory(db.make_engine(db_url))
    barrier, answers = threading.Barrier(2), {}

    def race(vehicle_id: int) -> None:
        with sessions() as session:
            barrier.wait()
            answers[vehicle_id] = pads.clear_to_land(session, vehicle_id, two)
            session.commit()

    threads = [threading.Thread(target=race, args=(v,)) for v in (a, b)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert list(answers.values()).count(None) == 1, answers  # one got the pad, the other is told who has it
    loser = a if answers[a] else b
    assert "held by" in str(answers[loser])
    with sessions() as session:  # the winner is still standing in hangar 1: it keeps that pad too
        assert pads.clear_to_land(session, loser, one) is None


def test_a_sortie_landing_on_a_held_pad_waits_for_it(api: Api) -> None:
    made = small_line(api, towers=2)
    one, two = made["hangar_ids"]
    with mock_vehicle(speedup=100) as mock:
        a = vehicle(api, made, "quad a", one, f"udpout://127.0.0.1:{mock.address[1]}")
        b = vehicle(api, made, "quad b", two)  # stands on hangar 2's only pad
        accepted = post_plan(api, made, vehicle_id=a, start_hangar_id=two, ferry=True)
        assert accepted.status_code == 202, accepted.text
        assert wait_for(api, accepted.json()["id"], {"done", "failed"})["status"] == "done"
        dispatch = api.post(
            "/dispatches", "dispatcher", json={"plan_id": accepted.json()["id"], "vehicle_id": a}
        )
        assert dispatch.status_code == 202, dispatch.text
        dispatch_id = dispatch.json()["id"]
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            events = api.get(f"/dispatches/{dispatch_id}/events").json()["data"]
            if any(e["kind"] == "pad hold" for e in events):
                break
            time.sleep(0.05)
        hold = next(e for e in events if e["kind"] == "pad hold")
        assert "held by quad b" in hold["detail"]["reason"]
        assert api.get(f"/dispatches/{dispatch_id}").json()["status"] == "held"
        assert mock.log.missions == []  # nothing was uploaded while held
        moved = api.patch(f"/vehicles/{b}", "dispatcher", json={"state": "unavailable", "hangar_id": None})
        assert moved.status_code == 200, moved.text
        done = wait_dispatch(api, dispatch_id, {"done", "failed", "aborted"})
        assert done["status"] == "done", done["error"]
        kinds = [
            e["kind"]
            for e in api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
        ]
        assert "pad clear" in kinds
    landed = api.get(f"/vehicles/{a}").json()
    assert landed["state"] == "docked"
