"""Legs over surveyed terrain (`planner.terrain`): a leg with via points costs each of its parts, both
ways; a leg the survey left out is not flown; the contract carries the survey and says what is wrong
with it."""

from __future__ import annotations

import itertools
from dataclasses import asdict
from typing import Any

import pytest

from planner import InstanceError, Weights, evaluate, instance_to_dict, parse_instance
from planner.flight import BLOCKED_S, Flight
from planner.solve import Stop, solve

FLIGHT = Flight(climb_mps=2.0, descent_mps=1.0, acceleration_mps2=0.0, standoff_m=0.0)


def line(legs: list[list[Any]] | None) -> dict[str, Any]:
    """Three towers 500 m apart on flat 1000 m ground, 30 m tall, a hangar at each end, 10 m/s."""
    data: dict[str, Any] = {
        "towers": [
            {"id": str(k), "x": 500.0 * k, "y": 0.0, "risk": 0.5, "inspect_s": 30.0}
            | {"ground_elevation_m": 1000.0, "height_m": 30.0}
            for k in range(3)
        ],
        "hangars": [
            {"id": "A", "x": -100.0, "y": 0.0, "elevation_m": 1000.0},
            {"id": "B", "x": 1100.0, "y": 0.0, "elevation_m": 1000.0},
        ],
        "uav": {"cruise_speed_mps": 10.0, "endurance_s": 1800.0, "reserve_fraction": 0.2},
        "start_hangar": "A",
        "flight": asdict(FLIGHT),
    }
    if legs is not None:
        data["terrain"] = {"legs": legs}
    return data


def every_leg(vias: dict[tuple[str, str], list[list[float]]]) -> list[list[Any]]:
    ids = ["0", "1", "2", "A", "B"]
    return [[a, b, vias.get((a, b))] for i, a in enumerate(ids) for b in ids[i + 1 :]]


def test_a_leg_over_a_ridge_flies_its_via_points_both_ways() -> None:
    """Tower tops are at 1040 m working altitude (30 m + 10 m clearance); a ridge between towers 0 and
    1 gives that leg two via points at 1100 m, 100 m and 300 m along: from tower 0, 100 m climbing 60 m
    (the climb at 2 m/s is the longer, 30 s), 200 m level (20 s), 200 m descending 60 m (at 1 m/s,
    60 s); back from tower 1, 200 m climbing 60 m (30 s), 20 s, 100 m descending 60 m (60 s). The other
    legs fly straight as without terrain."""
    flat = parse_instance(line(None))
    over = parse_instance(line(every_leg({("0", "1"): [[100.0, 0.0, 1100.0], [300.0, 0.0, 1100.0]]})))
    assert over.leg_s(0, 1) == pytest.approx(30 + 20 + 60)
    assert over.leg_s(1, 0) == pytest.approx(30 + 20 + 60)
    assert over.leg_s(1, 2) == pytest.approx(flat.leg_s(1, 2)) == pytest.approx(50.0)
    assert over.leg_s(3, 0) == pytest.approx(flat.leg_s(3, 0))
    lopsided = parse_instance(line(every_leg({("0", "1"): [[50.0, 0.0, 1160.0]]})))
    assert lopsided.leg_s(0, 1) == pytest.approx(120 / 2 + 120 / 1)  # up 120 m over 50 m, down over 450 m
    assert lopsided.leg_s(1, 0) == pytest.approx(120 / 2 + 120 / 1)
    via_from_1 = parse_instance(line([["1", "0", [[50.0, 0.0, 1160.0]]]]))
    assert via_from_1.terrain is not None and via_from_1.terrain.via(0, 1) == ((50.0, 0.0, 1160.0),)


def test_a_leg_left_out_of_the_survey_is_not_flown() -> None:
    """Without the leg 1-2 no sortie may fly it: the planner serves tower 2 from hangar B instead, and
    the evaluator names the leg in a route that flies it."""
    legs = [leg for leg in every_leg({}) if {leg[0], leg[1]} != {"1", "2"}]
    instance = parse_instance(line(legs))
    assert instance.leg_s(1, 2) == BLOCKED_S
    plan = solve(instance, Weights(1, 0), Stop(time_limit_s=None, max_iterations=30), seed=0)
    assert plan.evaluation is not None and plan.feasible
    route = list(plan.evaluation.route)
    assert all({a, b} != {"1", "2"} for a, b in itertools.pairwise(route))
    bad = evaluate(instance, ["A", "0", "1", "2", "B"])
    assert not bad.feasible
    assert any("the leg 1 → 2 was not surveyed against the terrain" in v for v in bad.violations)


def test_the_survey_survives_the_contract_round_trip() -> None:
    legs = every_leg({("0", "1"): [[100.0, 0.0, 1100.0]], ("2", "B"): [[1050.0, 5.0, 1075.5]]})
    again = parse_instance(instance_to_dict(parse_instance(line(legs))))
    assert again.terrain is not None
    assert again.terrain.via(0, 1) == ((100.0, 0.0, 1100.0),)
    assert again.terrain.via(4, 2) == ((1050.0, 5.0, 1075.5),)
    assert again.terrain.via(1, 2) == ()


@pytest.mark.parametrize(
    ("legs", "flight", "message"),
    [
        ([["0", "Z", None]], True, "terrain leg 0 → Z: 'Z' is no tower or hangar here"),
        ([["1", "1", None]], True, "terrain leg 1 → 1: a leg joins two different nodes"),
        ([["0", "1", None], ["1", "0", [[5.0, 0.0, 1100.0]]]], True, "terrain leg 1 → 0: listed twice"),
        ([["0", "1", [[5.0, 0.0, 20000.0]]]], True, "via altitudes must be within -500 and 9500 m AMSL"),
        ([["0", "1", None]], False, "terrain: needs a flight model"),
    ],
)
def test_a_bad_survey_is_refused_naming_the_leg(legs: list[list[Any]], flight: bool, message: str) -> None:
    data = line(legs)
    if not flight:
        data.pop("flight")
    with pytest.raises(InstanceError) as caught:
        parse_instance(data)
    assert any(message in p for p in caught.value.problems), caught.value.problems
