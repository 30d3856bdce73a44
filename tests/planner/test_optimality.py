"""The heuristic reaches the proven optimum: HGS against the MILP on small random instances."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import Instance, Weights
from planner.exact import InfeasibleError, solve_exact
from planner.search import Stop
from planner.solve import solve
from tests.planner.strategies import instances


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    inst=instances(min_towers=5, max_towers=9),
    w=st.sampled_from([Weights(1, 0), Weights(0.3, 0.7, "ratio")]),
)
def test_heuristic_reaches_the_milp_optimum(inst: Instance, w: Weights) -> None:
    """On up to 9 towers, HGS's plan scores the MILP's proven optimum, for both objectives: no worse than
    the MILP's route, and no better than its proven bound (HiGHS stops within a 1e-7 relative gap, so
    HGS may beat the MILP's route by that much, never its bound). 400 iterations: at 150 about one
    instance in 60 kept a 0.5 % gap on one seed or another."""
    try:
        exact = solve_exact(inst, w, time_limit_s=60)
    except InfeasibleError:
        return
    assert exact.proven_optimal
    ours = solve(inst, w, Stop(time_limit_s=None, max_iterations=400), seed=0).evaluation
    assert ours.feasible
    tol = 1e-9 * abs(exact.objective) + 1e-12
    assert exact.bound - tol <= ours.objective <= exact.objective + tol


def test_exact_is_a_solver_choice(paper20: Instance) -> None:
    """`solve(..., solver="exact")` runs the MILP behind the common interface and is scored the same."""
    tiny = solve(paper20, Weights(1, 0), Stop(time_limit_s=120), solver="exact")
    assert tiny.evaluation.feasible and tiny.evaluation.distance_m == pytest.approx(5009.16, abs=0.01)
