"""The exact fleet solver's schedules pass the fleet checker, and its makespans are the least a brute-force
search over tower-to-vehicle assignments and sortie sequences finds; the fleet heuristic reaches them."""

from __future__ import annotations

import heapq
import itertools
import math
from typing import Any

import numpy as np
import pytest

from planner import Instance, parse_instance
from planner.exact import InfeasibleError
from planner.fleet import Fleet, TimedSortie, check, solve_fleet
from planner.fleet.check import price
from planner.fleet.exact import solve_fleet_exact
from planner.search import Stop
from tests.planner.conftest import tiny_dict


def two_ended_line(towers: int, middle: bool = False) -> Instance:
    """Towers 100 m apart in a row with a hangar beyond each end (and one off its middle); a battery
    for about three towers a sortie."""
    hangars = [{"id": "W", "x": 0.0, "y": 0.0}, {"id": "E", "x": 100.0 * (towers + 1), "y": 0.0}]
    if middle:
        hangars.append({"id": "M", "x": 50.0 * (towers + 1), "y": 60.0})
    data: dict[str, Any] = {
        "name": f"line{towers}",
        "crs": "local",
        "towers": [
            {"id": f"t{i}", "x": 100.0 * i, "y": 0.0, "risk": 0.5, "inspect_s": 60}
            for i in range(1, towers + 1)
        ],
        "hangars": hangars,
        "uav": {"cruise_speed_mps": 10.0, "endurance_s": 330.0, "reserve_fraction": 0.2},
        "start_hangar": "W",
    }
    data["uav"].update(takeoff_s=5.0, landing_s=5.0)
    return parse_instance(data)


def ample(inst: Instance, starts: tuple[int, ...], swap_s: float = 30.0) -> Fleet:
    """Packs and pads that never bind: the relaxed problem is the full one."""
    return Fleet.uniform(
        inst, starts, battery_sets=len(inst.tower_ids), recharge_s=0.0, pads=3, swap_s=swap_s
    )


def least_times(inst: Instance, start: int, swap_s: float) -> dict[int, float]:
    """Per set of towers (a bit mask), the least time one vehicle from hangar `start` needs to inspect
    exactly those towers, its sorties back to back: Dijkstra over (hangar, towers done), every sortie
    an ordered tuple of towers (every permutation) and a landing hangar, or an empty hop, priced by the
    checker's `price`."""
    n, hangars, usable = inst.num_towers, inst.hangar_ids, inst.uav.usable_s

    def energy(a: int, towers: tuple[int, ...], b: int) -> float:
        draft = TimedSortie("v", hangars[a], hangars[b], tuple(inst.tower_ids[t] for t in towers), 0, 0, 0, 0)
        return price(inst, draft)[1]

    done: dict[tuple[int, int], float] = {}
    queue = [(0.0, start, 0)]
    while queue:
        time_s, at, mask = heapq.heappop(queue)
        if (at, mask) in done:
            continue
        done[at, mask] = time_s
        left = [t for t in range(n) if not mask >> t & 1]
        flights = [(order, b) for k in range(len(left) + 1)
                   for order in itertools.permutations(left, k) for b in range(len(hangars))]  # fmt: skip
        for order, b in flights:
            if not order and b == at:
                continue
            e = energy(at, order, b)
            if e <= usable + 1e-9:
                grown = mask | sum(1 << t for t in order)
                heapq.heappush(queue, (time_s + e + swap_s, b, grown))
    best = {0: 0.0}
    for (_, mask), time_s in done.items():
        if mask:
            best[mask] = min(best.get(mask, math.inf), time_s - swap_s)
    return best


def brute_force_makespan(inst: Instance, fleet: Fleet) -> float:
    """The least makespan over every assignment of towers to vehicles (packs and pads never binding)."""
    n = inst.num_towers
    times = {s: least_times(inst, s, fleet.swap_s) for s in set(fleet.starts)}
    best = math.inf
    for owner in itertools.product(range(fleet.size), repeat=n):
        masks = [sum(1 << t for t in range(n) if owner[t] == v) for v in range(fleet.size)]
        span = max(times[fleet.starts[v]].get(mask, math.inf) for v, mask in enumerate(masks))
        best = min(best, span)
    return best


def test_tiny_one_and_two_vehicles_are_optimal_and_pass_the_check() -> None:
    """On the tiny line one vehicle needs two sorties and two vehicles from both ends fly in parallel."""
    inst = parse_instance(tiny_dict())
    one = solve_fleet_exact(inst, ample(inst, (0,), swap_s=0.0))
    two = solve_fleet_exact(inst, ample(inst, (0, 1), swap_s=0.0))
    for fleet, result in ((ample(inst, (0,), 0.0), one), (ample(inst, (0, 1), 0.0), two)):
        assert result.optimal and result.violations == ()
        assert check(inst, fleet, result.schedule) == []
        assert result.makespan_s == pytest.approx(result.schedule.makespan_s)
        assert result.makespan_s == pytest.approx(brute_force_makespan(inst, fleet))
    assert two.makespan_s < one.makespan_s


