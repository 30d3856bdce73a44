"""PX4's own failsafes during a dispatch (the mock's, over real UDP): what the vehicle does is said in
the dispatch's events in plain words, and a sortie a failsafe ends away from its hangar fails saying so,
with the towers not inspected."""

from __future__ import annotations

import pytest

from mission.mock.faults import Faults
from mission.plan import MissionPlan
from mission.store import DispatchState, InMemoryStore, Status, Step
from tests.mission.conftest import EXTERNAL_URL, dispatch_on_mock

pytestmark = pytest.mark.skipif(bool(EXTERNAL_URL), reason="needs the mock's faults")


def _fly(
    plan: MissionPlan, faults: Faults, params: dict[str, float], speedup: float
) -> tuple[DispatchState, InMemoryStore]:
    state, store, _ = dispatch_on_mock(plan, faults, params, speedup)
    return state, store


def _detail(store: InMemoryStore, kind: str) -> dict[str, object]:
    return dict(next(e for e in store.events if e.kind == kind).detail)


def test_gps_lost_in_flight_lands_the_vehicle_where_it_is_and_fails_the_sortie(
    paper_plan: MissionPlan,
) -> None:
    """GNSS lost 200 s into sortie 1: "GPS lost", then PX4 descends in place ("vehicle failsafe", lands
    where it is, with what it said); the dispatch fails naming the failsafe and the towers skipped."""
    # at 40x the descent in place lasts seconds of wall clock: the 2 Hz sensor status shows the loss
    state, store = _fly(paper_plan, Faults(gps_loss_after_s=200.0, gps_loss_s=30.0), {}, speedup=40.0)
    kinds = [e.kind for e in store.events]
    assert state.status == Status.FAILED and state.error is not None
    assert kinds.index("GPS lost") < kinds.index("vehicle failsafe") < kinds.index("dispatch failed")
    failsafe = _detail(store, "vehicle failsafe")
    assert failsafe["mode"] == "LAND" and "lands where it is" in str(failsafe["words"])
    assert "Descend" in str(failsafe["words"])  # what PX4 said
    assert "the vehicle's failsafe took over: it lands where it is" in state.error
    assert "not inspected" in state.error and state.steps[0] == Step.AIRBORNE
    skipped = _detail(store, "towers skipped")["towers"]
    assert isinstance(skipped, list) and set(skipped) == {t.id for t in paper_plan.towers} - set(
        state.inspected
    )
    assert kinds.count("uploaded") == 1


def test_a_critical_battery_returns_the_vehicle_by_its_failsafe_and_says_so(paper_plan: MissionPlan) -> None:
    """With PX4's battery levels raised to 90 % (low) and 80 % (critical, COM_LOW_BAT_ACT 3: return) the
    plan still fits the battery, but PX4 returns during sortie 1: "battery low", "battery critical" in
    PX4's terms, then "vehicle failsafe" (hold, then return to launch); the vehicle lands back at the
    departure hangar of the round trip, which is no flight of the sortie: its towers not passed are not
    counted inspected, the sortie is to be flown again, and the dispatch fails saying why."""
    params = {"BAT_LOW_THR": 0.9, "BAT_CRIT_THR": 0.8, "COM_LOW_BAT_ACT": 3}
    # at 50x the mock's battery report (every 0.5 s of the wall clock) comes every 25 simulated s, several
    # times during the return; at 200x a loaded CI machine once saw none below the critical level in the air
    state, store = _fly(paper_plan, Faults(), params, speedup=50.0)
    kinds = [e.kind for e in store.events]
    assert state.status == Status.FAILED and state.error is not None
    assert kinds.index("battery low") < kinds.index("battery critical") < kinds.index("dispatch failed")
    assert "below the vehicle's critical level 80%: PX4 returns to its launch hangar" in str(
        _detail(store, "battery critical")["words"]
    )
    modes = [e.detail["mode"] for e in store.events if e.kind == "vehicle failsafe"]
    assert modes[-1] == "RETURN_TO_LAUNCH", modes
    assert "the vehicle's failsafe took over: it returns to its launch hangar" in state.error
    assert "it landed back at its departure hangar 'I'" in state.error
    # sortie 1 is a round trip from hangar I: landing there early is no flight of it; it flies again
    assert state.steps[0] == Step.PENDING and kinds.count("landed") == 0 and kinds.count("uploaded") == 1
    inspected = [e.detail for e in store.events if e.kind == "tower inspected"]
    assert inspected and not any(d.get("unwatched") for d in inspected)
    assert (
        set(state.inspected) == {d["tower"] for d in inspected} < {t.id for t in paper_plan.sorties[0].towers}
    )
