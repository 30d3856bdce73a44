"""A database that goes away while a dispatch flies (issue 13): the dispatcher follows the vehicle through
the outage and, once the database is back, its state and every event it saw meanwhile are written, in
order, once, without restarting the service. The outages are the real ones of `test_outage`."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from datetime import UTC, datetime
from types import SimpleNamespace
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from app import db
from app.main import create_app
from app.models import Dispatch, DispatchEvent
from app.services.dispatch_store import DbDispatchStore, stored_state
from mission.mock.autopilot import MockAutopilot
from mission.plan import UavProfile
from mission.store import DispatchEvent as MissionEvent
from mission.store import DispatchState, Status, Step
from tests.app import test_outage
from tests.app.conftest import (
    HOME,
    Api,
    dispatch_until,
    fly_setup,
    make_keys,
    service_settings,
    small_line,
    wait_dispatch,
)
from tests.app.solvers import sortie_per_tower
from tests.app.test_outage import Outage, _assert_unavailable
from tests.app.test_plans import post_plan, wait_for

STORE_LOG = "app.services.dispatch_store"
outage = test_outage.outage  # the fixture: a real outage of SQLite and of PostgreSQL


def _service(outage: Outage) -> TestClient:
    return TestClient(create_app(service_settings(outage.url), solve=sortie_per_tower, warm_up=None))


def _until(what: Callable[[], bool], timeout_s: float, why: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not what():
        assert time.monotonic() < deadline, why
        time.sleep(0.02)


def _store_logs(caplog: pytest.LogCaptureFixture, text: str) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == STORE_LOG and text in r.getMessage()]


@pytest.mark.parametrize("until", ["sortie 2 flies", "the dispatch ended"])
def test_a_dispatch_flies_through_an_outage_and_is_written_once_the_database_is_back(
    outage: Outage, until: str, caplog: pytest.LogCaptureFixture
) -> None:
    """Two sorties; the database goes away while sortie 1 flies and stays away until the mock has
    landed it and taken sortie 2's mission, or until the dispatcher has flown both and ended (then only
    the runner is left to write); the API answers 503 meanwhile. Once the database is back the
    dispatch ends done, with no restart: every sortie landed and done once, in order, the steps the
    outage saw stamped within it, and each mission uploaded once."""
    caplog.set_level(logging.INFO, logger="mission.dispatch")
    caplog.set_level(logging.INFO, logger=STORE_LOG)
    keys = make_keys(outage.url)
    # swap_s 0: the battery is swapped as soon as the vehicle is disarmed (a sortie that starts before
    # a 30 s swap flies on what the last one left, which covers one more sortie, not two)
    mock = MockAutopilot("udpin://127.0.0.1:0", HOME, UavProfile(15, 1800, 0.2), speedup=200, swap_s=0)
    mock.start()
    try:
        with _service(outage) as client:
            api = Api(client, keys)
            _, plan_id, vehicle_id = fly_setup(api, mock, towers=2)
            dispatch_id, _ = dispatch_until(api, plan_id, vehicle_id, "airborne")

            def flown() -> tuple[int, int, bool]:
                return mock.locked(  # type: ignore[return-value]
                    lambda m: (len(m.log.landings), len(m.log.missions), m.flight.on_ground)
                )

            landings, missions, on_ground = flown()
            assert (landings, missions, on_ground) == (0, 1, False), "sortie 1 was not in the air"
            down_at = datetime.now(UTC)
            outage.down(client.app)  # type: ignore[arg-type]
            _assert_unavailable(api.get(f"/dispatches/{dispatch_id}"))
            _until(lambda: flown()[:2] >= (1, 2), 30, "the vehicle did not land sortie 1 and take sortie 2")
            if until == "the dispatch ended":
                _until(lambda: bool(_ended(caplog)), 30, "the dispatcher did not end")
            _assert_unavailable(api.get(f"/dispatches/{dispatch_id}/events"))
            up_at = datetime.now(UTC)
            outage.up()
            dispatch = wait_dispatch(api, dispatch_id, {"done", "failed", "aborted"}, timeout=30)
            events = api.get(f"/dispatches/{dispatch_id}/events", params={"limit": 1000}).json()["data"]
    finally:
        mock.stop()
    assert dispatch["status"] == "done", dispatch["error"]
    assert dispatch["state"]["steps"] == ["done"] * 2
    kinds = [e["kind"] for e in events]
    assert kinds.count("dispatch started") == 1 and kinds[-1] == "dispatch done"
    assert "dispatch resumed" not in kinds and "dispatch failed" not in kinds
    for kind in ("uploaded", "landed", "done"):
        assert [e["sortie"] for e in events if e["kind"] == kind] == [1, 2], kind
    times = [datetime.fromisoformat(e["time"]) for e in events]
    assert times == sorted(times), "the events are not stored in the order they happened"
    assert len({(e["kind"], e["sortie"], e["time"]) for e in events}) == len(events), "an event twice"

    def at(kind: str, sortie: int | None) -> datetime:
        return next(
            t for t, e in zip(times, events, strict=True) if (e["kind"], e["sortie"]) == (kind, sortie)
        )

    assert down_at < at("landed", 1) < at("uploaded", 2) < up_at, "the outage saw no step"
    if until == "the dispatch ended":
        assert at("landed", 2) < at("dispatch done", None) < up_at
    assert len(mock.log.missions) == 2 and len(mock.log.landings) == 2
    warned = _store_logs(caplog, f"dispatch {dispatch_id}: the database is unavailable")
    back = _store_logs(caplog, f"dispatch {dispatch_id}: the database is back")
    assert len(warned) == 1 and len(back) == 1, (warned, back)


def _ended(caplog: pytest.LogCaptureFixture) -> list[str]:
    """The dispatcher's log lines saying it ended (done, failed or aborted)."""
    said = [r.getMessage() for r in caplog.records if r.name == "mission.dispatch"]
    return [m for m in said if any(f": dispatch {end}" in m for end in ("done", "failed", "aborted"))]


