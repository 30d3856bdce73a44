"""The planner's one entry point: `solve(instance, weights, stop, seed, solver)` -> `PlanResult`.

Before any search, cheap bounds (`planner.bounds`) may prove that no route exists; the result then says
why, in words. When the search finds nothing within its stop, the result says so without claiming a
proof. Every plan carries a lower bound on the distance of any route and its gap to it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.baselines import BASELINES
from planner.bounds import distance_lower_bound, infeasibility
from planner.evaluate import Evaluation, evaluate_nodes, to_nodes
from planner.exact import InfeasibleError, solve_exact
from planner.hgs import HGS
from planner.model import Instance
from planner.objective import Weights
from planner.search import Monitor, ProgressCallback, SearchResult, Solver, Stop
from planner.warmup import ensure_compiled


def _exact(instance: Instance, weights: Weights, monitor: Monitor, rng: np.random.Generator) -> SearchResult:
    """The MILP (small instances only) behind the `Solver` interface; its time limit is the stop's."""
    result = solve_exact(instance, weights, time_limit_s=monitor.stop.time_limit_s or 60.0)
    monitor.record(result.objective)
    monitor.step()
    return SearchResult(route=to_nodes(instance, result.route), history=monitor.history, iterations=1)


SOLVERS: dict[str, Solver] = {"hgs": HGS(), "exact": _exact, **BASELINES}


@dataclass(frozen=True)
class PlanResult:
    """The best route found, scored by the evaluator, with how the search went.

    `evaluation` is None when no route was found: `reasons` then says why, and `proven_infeasible` whether
    that is a proof (no route exists) or only the search's failure within its stop. `runtime_s` is the
    whole planning time from the caller's clock start, `search_s` the search's share of it.
    """

    evaluation: Evaluation | None
    solver: str
    seed: int
    runtime_s: float
    search_s: float
    iterations: int
    history: list[tuple[float, int, float]]
    lower_bound_m: float
    cancelled: bool = False
    reasons: tuple[str, ...] = ()
    proven_infeasible: bool = False

    @property
    def feasible(self) -> bool:
        return self.evaluation is not None and self.evaluation.feasible

    @property
    def gap(self) -> float | None:
        """(distance - lower bound) / distance of the plan: how far from optimal it can at most be."""
        if self.evaluation is None or not self.evaluation.distance_m > 0:
            return None
        return max(0.0, 1.0 - self.lower_bound_m / self.evaluation.distance_m)

    def to_dict(self) -> dict[str, Any]:
        """The plan-result JSON of DESIGN.md."""
        if self.evaluation is not None:
            out = self.evaluation.to_dict()
        else:
            out = {
                "route": [],
                "sorties": [],
                "distance_m": None,
                "risk_ratio_sum": None,
                "risk_latency": None,
                "objective": None,
                "feasible": False,
                "violations": list(self.reasons),
            }
        out.update(
            proven_infeasible=self.proven_infeasible,
            lower_bound_m=self.lower_bound_m,
            gap=self.gap,
            solver=self.solver,
            seed=self.seed,
            runtime_s=self.runtime_s,
            search_s=self.search_s,
            iterations=self.iterations,
            cancelled=self.cancelled,
            history=[{"time_s": t, "iteration": i, "objective": f} for t, i, f in self.history],
        )
        return out


def solve(
    instance: Instance,
    weights: Weights | None = None,
    stop: Stop | None = None,
    seed: int = 0,
    solver: str = "hgs",
    on_progress: ProgressCallback | None = None,
    started: float | None = None,
) -> PlanResult:
    """Plan `instance`: deterministic for a seed when stopped by iterations, stagnation or evaluations.

    `started` (a `time.perf_counter()` value) is when the caller's clock began, so that the time limit
    covers reading and checking the instance too; the kernels are compiled before it, never inside it.
    """
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver '{solver}'; choose one of {', '.join(sorted(SOLVERS))}")
    ensure_compiled()
    clock = time.perf_counter() if started is None else started
    weights = weights or Weights()
    stop = stop or Stop()
    bound = distance_lower_bound(instance)
    proofs = infeasibility(instance)
    if proofs:
        return _no_plan(solver, seed, clock, 0.0, bound, tuple(proofs), proven=True)
    monitor = Monitor(stop, on_progress, started=clock)
    search_start = time.perf_counter()
    try:
        found = SOLVERS[solver](instance, weights, monitor, np.random.default_rng(seed))
    except InfeasibleError as exc:
        return _no_plan(solver, seed, clock, time.perf_counter() - search_start, bound, (str(exc),), True)
    search_s = time.perf_counter() - search_start
    if not found.route:
        why = "cancelled before a feasible plan was found" if found.cancelled else _not_found(stop, search_s)
        return _no_plan(solver, seed, clock, search_s, bound, (why,), proven=False, found=found)
    return PlanResult(
        evaluation=evaluate_nodes(instance, found.route, weights),
        solver=solver,
        seed=seed,
        runtime_s=time.perf_counter() - clock,
        search_s=search_s,
        iterations=found.iterations,
        history=found.history,
        lower_bound_m=bound,
        cancelled=found.cancelled,
    )


def _not_found(stop: Stop, search_s: float) -> str:
    return (
        f"no feasible plan found in {search_s:.1f} s of search (stop: {stop.describe()}); not proven "
        "infeasible: a longer search, more hangars or more departures may find one"
    )


def _no_plan(
    solver: str,
    seed: int,
    clock: float,
    search_s: float,
    bound: float,
    reasons: tuple[str, ...],
    proven: bool,
    found: SearchResult | None = None,
) -> PlanResult:
    return PlanResult(
        evaluation=None,
        solver=solver,
        seed=seed,
        runtime_s=time.perf_counter() - clock,
        search_s=search_s,
        iterations=found.iterations if found else 0,
        history=found.history if found else [],
        lower_bound_m=bound,
        cancelled=found.cancelled if found else False,
        reasons=reasons,
        proven_infeasible=proven,
    )
