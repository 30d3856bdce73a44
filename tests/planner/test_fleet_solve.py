"""The fleet planner's schedules pass the independent checker; one vehicle plans as the single-vehicle
HGS does, three on the real 499-tower line finish in at most 40 % of one's time, and vehicles plan with
one pad a hangar (one drone a dock)."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from bench.instances import real_line_xy
from planner import Instance, Weights, parse_instance
from planner.fleet import Fleet, check, solve_fleet
from planner.fleet.solve import sub_problem
from planner.flight import node_leg_s
from planner.generate import PAPER_UAV, corridor, hangars_along, line_instance, synthetic_risk
from planner.kernel import KernelData
from planner.search import Stop
from planner.solve import solve
from tests.planner.test_robustness import limited_line
from tests.planner.test_terrain_legs import every_leg
from tests.planner.test_terrain_legs import line as terrain_line

STOP = Stop(time_limit_s=None, max_iterations=10)


def spread(instance: Instance, vehicles: int) -> tuple[int, ...]:
    """The hangars nearest 1/2M, 3/2M, ... of the line (in tower order)."""
    n, hangars = instance.num_towers, instance.xy[instance.num_towers :]
    at = [instance.xy[round((2 * k + 1) / (2 * vehicles) * (n - 1))] for k in range(vehicles)]
    return tuple(int(np.argmin(np.hypot(*(hangars - p).T))) for p in at)


@pytest.fixture(scope="module")
def real_line() -> Instance:
    return limited_line(real_line_xy(), every=10, departures=4)


def test_one_vehicle_flies_the_single_vehicle_plan(paper20: Instance) -> None:
    """M = 1 on paper20: a checked schedule within 3 % of the HGS route's distance, flown back to back."""
    fleet = Fleet.uniform(paper20, (paper20.start,), battery_sets=2, recharge_s=0.0)
    result = solve_fleet(paper20, fleet, stop=STOP)
    assert result.schedule is not None and check(paper20, fleet, result.schedule) == []
    single = solve(paper20, Weights(), STOP)
    assert single.evaluation is not None
    assert result.distance_m is not None and result.distance_m <= 1.03 * single.evaluation.distance_m
    energy = sum(s.energy_s for s in result.schedule.sorties)
    assert result.makespan_s == pytest.approx(energy)


@pytest.mark.parametrize(("starts", "pads"), [((2, 1), 1), ((0, 2, 2), 2)])
def test_two_and_three_vehicles_on_paper20_are_feasible(
    paper20: Instance, starts: tuple[int, ...], pads: int
) -> None:
    """Two and three vehicles (two sharing a hangar): checked schedules, shorter than one vehicle's."""
    fleet = Fleet.uniform(paper20, starts, pads=pads)
    result = solve_fleet(paper20, fleet, stop=STOP)
    assert result.schedule is not None and check(paper20, fleet, result.schedule) == [], result.reasons
    one = solve_fleet(paper20, Fleet.uniform(paper20, (paper20.start,)), stop=STOP)
    assert one.makespan_s is not None and result.makespan_s is not None
    assert result.makespan_s < 0.75 * one.makespan_s
    assert {s.vehicle for s in result.schedule.sorties} == set(fleet.vehicle_ids)


def test_the_same_seed_plans_the_same_fleet(paper20: Instance) -> None:
    """Under an iteration stop, one seed gives one schedule and one history of objectives."""
    fleet = Fleet.uniform(paper20, (2, 1))
    runs = [solve_fleet(paper20, fleet, Weights(1.0, 0.5, "latency"), STOP, seed=5) for _ in range(2)]
    assert runs[0].schedule == runs[1].schedule
    assert [h[1:] for h in runs[0].history] == [h[1:] for h in runs[1].history]


def test_the_result_is_json_with_every_vehicles_sorties(paper20: Instance) -> None:
    """`to_dict` gives each vehicle's timed sorties and the plan's figures, and survives json."""
    fleet = Fleet.uniform(paper20, (2, 1))
    out = json.loads(json.dumps(solve_fleet(paper20, fleet, stop=STOP).to_dict()))
    assert set(out["vehicles"]) == {"v1", "v2"} and out["feasible"]
    sortie = out["vehicles"]["v1"][0]
    assert set(sortie) == {"from", "to", "towers", "depart_s", "land_s", "distance_m", "energy_s"}
    assert out["makespan_s"] == max(s["land_s"] for v in out["vehicles"].values() for s in v)


def test_three_vehicles_on_the_real_line_take_at_most_forty_percent_of_one(real_line: Instance) -> None:
    """The 499-tower Santivañez–Palca line, a hangar every 10 towers left at most 4 times by all: three
    vehicles from the hangars nearest 1/6, 1/2 and 5/6 of it finish, checked, in <= 40 % of the time
    one vehicle from its end needs."""
    three = Fleet.uniform(real_line, spread(real_line, 3))
    result = solve_fleet(real_line, three, stop=STOP)
    assert result.schedule is not None and check(real_line, three, result.schedule) == [], result.reasons
    one = Fleet.uniform(real_line, (real_line.start,))
    alone = solve_fleet(real_line, one, stop=STOP)
    assert alone.schedule is not None and check(real_line, one, alone.schedule) == []
    assert result.makespan_s is not None and alone.makespan_s is not None
    assert result.makespan_s <= 0.4 * alone.makespan_s


