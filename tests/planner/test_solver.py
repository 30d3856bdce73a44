"""The hybrid genetic search: feasible, deterministic, at least as good as the paper's routes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from planner import Instance, Weights, evaluate, parse_instance
from planner.exact import InfeasibleError, solve_exact
from planner.generate import corridor, hangars_along, line_instance, synthetic_risk
from planner.kernel import KernelData
from planner.search import Stop
from planner.solve import solve
from tests.planner.strategies import instances, weights


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=instances(max_towers=9), w=weights())
def test_every_plan_passes_the_evaluator(inst: Instance, w: Weights) -> None:
    """Whatever the instance, the returned route is feasible and its reported scores are the evaluator's."""
    result = solve(inst, w, Stop(time_limit_s=None, max_iterations=15), seed=1)
    if result.evaluation is None:
        assert result.reasons and not result.feasible
        # fifteen iterations can miss the one tight route of a small line: unless proven, search longer
        if not result.proven_infeasible:
            result = solve(inst, w, Stop(time_limit_s=None, max_iterations=1000), seed=2)
    if result.evaluation is None:  # no route, proven or not: the MILP must agree that none exists
        with pytest.raises(InfeasibleError):
            solve_exact(inst, Weights(), time_limit_s=60)
        return
    ev = evaluate(inst, list(result.evaluation.route), w)
    assert ev.feasible, ev.violations
    assert ev.objective == pytest.approx(result.evaluation.objective)
    assert sorted(t for s in ev.sorties for t in s.towers) == sorted(inst.tower_ids)


def test_same_seed_same_plan(paper20: Instance) -> None:
    """With an iteration limit, one seed always gives the same route."""
    stop = Stop(time_limit_s=None, max_iterations=20)
    a = solve(paper20, Weights(0.5, 0.5), stop, seed=7)
    b = solve(paper20, Weights(0.5, 0.5), stop, seed=7)
    assert a.evaluation.route == b.evaluation.route


def test_paper20_distance_optimum(paper20: Instance) -> None:
    """Distance only: the plan is feasible and at most 5010 m (the MILP optimum is 5009.16 m)."""
    result = solve(paper20, Weights(1, 0), Stop(time_limit_s=None, max_iterations=300), seed=0)
    assert result.evaluation.feasible
    assert result.evaluation.distance_m <= 5010.0
    assert result.history and result.history[-1][2] == pytest.approx(result.evaluation.objective)


def test_beats_every_table5_route(paper20: Instance, paper_tables) -> None:  # type: ignore[no-untyped-def]
    """For every (alpha, beta) of Table 5 our objective is at most the paper route's, same evaluator."""
    for row in paper_tables["table5_routes"]:
        w = Weights(row["alpha"], row["beta"])
        ours = solve(paper20, w, Stop(time_limit_s=None, max_iterations=100), seed=0).evaluation
        theirs = evaluate(paper20, row["route"], w)
        assert ours.feasible
        assert ours.objective <= theirs.objective + 1e-12, (row["alpha"], ours.objective, theirs.objective)


def test_latency_term_puts_risky_towers_first(paper20: Instance) -> None:
    """Weighting latency lowers the risk-weighted arrival time against the distance-only plan."""
    stop = Stop(time_limit_s=None, max_iterations=60)
    short = solve(paper20, Weights(1, 0), stop, seed=0).evaluation
    risky = solve(paper20, Weights(0.2, 0.8, "latency"), stop, seed=0).evaluation
    assert risky.feasible and risky.risk_latency < short.risk_latency


def test_progress_callback_can_cancel(paper20: Instance) -> None:
    """Returning False from on_progress stops the search early with the best plan so far (the third report
    may come while the first population is built: at most three iterations are run)."""
    calls: list[float] = []

    def progress(fraction: float, best: float) -> bool:
        calls.append(fraction)
        return len(calls) < 3

    result = solve(paper20, Weights(), Stop(time_limit_s=None, max_iterations=10_000), on_progress=progress)
    assert result.cancelled and result.iterations <= 3 and result.evaluation.feasible


def test_unknown_solver_and_bad_stop_are_refused(paper20: Instance) -> None:
    """A solver name that does not exist, and a stop with no criterion, raise ValueError."""
    with pytest.raises(ValueError, match="unknown solver 'nope'"):
        solve(paper20, solver="nope")
    with pytest.raises(ValueError, match="stopping criterion"):
        Stop(time_limit_s=None)


def test_a_start_inside_a_line_plans_out_and_back() -> None:
    """From a hangar in the middle of the real line with hangars far apart, the search starts from the
    out-and-back order (every other tower out along the shorter side, the others back, then the longer
    side) and finds a plan; that order never jumps more than two towers along the line."""
    from bench.instances import real_line_xy
    from planner.construct import out_and_back
    from planner.generate import hangars_along, line_instance, synthetic_risk

    xy = real_line_xy()
    data = line_instance("mid", xy, hangars_along(xy, 40), synthetic_risk(len(xy), np.random.default_rng(0)))
    data["start_hangar"] = data["hangars"][len(data["hangars"]) // 3]["id"]
    inst = parse_instance(data)
    order = out_and_back(KernelData.of(inst, Weights()))
    assert order is not None and sorted(order) == list(range(inst.num_towers))
    assert np.abs(np.diff(order)).max() <= 2
    result = solve(inst, Weights(), Stop(time_limit_s=None, max_iterations=10), seed=0)
    assert result.feasible, result.reasons
    assert result.evaluation is not None and result.evaluation.route[0] == data["start_hangar"]


def test_progress_reports_start_before_the_first_iteration() -> None:
    """A 300-tower line's first population takes a while: the search reports progress while building it,
    so a bar or the API's progress moves from the start (one iteration asked, several reports heard)."""
    rng = np.random.default_rng(5)
    xy = corridor(300, rng)
    inst = parse_instance(line_instance("long", xy, hangars_along(xy, 20), synthetic_risk(300, rng)))
    heard: list[float] = []
    result = solve(
        inst,
        Weights(),
        Stop(time_limit_s=None, max_iterations=1),
        on_progress=lambda f, _b: not heard.append(f),
    )
    assert result.iterations == 1
    assert len(heard) > 5 and heard == sorted(heard)
