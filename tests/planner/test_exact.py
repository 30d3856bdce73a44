"""The exact MILP: its optimum equals exhaustive search on tiny instances and is a bound on paper20."""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

import pytest
from hypothesis import HealthCheck, given, note, settings

from planner import Instance, Weights, evaluate, instance_to_dict, parse_instance
from planner.exact import MAX_TOWERS, InfeasibleError, solve_exact
from planner.objective import Scale
from planner.search import Stop
from planner.solve import solve
from tests.planner.conftest import tiny_dict
from tests.planner.strategies import instances

MIXES = (Weights(1, 0), Weights(0.3, 0.7, "ratio"), Weights(0, 1, "ratio"))


def brute_force(inst: Instance, mixes: tuple[Weights, ...]) -> list[tuple[float, list[str] | None]]:
    """Best objective and route per weight mix over every tower order, every way of cutting it into
    sorties and every hangar choice at each cut and at the end (exhaustive; n <= 5 towers).

    Scored from the instance data and the brief's rules, independently of the solver and evaluator:
    a sortie leaves a hangar full, inspects >= 1 towers and lands at any hangar with energy
    legs / v + inspections + take-off + landing <= usable; hangars cap their departures.
    """
    n, uav, d = inst.num_towers, inst.uav, inst.dist
    v, usable, cap = uav.cruise_speed_mps, uav.usable_s, uav.max_towers_per_sortie
    hangars = range(n, n + inst.num_hangars)
    coef = [Scale.of(inst).coefficients(w) for w in mixes]
    best: list[tuple[float, list[str] | None]] = [(math.inf, None)] * len(mixes)
    left = Counter({h: int(inst.max_departures[h - n]) for h in hangars})
    route = [inst.start_node]
    done = [False] * n

    def finish(distance: float, ratio: float) -> None:
        for k, (a, b) in enumerate(coef):
            value = a * distance + b * ratio
            if value < best[k][0] - 1e-12:
                best[k] = (value, [inst.node_id(v) for v in route])

    def take_off(h: int, distance: float, ratio: float, last: int | None) -> None:
        if left[h] == 0:
            return
        left[h] -= 1
        for u in range(n):
            if not done[u]:
                fly(h, u, uav.takeoff_s, 0, distance, ratio, last)
        left[h] += 1

    def fly(
        at: int, u: int, energy: float, count: int, distance: float, ratio: float, last: int | None
    ) -> None:
        energy += d[at, u] / v + inst.inspect_s[u]
        if energy > usable + 1e-9 or (cap is not None and count + 1 > cap):
            return
        done[u] = True
        route.append(u)
        distance += d[at, u]
        ratio += 0.0 if last is None else inst.risk[u] / inst.risk[last]
        for nxt in range(n):
            if not done[nxt]:
                fly(u, nxt, energy, count + 1, distance, ratio, u)
        for h in hangars:
            if energy + d[u, h] / v + uav.landing_s <= usable + 1e-9:
                route.append(h)
                if all(done):
                    finish(distance + d[u, h], ratio)
                else:
                    take_off(h, distance + d[u, h], ratio, u)
                route.pop()
        route.pop()
        done[u] = False

    take_off(inst.start_node, 0.0, 0.0, None)
    return best


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=instances(min_towers=2, max_towers=5, max_hangars=3))
def test_exact_equals_brute_force(inst: Instance) -> None:
    """For distance, a ratio mix and ratio alone, the MILP optimum is the exhaustive optimum."""
    note(repr(instance_to_dict(inst)))
    for w, (expect, brute_route) in zip(MIXES, brute_force(inst, MIXES), strict=True):
        note(f"{w}: brute force {expect} by {brute_route}")
        if brute_route is None:
            with pytest.raises(InfeasibleError, match="no route"):
                solve_exact(inst, w)
            continue
        assert evaluate(inst, brute_route, w).objective == pytest.approx(expect, rel=1e-9, abs=1e-12)
        result = solve_exact(inst, w)
        assert result.proven_optimal
        assert result.evaluation.feasible, result.evaluation.violations
        assert result.objective == pytest.approx(expect, rel=1e-6, abs=1e-9)
        assert result.mip_objective == pytest.approx(result.objective, rel=1e-6, abs=1e-9)