def test_the_store_keeps_what_an_outage_cannot_take_and_writes_it_once_back(
    outage: Outage, caplog: pytest.LogCaptureFixture
) -> None:
    """Writes during an outage raise nothing and wait, in order; `load` gives the pending state (newer
    than the stored one), and a store with nothing pending raises the outage rather than say the
    dispatch never started; `flush` is False until the database is back, then writes all once."""
    caplog.set_level(logging.INFO, logger=STORE_LOG)
    keys = make_keys(outage.url)
    with _service(outage) as client:
        api = Api(client, keys)
        made = small_line(api, towers=1)
        plan_id = post_plan(api, made).json()["id"]
        wait_for(api, plan_id, {"done"})
        body = {
            "name": "v",
            "connection_url": "udpout://127.0.0.1:9",
            "uav_profile_id": made["uav_profile_id"],
            "home_hangar_id": made["hangar_ids"][0],
        }
        vehicle_id = api.post("/vehicles", "dispatcher", json=body).json()["id"]
    engine = db.make_engine(outage.url)
    sessions = db.session_factory(engine)
    with sessions() as session:
        row = Dispatch(plan_id=plan_id, vehicle_id=vehicle_id, status="pending", replica="test")
        session.add(row)
        session.commit()
        dispatch_id = row.id

    def stored() -> tuple[dict[str, Any] | None, list[tuple[str, int | None]]]:
        with sessions() as session:
            dispatch = session.get(Dispatch, dispatch_id)
            state = None if dispatch is None else stored_state(dispatch)
            events = session.execute(
                select(DispatchEvent.kind, DispatchEvent.sortie)
                .where(DispatchEvent.dispatch_id == dispatch_id)
                .order_by(DispatchEvent.id)
            )
            return None if state is None else state.to_dict(), [(kind, sortie) for kind, sortie in events]

    store = DbDispatchStore(sessions, dispatch_id)
    state = DispatchState("p", "f", [Step.PENDING, Step.PENDING])
    store.save(state)
    store.append_event(MissionEvent("dispatch started"))
    assert not store.pending and stored() == (state.to_dict(), [("dispatch started", None)])

    outage.down(SimpleNamespace(state=SimpleNamespace(engine=engine)))  # type: ignore[arg-type]
    state.steps[0] = Step.UPLOADED
    store.save(state)
    store.append_event(MissionEvent("uploaded", 1))
    state.steps[0] = Step.DONE
    store.save(state)
    store.append_event(MissionEvent("done", 1))
    assert store.pending and store.retry_in > 0
    state.steps[0] = Step.PENDING  # the dispatcher's own object: the store kept a copy
    loaded = store.load()
    assert loaded is not None and loaded.steps == [Step.DONE, Step.PENDING]
    with pytest.raises(Exception) as raised:
        DbDispatchStore(sessions, dispatch_id).load()
    assert db.database_unavailable(raised.value)
    assert store.flush() is False and store.pending

    outage.up()
    done = DispatchState("p", "f", [Step.DONE, Step.DONE], Status.DONE)
    store.save(done)  # the next write writes what was pending first (its backoff may hold it back)
    assert store.flush() is True and not store.pending
    assert stored() == (done.to_dict(), [("dispatch started", None), ("uploaded", 1), ("done", 1)])
    assert store.flush() is True and stored()[1] == [("dispatch started", None), ("uploaded", 1), ("done", 1)]
    assert len(_store_logs(caplog, "the database is unavailable")) == 1
    assert len(_store_logs(caplog, "the database is back")) == 1
    engine.dispose()
