"""A link lost in flight (the mock's cut, over real UDP): the dispatch waits `link_lost` while the vehicle
flies on by PX4's failsafe, and carries on from what the vehicle shows when the link returns."""

from __future__ import annotations

from collections import Counter

import pytest

from mission.mock.autopilot import MockAutopilot
from mission.mock.faults import Faults
from mission.plan import MissionPlan
from mission.store import DispatchState, InMemoryStore, Status, Step
from tests.mission.conftest import EXTERNAL_URL, dispatch_on_mock

pytestmark = pytest.mark.skipif(bool(EXTERNAL_URL), reason="needs the mock's link cut")


def _fly(
    plan: MissionPlan,
    faults: Faults,
    params: dict[str, float],
    speedup: float = 1000.0,
    link_timeout_s: float = 1.0,
    link_wait_s: float = 30.0,
) -> tuple[DispatchState, InMemoryStore, MockAutopilot]:
    return dispatch_on_mock(
        plan, faults, params, speedup, link_timeout_s=link_timeout_s, link_wait_s=link_wait_s
    )


def test_a_link_cut_in_flight_is_waited_out_and_no_sortie_flies_twice(paper_plan: MissionPlan) -> None:
    """The link dies 300 s into sortie 1 for 4 s of wall clock (at 1000x, longer than the rest of the
    sortie); PX4's failsafe is off (NAV_DLL_ACT 0), so the vehicle flies the mission on and lands at
    its arrival hangar. The dispatch says "link lost" with the failsafe in words, is `link_lost`
    meanwhile, says "link regained", records sortie 1 landed where it should and flies on: every
    sortie uploaded and landed once, every tower inspected once, done."""
    state, store, mock = _fly(
        paper_plan, Faults(cut_link_after_s=300.0, cut_link_s=4.0), {"NAV_DLL_ACT": 0},
        link_timeout_s=1.0, link_wait_s=30.0,
    )  # fmt: skip
    assert state.status == Status.DONE, state.error
    kinds = [e.kind for e in store.events]
    assert "link-loss failsafe disabled" in kinds
    lost = next(e for e in store.events if e.kind == "link lost")
    assert lost.sortie == 1 and "NAV_DLL_ACT 0: nothing" in str(lost.detail["failsafe"])
    assert kinds.index("link lost") < kinds.index("link regained")
    assert len(mock.log.missions) == len(paper_plan.sorties)  # nothing uploaded twice
    landed = [e.sortie for e in store.events if e.kind == "landed"]
    assert landed == list(range(1, len(paper_plan.sorties) + 1))
    towers = Counter(e.detail["tower"] for e in store.events if e.kind == "tower inspected")
    assert sorted(towers) == sorted(t.id for t in paper_plan.towers) and set(towers.values()) == {1}
    assert state.steps == [Step.DONE] * len(paper_plan.sorties)


def test_a_vehicle_that_returns_on_a_lost_link_flies_the_sortie_again(paper_plan: MissionPlan) -> None:
    """With PX4's failsafe set to return (NAV_DLL_ACT 2), the vehicle flies back to its departure hangar
    after COM_DL_LOSS_T (2 s of the 4 s cut; at 300x a sortie lasts about 5 s) and lands there; when
    the link returns the dispatch sees it home, not at the arrival hangar, and flies that sortie again
    from the pre-flight check, then the rest: done, each sortie landed at its arrival hangar once.
    (Sortie 2, from hangar I to III: a round trip that came home early would look flown.)"""
    state, store, mock = _fly(
        paper_plan,
        Faults(cut_link_after_s=300.0, cut_link_s=4.0, cut_link_flight=2),
        {"NAV_DLL_ACT": 2, "COM_DL_LOSS_T": 2},
        speedup=300.0, link_timeout_s=1.0, link_wait_s=30.0,
    )  # fmt: skip
    assert state.status == Status.DONE, state.error
    assert any("Connection to ground station lost" in text for _, _, text in mock.log.statustexts)
    back = [e for e in store.events if e.kind == "pending" and e.detail.get("returned")]
    assert [e.sortie for e in back] == [2]  # sortie 2 flies from hangar I to III
    assert len(mock.log.missions) == len(paper_plan.sorties) + 1  # sortie 1 uploaded again
    landed = [e.sortie for e in store.events if e.kind == "landed"]
    assert landed == list(range(1, len(paper_plan.sorties) + 1))


def test_a_link_that_stays_lost_fails_the_dispatch_naming_the_failsafe(paper_plan: MissionPlan) -> None:
    """A cut longer than the dispatcher waits: the dispatch fails saying how long it heard nothing and
    what the vehicle does meanwhile; it can be resumed later."""
    state, _store, _ = _fly(
        paper_plan, Faults(cut_link_after_s=300.0, cut_link_s=6.0), {"NAV_DLL_ACT": 3, "COM_DL_LOSS_T": 2},
        link_timeout_s=1.0, link_wait_s=2.0,
    )  # fmt: skip
    assert state.status == Status.FAILED and state.error is not None
    error = state.error
    assert "no telemetry for 3 s" in error and "NAV_DLL_ACT 3: land" in error, error