def test_coincident_points_keep_the_objective() -> None:
    """Towers and hangars on one spot: the program's value is still the evaluator's (ratio term only).

    HiGHS presolve moves such costs into an objective offset; a MIP start it repairs used to lose it.
    """
    inst = parse_instance(
        {
            "name": "one-spot",
            "towers": [{"id": f"t{i}", "x": 0.0, "y": 0.0, "risk": 1.0, "inspect_s": 30} for i in range(3)],
            "hangars": [{"id": "H0", "x": 0.0, "y": 0.0}, {"id": "H1", "x": 0.0, "y": 0.0}],
            "uav": {"cruise_speed_mps": 10.0, "endurance_s": 38.75, "reserve_fraction": 0.2},
            "start_hangar": "H0",
        }
    )
    result = solve_exact(inst, Weights(0.3, 0.7))
    assert result.evaluation.feasible and len(result.evaluation.sorties) == 3
    assert result.objective == pytest.approx(0.7)
    assert result.mip_objective == pytest.approx(0.7) and result.bound == pytest.approx(0.7)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=instances(min_towers=7, max_towers=9, max_hangars=3))
def test_heuristic_never_beats_the_proven_optimum(inst: Instance) -> None:
    """On 7-9 towers, where brute force is out of reach, no heuristic route scores below the MILP."""
    note(repr(instance_to_dict(inst)))
    w = Weights(0.5, 0.5, "ratio")
    try:
        exact = solve_exact(inst, w)
    except InfeasibleError:
        return
    assert exact.proven_optimal and exact.evaluation.feasible
    try:
        heuristic = solve(inst, w, Stop(time_limit_s=None, max_iterations=15), seed=1).evaluation
    except RuntimeError as exc:  # the heuristic found no order to start from; the MILP's is feasible
        assert "no start order" in str(exc)
        return
    note(f"exact {exact.route}, heuristic {heuristic.route}")
    assert heuristic.objective >= exact.objective * (1 - 1e-9) - 1e-12


@pytest.mark.slow
def test_paper20_distance_optimum_is_proven(paper20: Instance) -> None:
    """paper20, distance only: the MILP proves about 5009.2 m optimal (the issue's figure)."""
    result = solve_exact(paper20, Weights(1, 0), time_limit_s=300)
    assert result.proven_optimal and result.evaluation.feasible
    assert result.evaluation.distance_m == pytest.approx(5009.2, abs=0.1)
    assert result.bound == pytest.approx(result.objective, rel=1e-6)


def two_sides(h1_departures: int | None) -> Instance:
    """Towers 100 m either side of hangar H1, one tower per sortie, hangar H2 1 km away."""
    h1: dict[str, Any] = {"id": "H1", "x": 0.0, "y": 0.0}
    if h1_departures is not None:
        h1["max_departures"] = h1_departures
    return parse_instance(
        {
            "name": "two-sides",
            "towers": [
                {"id": "a", "x": 0.0, "y": 100.0, "risk": 0.9, "inspect_s": 10},
                {"id": "b", "x": 0.0, "y": -100.0, "risk": 0.4, "inspect_s": 10},
            ],
            "hangars": [h1, {"id": "H2", "x": 1000.0, "y": 0.0}],
            "uav": {
                "cruise_speed_mps": 10.0,
                "endurance_s": 400.0,
                "reserve_fraction": 0.2,
                "max_towers_per_sortie": 1,
            },
            "start_hangar": "H1",
        }
    )


