"""A planner stand-in for job tests: one sortie per tower from and back to the start hangar, scored by
the real evaluator (it is feasible on the small test lines). It reports progress as a real solver does."""

from __future__ import annotations

import threading
from typing import Any

from app.jobs.planning import Progress
from planner import Instance, Weights, evaluate


def sortie_per_tower(
    instance: Instance,
    weights: Weights,
    *,
    time_limit_s: float,
    max_iterations: int | None,
    seed: int,
    solver: str,
    on_progress: Progress,
) -> dict[str, Any]:
    start = instance.hangar_ids[instance.start]
    route = [start]
    for k, tower in enumerate(instance.tower_ids):
        route += [tower, start]
        if not on_progress((k + 1) / instance.num_towers, float(k)):
            return {}
    result = evaluate(instance, route, weights)
    return {**result.to_dict(), "solver": solver, "seed": seed, "runtime_s": 0.0}


class Blocking:
    """A solver that keeps reporting progress until told to stop (by `release` or a cancel)."""

    def __init__(self) -> None:
        self.started = threading.Event()
        self.release = threading.Event()

    def __call__(
        self,
        instance: Instance,
        weights: Weights,
        *,
        time_limit_s: float,
        max_iterations: int | None,
        seed: int,
        solver: str,
        on_progress: Progress,
    ) -> dict[str, Any]:
        self.started.set()
        k = 0
        while not self.release.wait(0.01):
            k += 1
            if not on_progress(min(k / 1000, 0.99), 1.0):
                return {}
        return sortie_per_tower(
            instance,
            weights,
            time_limit_s=time_limit_s,
            max_iterations=max_iterations,
            seed=seed,
            solver=solver,
            on_progress=lambda _f, _b: True,
        )


def failing(instance: Instance, weights: Weights, **_: Any) -> dict[str, Any]:
    raise RuntimeError("solver exploded")
