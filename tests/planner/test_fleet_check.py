"""The fleet checker finds each broken rule of hand-made schedules on the tiny line and passes good ones."""

from __future__ import annotations

import numpy as np

from planner import parse_instance
from planner.fleet import Fleet, FleetSchedule, TimedSortie, check
from planner.fleet.check import price
from tests.planner.conftest import tiny_dict

TINY = parse_instance(tiny_dict())
AT = float(TINY.down_s[0])


def sortie(vehicle: str, a: str, b: str, towers: tuple[str, ...], depart: float) -> TimedSortie:
    draft = TimedSortie(vehicle, a, b, towers, depart, 0.0, 0.0, 0.0)
    distance, energy = price(TINY, draft)
    return TimedSortie(vehicle, a, b, towers, depart, depart + energy, distance, energy)


def fleet(packs: int = 1, recharge: float = 0.0, pads: int = 1) -> Fleet:
    return Fleet(
        vehicle_ids=("v1", "v2"),
        starts=(0, 1),
        battery_sets=np.full(2, packs),
        recharge_s=np.full(2, recharge),
        pads=np.full(2, pads),
    )


def test_two_vehicles_from_both_ends_keep_every_rule() -> None:
    plan = FleetSchedule((sortie("v1", "H1", "H1", ("a", "b"), 0.0), sortie("v2", "H2", "H2", ("c",), 0.0)))
    assert check(TINY, fleet(), plan) == []
    assert plan.makespan_s == max(s.land_s for s in plan.sorties)


def test_a_sortie_beyond_one_battery_is_found() -> None:
    plan = FleetSchedule((sortie("v1", "H1", "H2", ("a", "b", "c"), 0.0),))
    problems = check(TINY, fleet(), plan)
    assert any("of one battery's usable" in p for p in problems)


def test_claimed_figures_are_priced_again() -> None:
    good = sortie("v1", "H1", "H1", ("a", "b"), 0.0)
    lying = TimedSortie(
        "v1", "H1", "H1", ("a", "b"), 0.0, good.land_s - 50, good.distance_m - 1, good.energy_s - 50
    )
    problems = check(TINY, fleet(), FleetSchedule((lying, sortie("v2", "H2", "H2", ("c",), 0.0))))
    assert any("energy is" in p for p in problems) and any("distance is" in p for p in problems)


def test_towers_missed_or_twice_and_a_wrong_start() -> None:
    plan = FleetSchedule((sortie("v1", "H2", "H2", ("c",), 0.0), sortie("v2", "H2", "H2", ("c",), 1e4)))
    problems = check(TINY, fleet(pads=2), plan)
    assert "tower 'c' is inspected 2 times" in problems
    assert "tower 'a' is never inspected" in problems
    assert any("departs 'H2' but the vehicle stands in 'H1'" in p for p in problems)


def test_a_second_sortie_waits_for_a_charged_pack() -> None:
    first = sortie("v1", "H1", "H1", ("a",), 0.0)
    # the vehicle's own pack and one spare at H1: the third departure needs the first landed pack charged
    second = sortie("v1", "H1", "H1", ("b",), first.land_s)
    third_early = sortie("v1", "H1", "H1", ("c",), second.land_s)
    plan = FleetSchedule((first, second, third_early))
    slow = fleet(packs=1, recharge=1e5)
    assert any("finds no charged pack" in p for p in check(TINY, slow, plan))
    third_late = sortie("v1", "H1", "H1", ("c",), first.land_s + 1e5)
    assert check(TINY, slow, FleetSchedule((first, second, third_late))) == []


def test_two_vehicles_on_one_pad_are_found_and_a_swap_in_time_is_not() -> None:
    v2_home = sortie("v2", "H2", "H2", ("c",), 0.0)
    v1_lands = sortie("v1", "H1", "H2", ("a", "b"), 0.0)  # lands at H2 while v2 stands there
    assert any("vehicles on its 1 pad" in p for p in check(TINY, fleet(), FleetSchedule((v1_lands, v2_home))))
    away = sortie("v2", "H2", "H1", ("c",), 0.0)  # v2 left for H1 before v1 comes down at H2
    late = sortie("v1", "H1", "H2", ("a", "b"), away.land_s + 1)  # v1 leaves H1 after v2 came down there
    assert any("vehicles on its 1 pad" in p for p in check(TINY, fleet(), FleetSchedule((late, away))))
    assert check(TINY, fleet(pads=2), FleetSchedule((late, away))) == []
    in_time = sortie("v1", "H1", "H2", ("a", "b"), away.land_s)  # climbs away as v2 comes down
    assert check(TINY, fleet(), FleetSchedule((in_time, away))) == []


def test_a_window_is_kept() -> None:
    plan = FleetSchedule((sortie("v1", "H1", "H1", ("a", "b"), 0.0), sortie("v2", "H2", "H2", ("c",), 0.0)))
    assert check(TINY, fleet(), plan, window_s=plan.makespan_s) == []
    assert any("after the window" in p for p in check(TINY, fleet(), plan, window_s=plan.makespan_s - 1))