def test_departure_limit_changes_the_optimum() -> None:
    """Free, both sorties leave H1 (400 m); with H1 left once, the second one has to leave H2."""
    free = solve_exact(two_sides(None))
    capped = solve_exact(two_sides(1))
    assert [s.from_hangar for s in free.evaluation.sorties] == ["H1", "H1"]
    assert free.evaluation.distance_m == pytest.approx(400.0)
    assert [s.from_hangar for s in capped.evaluation.sorties] == ["H1", "H2"]
    assert capped.evaluation.feasible and capped.proven_optimal
    assert capped.objective == pytest.approx(brute_force(two_sides(1), (Weights(),))[0][0])


def test_sortie_size_cap_is_respected() -> None:
    """With one tower per sortie the tiny line is flown in three sorties of one tower each."""
    data = tiny_dict()
    data["uav"]["max_towers_per_sortie"] = 1
    result = solve_exact(parse_instance(data))
    assert result.evaluation.feasible
    assert [len(s.towers) for s in result.evaluation.sorties] == [1, 1, 1]


@pytest.mark.parametrize(("usable_s", "sorties"), [(220.0, 1), (219.9999, 2)])
def test_battery_boundary_matches_the_evaluator(usable_s: float, sorties: int) -> None:
    """One sortie over the tiny line needs exactly 220 s: allowed with 220 s usable, not with 0.1 ms less."""
    data = tiny_dict()
    data["uav"]["endurance_s"] = usable_s / 0.8
    result = solve_exact(parse_instance(data))
    assert result.evaluation.feasible and result.proven_optimal
    assert len(result.evaluation.sorties) == sorties


def test_impossible_limits_are_reported() -> None:
    """Three one-tower sorties but only two departures in all: a clear InfeasibleError."""
    data = tiny_dict()
    data["uav"]["max_towers_per_sortie"] = 1
    for h in data["hangars"]:
        h["max_departures"] = 1
    with pytest.raises(InfeasibleError, match="'tiny' has no route"):
        solve_exact(parse_instance(data))


def test_same_instance_same_route() -> None:
    """Two solves of one instance return the same route: the solver is deterministic."""
    data = tiny_dict()
    data["towers"] += [
        {"id": "d", "x": 150.0, "y": 120.0, "risk": 0.3, "inspect_s": 60},
        {"id": "e", "x": 260.0, "y": -90.0, "risk": 0.8, "inspect_s": 60},
    ]
    data["uav"]["endurance_s"] = 400.0
    inst = parse_instance(data)
    first, second = solve_exact(inst, Weights(0.5, 0.5)), solve_exact(inst, Weights(0.5, 0.5))
    assert first.route == second.route and first.objective == second.objective


def test_time_limit_gives_an_unproven_route_or_a_clear_error(paper20: Instance) -> None:
    """Stopped long before it can prove paper20, the solver returns a feasible unproven route or says
    it found none within the limit."""
    try:
        result = solve_exact(paper20, Weights(1, 0), time_limit_s=0.05)
    except TimeoutError as exc:
        assert "no route found for 'paper20' within 0.05 s" in str(exc)
        return
    assert result.evaluation.feasible and not result.proven_optimal and result.mip_gap > 0


def test_latency_and_large_instances_are_refused(paper20: Instance) -> None:
    """The latency term and instances beyond the size bound raise ValueError naming the reason."""
    with pytest.raises(ValueError, match=r"'ratio' only.*latency"):
        solve_exact(paper20, Weights(0.5, 0.5, "latency"))
    data = tiny_dict()
    data["towers"] = [
        {"id": f"t{i}", "x": 10.0 * i, "y": 5.0, "risk": 0.5, "inspect_s": 1} for i in range(MAX_TOWERS + 1)
    ]
    with pytest.raises(ValueError, match=rf"at most {MAX_TOWERS} towers.*has {MAX_TOWERS + 1} towers"):
        solve_exact(parse_instance(data))
    with pytest.raises(ValueError, match="time_limit_s must be > 0"):
        solve_exact(paper20, time_limit_s=0)
    with pytest.raises(ValueError, match=r"rel_gap must be in \[0, 1\)"):
        solve_exact(paper20, rel_gap=-1)
