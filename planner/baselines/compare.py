"""Run our solver and the baselines on one instance under one stopping rule, several seeds each, and
summarise them the way the paper's Table 6 does (route, distance, risk sum, objective, feasible, time)."""

from __future__ import annotations

import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from planner.baselines import BASELINES, baseline, parse_solver_name
from planner.evaluate import Evaluation, evaluate_nodes
from planner.model import Instance
from planner.objective import Weights
from planner.search import Monitor, ProgressCallback, Solver, Stop
from planner.solve import SOLVERS

DEFAULT_SOLVERS: tuple[str, ...] = ("hgs", *BASELINES)
# on_run(share of all runs done in [0, 1], the solver running)
RunProgress = Callable[[float, str], None]


@dataclass(frozen=True)
class Run:
    """One solver run: the evaluator's scores of its route and how the search went."""

    solver: str
    seed: int
    evaluation: Evaluation
    runtime_s: float
    iterations: int
    evaluations: int
    history: list[tuple[float, int, float]]

    @property
    def time_to_best_s(self) -> float:
        """When the run first reached its final best value (0 when it never recorded one)."""
        final = self.history[-1][2] if self.history else 0.0
        return next((t for t, _, f in self.history if f <= final + 1e-12), 0.0)


@dataclass(frozen=True)
class Summary:
    """All runs of one solver: the best run's route, and best, mean and worst objective."""

    solver: str
    runs: tuple[Run, ...]

    @property
    def best(self) -> Run:
        return min(self.runs, key=lambda r: (not r.evaluation.feasible, r.evaluation.objective))

    def objectives(self) -> list[float]:
        return [r.evaluation.objective for r in self.runs]

    @property
    def best_objective(self) -> float:
        return min(self.objectives())

    @property
    def mean_objective(self) -> float:
        return statistics.fmean(self.objectives())

    @property
    def worst_objective(self) -> float:
        return max(self.objectives())

    @property
    def feasible_runs(self) -> int:
        return sum(r.evaluation.feasible for r in self.runs)

    @property
    def mean_runtime_s(self) -> float:
        return statistics.fmean(r.runtime_s for r in self.runs)


def make_solver(name: str, paper_iterations: bool = False) -> Solver:
    """Our solver or a baseline by name; baselines run until the `Stop` ends them unless
    `paper_iterations` keeps the paper's iteration counts."""
    if name in SOLVERS and name not in BASELINES:
        return SOLVERS[name]
    return baseline(*parse_solver_name(name), paper_iterations=paper_iterations)


def check_names(names: Sequence[str]) -> None:
    """Raise ValueError naming every solver that does not exist."""
    unknown = [n for n in names if n not in SOLVERS]
    if unknown:
        raise ValueError(f"unknown solver {', '.join(map(repr, unknown))}; choose from {', '.join(SOLVERS)}")


def run_once(
    instance: Instance,
    weights: Weights,
    name: str,
    stop: Stop,
    seed: int,
    paper_iterations: bool = False,
    on_progress: ProgressCallback | None = None,
) -> Run:
    """One seeded run of solver `name`, its route scored by the evaluator."""
    monitor = Monitor(stop, on_progress)
    found = make_solver(name, paper_iterations)(instance, weights, monitor, np.random.default_rng(seed))
    return Run(
        solver=name,
        seed=seed,
        evaluation=evaluate_nodes(instance, found.route, weights),
        runtime_s=monitor.elapsed(),
        iterations=monitor.iteration,
        evaluations=monitor.evaluations,
        history=list(monitor.history),
    )


def warm_up(instance: Instance, weights: Weights, names: Sequence[str]) -> None:
    """One iteration of each solver, so that loading the compiled kernels is not timed."""
    for name in names:
        run_once(instance, weights, name, Stop(time_limit_s=None, max_iterations=1), seed=0)


def compare(
    instance: Instance,
    weights: Weights,
    names: Sequence[str] = DEFAULT_SOLVERS,
    stop: Stop | None = None,
    seeds: Sequence[int] = (0,),
    paper_iterations: bool = False,
    on_run: RunProgress | None = None,
) -> list[Summary]:
    """Every solver of `names` for every seed under the same `stop` (default: 1 s each); `on_run` hears
    the share of all runs done and the solver running, as each run goes."""
    check_names(names)
    stop = stop or Stop(time_limit_s=1.0)
    warm_up(instance, weights, names)
    total = len(names) * len(seeds)

    def tell(done: int, name: str) -> ProgressCallback | None:
        if on_run is None:
            return None
        report = on_run

        def run_progress(fraction: float, _best: float) -> bool:
            report((done + fraction) / total, name)
            return True

        return run_progress

    summaries = []
    for i, name in enumerate(names):
        runs = [
            run_once(instance, weights, name, stop, s, paper_iterations, tell(i * len(seeds) + j, name))
            for j, s in enumerate(seeds)
        ]
        summaries.append(Summary(name, tuple(runs)))
    return summaries
