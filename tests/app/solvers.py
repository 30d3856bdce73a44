"""A planner stand-in for job tests: one sortie per tower from and back to the start hangar, scored by
the real evaluator (it is feasible on the small test lines). It reports progress as a real solver does."""

from __future__ import annotations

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