def test_a_sub_problem_prices_its_legs_as_the_whole_line_over_terrain() -> None:
    """Towers 1 and 0 of a surveyed line (a ridge between them) as a sub-problem: every leg between them
    and the hangars takes what it takes on the whole line, and a fleet of two plans the line, checked."""
    legs = every_leg({("0", "1"): [[100.0, 0.0, 1100.0], [300.0, 0.0, 1100.0]]})
    inst = parse_instance(terrain_line(legs))
    data = KernelData.of(inst, Weights())
    towers = np.array([1, 0], np.int64)
    sub = sub_problem(data, towers, 1, data.limits)
    nodes = [*towers, 3, 4]  # local 0, 1 are towers 1, 0; local 2, 3 the hangars
    assert node_leg_s(sub.fm, sub.wp, sub.lift, 0, 1) == pytest.approx(110.0)  # over the ridge
    for p, q in itertools.permutations(range(4), 2):
        assert node_leg_s(sub.fm, sub.wp, sub.lift, p, q) == pytest.approx(inst.leg_s(nodes[p], nodes[q]))
    fleet = Fleet.uniform(inst, (0, 1))
    result = solve_fleet(inst, fleet, stop=STOP)
    assert result.schedule is not None and check(inst, fleet, result.schedule) == []


def test_three_vehicles_with_one_pad_a_hangar_plan_paper20(paper20: Instance) -> None:
    """One drone a dock: vehicles in hangars I, II and III, each hangar one pad. Landing anywhere every
    decode deadlocks; landing on their own pads they plan, checked, faster than one vehicle."""
    fleet = Fleet.uniform(paper20, (0, 1, 2), pads=1)
    assert list(fleet.pads) == [1, 1, 1]
    result = solve_fleet(paper20, fleet, stop=STOP)
    assert result.schedule is not None and check(paper20, fleet, result.schedule) == [], result.reasons
    one = solve_fleet(paper20, Fleet.uniform(paper20, (paper20.start,)), stop=STOP)
    assert one.makespan_s is not None and result.makespan_s is not None
    assert result.makespan_s < 0.75 * one.makespan_s


@pytest.mark.parametrize("starts", [(0, 0), (0, 2, 2)])
def test_vehicles_sharing_a_hangar_of_two_pads_plan_paper20(
    paper20: Instance, starts: tuple[int, ...]
) -> None:
    """Two vehicles in one hangar of two pads, every other hangar one pad: checked schedules."""
    fleet = Fleet.uniform(paper20, starts, pads=1)
    assert sorted(fleet.pads) == [1, 1, 2]
    result = solve_fleet(paper20, fleet, stop=STOP)
    assert result.schedule is not None and check(paper20, fleet, result.schedule) == [], result.reasons
    assert {s.vehicle for s in result.schedule.sorties} == set(fleet.vehicle_ids)


def test_three_vehicles_plan_a_2000_tower_corridor_with_one_pad_a_hangar() -> None:
    """An 800 km corridor of 2000 towers, a hangar every 10 (one pad each), three vehicles from the
    hangars nearest 1/6, 1/2 and 5/6 of it, 4 iterations (about 10 s on 2 cores): a checked schedule
    whose makespan is within 15 % of the vehicles' mean time in the air."""
    rng = np.random.default_rng(0)
    xy = corridor(2000, rng)
    inst = parse_instance(
        line_instance("corridor", xy, hangars_along(xy, 10), synthetic_risk(2000, rng), PAPER_UAV)
    )
    fleet = Fleet.uniform(inst, spread(inst, 3), pads=1)
    result = solve_fleet(inst, fleet, stop=Stop(time_limit_s=None, max_iterations=4))
    assert result.schedule is not None and check(inst, fleet, result.schedule) == [], result.reasons
    air = sum(s.energy_s for s in result.schedule.sorties) / 3
    assert result.makespan_s is not None and result.makespan_s <= 1.15 * air, (result.makespan_s, air)


def test_two_vehicles_share_a_line_whose_far_shares_they_cannot_fly() -> None:
    """Towers 2 km apart, a hangar every 4 km, a battery for 7.2 km: a vehicle cannot fly a share far
    from its start. With the vehicles at a third and two thirds of the line the cuts still meet in the
    middle: the bisection shrinks a share its vehicle cannot fly instead of giving the other one all."""
    n = 60
    towers = [{"id": f"t{k}", "x": k * 2000.0, "y": 0.0, "risk": 0.5, "inspect_s": 60} for k in range(n)]
    hangars = [{"id": f"H{j}", "x": j * 4000.0, "y": 300.0} for j in range(n // 2)]
    uav = {"cruise_speed_mps": 10.0, "endurance_s": 900.0, "reserve_fraction": 0.2}
    inst = parse_instance({"towers": towers, "hangars": hangars, "uav": uav, "start_hangar": "H0"})
    two = Fleet.uniform(inst, (n // 6, n // 3))
    result = solve_fleet(inst, two, stop=STOP)
    assert result.schedule is not None and check(inst, two, result.schedule) == [], result.reasons
    assert [sum(len(s.towers) for s in result.schedule.of(v)) for v in two.vehicle_ids] == [30, 30]
