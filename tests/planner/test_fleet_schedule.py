"""The fleet timetable waits for packs, pads and swaps exactly as long as the rules say, finds deadlocks,
and every schedule it makes passes the independent checker."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import Instance, Weights, parse_instance
from planner.fleet import Fleet, check, timetable
from planner.kernel import KernelData
from planner.split import split
from tests.planner.conftest import tiny_dict

TINY = parse_instance(tiny_dict())  # a, b, c at 100, 200, 300 m between H1 (0 m) and H2 (400 m)


def fleet(starts: tuple[int, ...], packs: int = 1, recharge: float = 0.0, pads: tuple[int, int] = (1, 1),
          swap: float = 0.0) -> Fleet:  # fmt: skip
    return Fleet(tuple(f"v{k + 1}" for k in range(len(starts))), starts, np.full(2, packs),
                 np.full(2, recharge), np.array(pads), swap)  # fmt: skip


def test_a_dock_without_spares_waits_for_its_own_pack() -> None:
    """No spare pack and 500 s of recharge: each sortie leaves 500 s after the last landed."""
    f = fleet((0,), packs=0, recharge=500.0)
    plan = timetable(TINY, f, [[(0, 0, (0,)), (0, 0, (1,)), (0, 1, (2,))]])
    assert plan is not None and check(TINY, f, plan) == []
    s = plan.sorties
    assert s[0].depart_s == 0.0 and s[1].depart_s == s[0].land_s + 500 and s[2].depart_s == s[1].land_s + 500


def test_a_spare_pack_saves_the_recharge_and_the_swap_is_kept() -> None:
    """One spare charged pack: the second sortie leaves after the swap; the third waits for a recharge."""
    f = fleet((0,), packs=1, recharge=500.0, swap=30.0)
    plan = timetable(TINY, f, [[(0, 0, (0,)), (0, 0, (1,)), (0, 1, (2,))]])
    assert plan is not None and check(TINY, f, plan) == []
    s = plan.sorties
    assert s[1].depart_s == s[0].land_s + 30 and s[2].depart_s == s[0].land_s + 500


def test_two_vehicles_swapping_ends_on_single_pads_deadlock() -> None:
    """Each vehicle waits for the pad the other stands on: no schedule; with two pads both leave at 0."""
    routes = [[(0, 1, (0, 1))], [(1, 0, (2,))]]
    assert timetable(TINY, fleet((0, 1)), routes) is None
    f = fleet((0, 1), pads=(2, 2))
    plan = timetable(TINY, f, routes)
    assert plan is not None and check(TINY, f, plan) == []
    assert [s.depart_s for s in plan.sorties] == [0.0, 0.0]


def test_a_vehicle_waits_until_the_pad_it_needs_is_released() -> None:
    """v2 stands on H2's only pad until 1000 s: v1, bound for H2, leaves when v2 does, not before."""
    f = fleet((0, 1), pads=(2, 1))
    plan = timetable(TINY, f, [[(0, 1, (0, 1))], [(1, 0, (2,))]], ready_s=[0.0, 1000.0])
    assert plan is not None and check(TINY, f, plan) == []
    assert {s.vehicle: s.depart_s for s in plan.sorties} == {"v1": 1000.0, "v2": 1000.0}


def test_with_take_off_and_landing_times_the_follower_comes_down_after_the_leader_climbed(
    paper20: Instance,
) -> None:
    """Take-off 40 s, landing 60 s, one pad at v2's hangar: v1, bound there, starts down only after v2
    has left and climbed away, and the checker agrees (but for the towers nobody flies to)."""
    inst = replace(paper20, uav=replace(paper20.uav, takeoff_s=40.0, landing_s=60.0))
    pads = np.full(inst.num_hangars, 2)
    pads[1] = 1
    f = Fleet(("v1", "v2"), (0, 1), np.full(inst.num_hangars, 2), np.zeros(inst.num_hangars), pads)
    plan = timetable(inst, f, [[(0, 1, (0,))], [(1, 0, (1,))]], ready_s=[0.0, 500.0])
    assert plan is not None
    assert [p for p in check(inst, f, plan) if "never inspected" not in p] == []  # two towers of 20
    v1, v2 = plan.of("v1")[0], plan.of("v2")[0]
    assert v2.depart_s == 500.0 and v1.land_s - 60.0 >= v2.depart_s + 40.0


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**16),
    vehicles=st.integers(1, 4),
    packs=st.integers(0, 2),
    recharge=st.sampled_from([0.0, 600.0, 3600.0]),
    pads=st.integers(1, 2),
    swap=st.sampled_from([0.0, 120.0]),
)
def test_every_timetable_passes_the_checker(
    paper20: Instance, seed: int, vehicles: int, packs: int, recharge: float, pads: int, swap: float
) -> None:
    """A random order split into sorties and dealt to vehicles in runs: the timetable either reports a
    deadlock or keeps every rule the checker knows."""
    rng = np.random.default_rng(seed)
    data = KernelData.of(paper20, Weights())
    order = rng.permutation(paper20.num_towers).astype(np.int64)
    result = split(data, order)
    assert result.feasible
    legs = [(int(result.hangars[k]), int(result.hangars[k + 1]),
             tuple(int(t) for t in order[result.starts[k] : result.starts[k + 1]]))
            for k in range(len(result.starts) - 1)]  # fmt: skip
    cuts = np.sort(rng.choice(np.arange(1, len(legs)), size=min(vehicles, len(legs)) - 1, replace=False))
    routes = [list(r) for r in np.split(np.array(legs, dtype=object), cuts)]
    starts = tuple(int(r[0][0]) for r in routes)
    f = Fleet.uniform(paper20, starts, battery_sets=packs, recharge_s=recharge, pads=pads, swap_s=swap)
    plan = timetable(paper20, f, routes)
    if plan is not None:
        assert check(paper20, f, plan) == []
        assert len(plan.sorties) == len(legs)
