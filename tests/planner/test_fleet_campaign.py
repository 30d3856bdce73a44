"""Campaigns: the revisit rule, the due towers, and a fleet's routes cut into days that keep every
day's window and the hangars' recharge times (judged by the independent checker, day by day)."""

from __future__ import annotations

from dataclasses import replace
from datetime import date

import numpy as np
import pytest

from planner import Instance
from planner.fleet import Fleet, check, timetable
from planner.fleet.campaign import by_days, due_towers, revisit_days


def test_the_revisit_interval_shortens_with_risk() -> None:
    assert [revisit_days(p) for p in (0.95, 0.7, 0.69, 0.4, 0.1, 0.0)] == [7, 7, 14, 14, 30, 30]


def test_due_towers_never_inspected_first_then_most_overdue_then_riskiest() -> None:
    day = date(2027, 1, 31)
    last = {
        "a": None,
        "b": date(2027, 1, 1),
        "c": date(2027, 1, 20),
        "d": date(2027, 1, 30),
        "e": date(2027, 1, 24),
    }
    risk = {"a": 0.1, "b": 0.1, "c": 0.9, "d": 0.9, "e": 0.9}
    # a never; b due 01-31 (30 days); c due 01-27 (7 days); e due 01-31; d due 02-06: not yet
    assert due_towers(last, risk, day) == ["a", "c", "e", "b"]


def one_tower_sorties(
    inst: Instance, hangar: int, towers: list[int]
) -> list[tuple[int, int, tuple[int, ...]]]:
    return [(hangar, hangar, (t,)) for t in towers]


@pytest.fixture()
def two_ends(paper20: Instance) -> tuple[Fleet, list[list[tuple[int, int, tuple[int, ...]]]]]:
    """Two vehicles at hangars I and III of paper20, each flying one tower per sortie, home again; one
    spare pack per hangar that takes half an hour to charge."""
    n = paper20.num_towers
    near_i = [t for t in range(n) if paper20.leg_m(t, n) <= paper20.leg_m(t, n + 2)]
    near_iii = [t for t in range(n) if t not in near_i]
    fleet = Fleet(
        vehicle_ids=("v1", "v2"),
        starts=(0, 2),
        battery_sets=np.full(3, 1),
        recharge_s=np.full(3, 1800.0),
        pads=np.full(3, 1),
    )
    return fleet, [one_tower_sorties(paper20, 0, near_i), one_tower_sorties(paper20, 2, near_iii)]


def test_three_days_keep_every_window_and_recharge_time(paper20: Instance, two_ends) -> None:
    fleet, routes = two_ends
    window = 3600.0  # a vehicle flies 4 one-tower sorties an hour: two packs, each 30 min to charge
    days = by_days(paper20, fleet, routes, window, days=3, timetable=timetable)
    assert days.done and len(days.schedules) == 3
    starts = fleet.starts
    seen: list[str] = []
    for schedule in days.schedules:
        flown = [t for s in schedule.sorties for t in s.towers]
        assert check(paper20, replace(fleet, starts=starts), schedule, window_s=window, towers=flown) == []
        for v in fleet.vehicle_ids:  # the third sortie of a day waited for the first pack to charge
            mine = schedule.of(v)
            if len(mine) >= 3:
                assert mine[2].depart_s >= mine[0].land_s + 1800.0 - 1e-6
        seen += flown
        ends = [schedule.of(v)[-1].to_hangar if schedule.of(v) else paper20.hangar_ids[s]
                for v, s in zip(fleet.vehicle_ids, starts, strict=True)]  # fmt: skip
        starts = tuple(paper20.hangar_ids.index(h) for h in ends)
    assert sorted(seen) == sorted(paper20.tower_ids) and len(set(seen)) == len(seen)


def test_days_too_few_leave_the_rest_for_later(paper20: Instance, two_ends) -> None:
    fleet, routes = two_ends
    days = by_days(paper20, fleet, routes, 3600.0, days=2, timetable=timetable)
    left = [paper20.tower_ids[t] for route in days.left for _, _, towers in route for t in towers]
    assert len(days.schedules) == 2 and len(left) == 4 and not days.done


def test_a_longer_campaign_finishes_and_a_cap_on_sorties_a_day_holds(paper20: Instance, two_ends) -> None:
    fleet, routes = two_ends
    days = by_days(paper20, fleet, routes, 3 * 3600.0, days=30, timetable=timetable, sorties_per_day=2)
    assert days.done
    assert all(len(s.of(v)) <= 2 for s in days.schedules for v in fleet.vehicle_ids)
    assert len(days.schedules) == max(len(r) for r in routes) // 2


def test_a_window_shorter_than_any_sortie_is_refused(paper20: Instance, two_ends) -> None:
    fleet, routes = two_ends
    with pytest.raises(ValueError, match="no sortie fits a flight window"):
        by_days(paper20, fleet, routes, 60.0, days=3, timetable=timetable)