@pytest.mark.parametrize("starts", [(0,), (0, 1), (0, 0), (1, 2)])
def test_five_towers_three_hangars_match_the_brute_force(starts: tuple[int, ...]) -> None:
    """The proven makespan equals the brute force's on a 5-tower line with three hangars, from each end,
    both from one end (one must move east) and from the east end and the middle."""
    inst = two_ended_line(5, middle=True)
    fleet = ample(inst, starts)
    result = solve_fleet_exact(inst, fleet)
    assert result.optimal and check(inst, fleet, result.schedule) == []
    assert result.lower_bound_s <= result.makespan_s + 1e-6
    assert result.makespan_s == pytest.approx(brute_force_makespan(inst, fleet), rel=1e-9)


def test_eight_towers_two_vehicles_beat_one_and_three_beat_two() -> None:
    """On an 8-tower two-ended line each vehicle more shortens the proven makespan."""
    inst = two_ended_line(8)
    spans = []
    for starts in ((0,), (0, 1), (0, 1, 1)):
        fleet = ample(inst, starts)
        result = solve_fleet_exact(inst, fleet)
        assert result.optimal and check(inst, fleet, result.schedule) == []
        assert {t for s in result.schedule.sorties for t in s.towers} == set(inst.tower_ids)
        spans.append(result.makespan_s)
    assert spans[0] > spans[1] > spans[2]


def test_scarce_packs_are_reported_not_claimed_optimal() -> None:
    """With no spare pack and a long recharge the back-to-back schedule finds no charged pack: the
    result says so, and its makespan is still bounded below by the relaxation."""
    inst = parse_instance(tiny_dict())
    fleet = Fleet(("v1",), (0,), np.zeros(2, np.int64), np.full(2, 1e4), np.ones(2, np.int64))
    result = solve_fleet_exact(inst, fleet)
    assert not result.optimal
    assert any("finds no charged pack" in v for v in result.violations)
    assert result.lower_bound_s == pytest.approx(result.makespan_s)


def test_too_few_departures_are_infeasible() -> None:
    """One departure from each hangar cannot carry one vehicle over three towers of one a sortie."""
    data = tiny_dict()
    data["uav"]["max_towers_per_sortie"] = 1
    for hangar in data["hangars"]:
        hangar["max_departures"] = 1
    inst = parse_instance(data)
    with pytest.raises(InfeasibleError):
        solve_fleet_exact(inst, ample(inst, (0,)))


def test_too_many_towers_are_refused() -> None:
    """Beyond the exact solver's size the call says so instead of running for hours."""
    inst = two_ended_line(11)
    with pytest.raises(ValueError, match="at most 10 towers"):
        solve_fleet_exact(inst, ample(inst, (0,)))


SMALL = {
    "tiny": lambda: parse_instance(tiny_dict()),
    "5 towers, 3 hangars": lambda: two_ended_line(5, middle=True),
    "8 towers": lambda: two_ended_line(8),
}


@pytest.mark.parametrize(
    ("line", "starts"),
    [("tiny", (0,)), ("tiny", (0, 1)), ("5 towers, 3 hangars", (0,)), ("5 towers, 3 hangars", (0, 0)),
     ("5 towers, 3 hangars", (1, 2)), ("5 towers, 3 hangars", (0, 1, 2)), ("8 towers", (0,)),
     ("8 towers", (0, 1)), ("8 towers", (0, 1, 1)), ("8 towers", (1, 1, 1))],
)  # fmt: skip
def test_the_heuristic_reaches_the_proven_makespan(line: str, starts: tuple[int, ...]) -> None:
    """`solve_fleet` with 10 iterations, seed 0, plans the makespan HiGHS proves least, checked."""
    inst = SMALL[line]()
    fleet = ample(inst, starts, swap_s=0.0 if line == "tiny" else 30.0)
    exact = solve_fleet_exact(inst, fleet)
    assert exact.optimal
    result = solve_fleet(inst, fleet, stop=Stop(time_limit_s=None, max_iterations=10), seed=0)
    assert result.schedule is not None and check(inst, fleet, result.schedule) == []
    assert result.makespan_s == pytest.approx(exact.makespan_s, rel=1e-6)


@pytest.mark.parametrize(
    ("line", "starts"),
    [("tiny", (0, 1)), ("5 towers, 3 hangars", (1, 2)), ("8 towers", (0, 1)), ("8 towers", (0, 1, 1))],
)
def test_with_one_pad_a_hangar_the_heuristic_reaches_the_relaxed_bound(
    line: str, starts: tuple[int, ...]
) -> None:
    """One pad a hangar (two where two vehicles start): the exact program relaxes pads, so its least
    makespan bounds every schedule's from below, and the heuristic's checked schedule lands on it."""
    inst = SMALL[line]()
    fleet = Fleet.uniform(inst, starts, battery_sets=len(inst.tower_ids), recharge_s=0.0, pads=1, swap_s=30.0)
    exact = solve_fleet_exact(inst, fleet)
    result = solve_fleet(inst, fleet, stop=Stop(time_limit_s=None, max_iterations=10), seed=0)
    assert result.schedule is not None and check(inst, fleet, result.schedule) == []
    assert result.makespan_s == pytest.approx(exact.lower_bound_s, rel=1e-6)
