"""The planner's one entry point: `solve(instance, weights, stop, seed, solver)` -> `PlanResult`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.baselines import BASELINES
from planner.evaluate import Evaluation, evaluate_nodes, to_nodes
from planner.exact import solve_exact
from planner.hgs import HGS
from planner.model import Instance
from planner.objective import Weights
from planner.search import Monitor, ProgressCallback, SearchResult, Solver, Stop


def _exact(instance: Instance, weights: Weights, monitor: Monitor, rng: np.random.Generator) -> SearchResult:
    """The MILP (small instances only) behind the `Solver` interface; its time limit is the stop's."""
    result = solve_exact(instance, weights, time_limit_s=monitor.stop.time_limit_s or 60.0)
    monitor.record(result.objective)
    monitor.step()
    return SearchResult(route=to_nodes(instance, result.route), history=monitor.history, iterations=1)


SOLVERS: dict[str, Solver] = {"hgs": HGS(), "exact": _exact, **BASELINES}


@dataclass(frozen=True)
class PlanResult:
    """The best route found, scored by the evaluator, with how the search went."""

    evaluation: Evaluation
    solver: str
    seed: int
    runtime_s: float
    iterations: int
    history: list[tuple[float, int, float]]
    cancelled: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The plan-result JSON of DESIGN.md."""
        out = self.evaluation.to_dict()
        out.update(
            solver=self.solver,
            seed=self.seed,
            runtime_s=self.runtime_s,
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
) -> PlanResult:
    """Plan `instance`: deterministic for a seed when stopped by iterations or stagnation."""
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver '{solver}'; choose one of {', '.join(sorted(SOLVERS))}")
    weights = weights or Weights()
    monitor = Monitor(stop or Stop(), on_progress)
    found: SearchResult = SOLVERS[solver](instance, weights, monitor, np.random.default_rng(seed))
    evaluation = evaluate_nodes(instance, found.route, weights)
    return PlanResult(
        evaluation=evaluation,
        solver=solver,
        seed=seed,
        runtime_s=monitor.elapsed(),
        iterations=found.iterations,
        history=found.history,
        cancelled=found.cancelled,
    )
