"""The planner never crashes on a line: tight departure limits give a plan the evaluator accepts or a
stated infeasibility, whatever the seed (regressions of the departure-counted split's crashes)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bench.instances import real_line_xy
from planner import Instance, Weights, evaluate, parse_instance
from planner.generate import corridor, hangars_along, line_instance, synthetic_risk
from planner.kernel import KernelData
from planner.search import Stop
from planner.solve import solve
from planner.split import MAX_EXACT_CODES, NO_SPLIT, departure_radix, split, to_route


def limited_line(xy: np.ndarray, every: int, departures: int, seed: int = 0) -> Instance:
    """A line with a hangar beside every `every`-th tower, each left at most `departures` times."""
    data: dict[str, Any] = line_instance(
        "limited", xy, hangars_along(xy, every), synthetic_risk(len(xy), np.random.default_rng(seed))
    )
    for h in data["hangars"]:
        h["max_departures"] = departures
    return parse_instance(data)


def assert_plan_or_reason(inst: Instance, seed: int, stop: Stop) -> None:
    """The plan is judged feasible by the evaluator on its own, or there is no plan and a reason."""
    result = solve(inst, Weights(), stop, seed=seed)
    if result.evaluation is None:
        assert result.reasons and not result.feasible
        return
    ev = evaluate(inst, list(result.evaluation.route))
    assert ev.feasible, ev.violations
    assert sorted(t for s in ev.sorties for t in s.towers) == sorted(inst.tower_ids)


def test_departure_radix_of_many_limited_hangars_does_not_overflow() -> None:
    """30 hangars of 4 departures make 5^30 codes (> 2^63): the count is reported, no digit stored."""
    radix, codes = departure_radix(np.full(30, 4), 1000)
    assert codes > MAX_EXACT_CODES and not radix.any()


def test_an_empty_split_is_not_feasible() -> None:
    """The 'no split' result is infeasible, whatever its cost sentinel."""
    assert not NO_SPLIT.feasible


def test_split_with_fifty_limited_hangars_respects_every_limit() -> None:
    """490 towers, 50 hangars left at most 3 times each: the split that overflowed before now flies, and
    the evaluator finds its route within every limit."""
    inst = limited_line(corridor(490, np.random.default_rng(1)), every=10, departures=3, seed=1)
    data = KernelData.of(inst, Weights())
    order = np.arange(inst.num_towers, dtype=np.int64)
    result = split(data, order)
    assert result.feasible
    ev = evaluate(inst, [inst.node_id(v) for v in to_route(data, order, result)])
    assert ev.feasible, ev.violations


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    towers=st.integers(8, 120),
    every=st.integers(3, 14),
    departures=st.integers(1, 4),
    seed=st.integers(0, 2**16),
)
def test_tight_departure_limits_never_crash(towers: int, every: int, departures: int, seed: int) -> None:
    """Random corridors with tight departure limits: a checked plan or a stated reason, never an error."""
    xy = corridor(towers, np.random.default_rng(seed))
    assert_plan_or_reason(
        limited_line(xy, every, departures, seed), seed, Stop(time_limit_s=None, max_iterations=3)
    )


@pytest.mark.slow
def test_the_real_line_with_four_departures_plans_over_twenty_seeds() -> None:
    """The 499-tower Santivañez–Palca line, hangars every 10 towers, 4 departures each: feasible on every
    seed (the unlimited plan needs no more than 4 per hangar)."""
    inst = limited_line(real_line_xy(), every=10, departures=4)
    for seed in range(20):
        result = solve(inst, Weights(), Stop(time_limit_s=None, max_iterations=2), seed=seed)
        assert result.evaluation is not None, result.reasons
        assert evaluate(inst, list(result.evaluation.route)).feasible


@pytest.mark.slow
def test_corridors_with_tight_limits_plan_over_twenty_seeds() -> None:
    """Generated corridors (300 towers) with 3 departures per hangar every 10 towers, 20 seeds each."""
    for line in range(2):
        inst = limited_line(corridor(300, np.random.default_rng(100 + line)), every=10, departures=3)
        for seed in range(20):
            assert_plan_or_reason(inst, seed, Stop(time_limit_s=None, max_iterations=2))
