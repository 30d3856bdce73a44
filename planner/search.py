"""What every solver shares: the stopping criterion, the progress callback, and the search result."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from planner.model import Instance
from planner.objective import Weights

# on_progress(fraction done in [0, 1], best objective so far) -> False to cancel the search
ProgressCallback = Callable[[float, float], bool]


@dataclass(frozen=True)
class Stop:
    """Stop on whichever comes first: wall time, iterations, iterations without improvement, or
    objective evaluations (a budget that makes solvers comparable independently of the machine)."""

    time_limit_s: float | None = 10.0
    max_iterations: int | None = None
    max_stagnation: int | None = None
    max_evaluations: int | None = None

    def __post_init__(self) -> None:
        criteria = (self.time_limit_s, self.max_iterations, self.max_stagnation, self.max_evaluations)
        if all(c is None for c in criteria):
            raise ValueError("a stopping criterion needs a time limit, iterations, stagnation or evaluations")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise ValueError("time_limit_s must be > 0")
        for name in ("max_iterations", "max_stagnation", "max_evaluations"):
            value = getattr(self, name)
            if value is not None and value < 1:
                raise ValueError(f"{name} must be >= 1")

    def describe(self) -> str:
        """The criteria in words, e.g. "10 s or 500 iterations"."""
        parts = []
        if self.time_limit_s is not None:
            parts.append(f"{self.time_limit_s:g} s")
        for value, unit in ((self.max_iterations, "iterations"), (self.max_stagnation, "iterations without "
                            "improvement"), (self.max_evaluations, "evaluations")):  # fmt: skip
            if value is not None:
                parts.append(f"{value} {unit}")
        return " or ".join(parts)


@dataclass
class Monitor:
    """Tracks one run against its `Stop`: elapsed time, iterations, evaluations, the best value and its
    history. An evaluation is one scored candidate: a decoded tower order or a local-search move."""

    stop: Stop
    on_progress: ProgressCallback | None = None
    started: float = field(default_factory=time.perf_counter)
    iteration: int = 0
    since_improvement: int = 0
    evaluations: int = 0
    best: float = float("inf")
    cancelled: bool = False
    history: list[tuple[float, int, float]] = field(default_factory=list)

    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    def deadline(self) -> float:
        """The `time.perf_counter()` value at which the time limit runs out (inf without one)."""
        limit = self.stop.time_limit_s
        return float("inf") if limit is None else self.started + limit

    def record(self, value: float) -> bool:
        """Note a candidate's objective; True when it is a new best."""
        if value < self.best - 1e-12:
            self.best = value
            self.since_improvement = 0
            self.history.append((self.elapsed(), self.iteration, value))
            return True
        return False

    def evaluated(self, count: int = 1) -> None:
        """Count `count` objective evaluations against the budget."""
        self.evaluations += count

    def step(self) -> None:
        """End one iteration and report progress."""
        self.iteration += 1
        self.since_improvement += 1
        self.report()

    def report(self) -> None:
        """Report progress between iterations (e.g. while a first population is built, which on a long
        line takes a quarter of the time), so that a bar moves from the start; no iteration is counted."""
        if self.on_progress is not None and self.on_progress(self.fraction(), self.best) is False:
            self.cancelled = True

    def fraction(self) -> float:
        s = self.stop
        parts = [0.0]
        if s.time_limit_s is not None:
            parts.append(self.elapsed() / s.time_limit_s)
        if s.max_iterations is not None:
            parts.append(self.iteration / s.max_iterations)
        if s.max_stagnation is not None:
            parts.append(self.since_improvement / s.max_stagnation)
        if s.max_evaluations is not None:
            parts.append(self.evaluations / s.max_evaluations)
        return min(1.0, max(parts))

    def done(self) -> bool:
        s = self.stop
        return (
            self.cancelled
            or (s.time_limit_s is not None and self.elapsed() >= s.time_limit_s)
            or (s.max_iterations is not None and self.iteration >= s.max_iterations)
            or (s.max_stagnation is not None and self.since_improvement >= s.max_stagnation)
            or (s.max_evaluations is not None and self.evaluations >= s.max_evaluations)
        )


@dataclass(frozen=True)
class SearchResult:
    """A solver's best route as node numbers (empty when it found none), and how it got there."""

    route: list[int]
    history: list[tuple[float, int, float]]
    iterations: int
    cancelled: bool = False


class Solver(Protocol):
    """One search strategy: instance, weights, stopping rule and randomness in; best route out."""

    def __call__(
        self, instance: Instance, weights: Weights, monitor: Monitor, rng: np.random.Generator
    ) -> SearchResult: ...
