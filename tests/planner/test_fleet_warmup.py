"""The fleet planner needs no kernel the warm-up has not made ready: it runs the single-vehicle kernels
(split, local search, sortie pricing) on sub-problems of the line, whose arrays keep the line's types, so
after `ensure_compiled` planning for a fleet adds no signature to any kernel (none is compiled or loaded
from the cache on first fleet use)."""

from __future__ import annotations

from planner import Instance, Weights
from planner.fleet import Fleet, check, solve_fleet
from planner.search import Stop
from planner.warmup import ensure_compiled, kernels


def test_fleet_planning_after_the_warm_up_adds_no_kernel_signature(paper20: Instance) -> None:
    """Both risk terms; one vehicle, three on one pad a hangar (their own pads) and two sharing one."""
    ensure_compiled()
    before = {id(k): set(k.signatures) for k in kernels()}
    for weights in (Weights(1.0, 0.5, "ratio"), Weights(1.0, 0.5, "latency")):
        for starts in ((0,), (0, 1, 2), (0, 2, 2)):
            fleet = Fleet.uniform(paper20, starts, pads=1)
            result = solve_fleet(paper20, fleet, weights, Stop(time_limit_s=None, max_iterations=3), seed=1)
            assert result.schedule is not None and check(paper20, fleet, result.schedule) == []
    added = [
        f"{k.py_func.__module__}.{k.py_func.__qualname__}{sorted(set(k.signatures) - before[id(k)])}"
        for k in kernels()
        if set(k.signatures) - before.get(id(k), set())
    ]
    assert added == []
