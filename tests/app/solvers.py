"""Planner stand-ins for job tests: one sortie per tower from and back to the start hangar, scored by
the real evaluator (it is feasible on the small test lines). They report progress as a real solver does.
Jobs run in planning processes, so a stand-in is pickled there and signals the test through files."""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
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


class FileEvent:
    """An event two processes share: set is a file that exists."""

    def __init__(self, path: Path):
        self.path = path

    def set(self) -> None:
        self.path.touch()

    def is_set(self) -> bool:
        return self.path.exists()

    def wait(self, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not self.is_set():
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)
        return True


class Blocking:
    """A solver that keeps reporting progress until told to stop (by `release` or a cancel)."""

    def __init__(self) -> None:
        home = Path(tempfile.mkdtemp(prefix="blocking-solver-"))
        self.started = FileEvent(home / "started")
        self.release = FileEvent(home / "release")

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


def malformed(instance: Instance, weights: Weights, **kw: Any) -> dict[str, Any]:
    """A planner whose result has lost a field and gained an unknown one."""
    result = sortie_per_tower(instance, weights, **kw)
    del result["feasible"]
    return {**result, "score": 1.0}


class GatedWarmUp:
    """A kernel warm-up that waits for `gate` (set by the test), then runs `then` (None: returns 0.5)."""

    def __init__(self, then: Callable[[], float] | None = None) -> None:
        self.gate = FileEvent(Path(tempfile.mkdtemp(prefix="warm-up-")) / "go")
        self.then = then

    def __call__(self) -> float:
        assert self.gate.wait(10)
        return 0.5 if self.then is None else self.then()


def no_compiler() -> float:
    raise RuntimeError("no compiler")


class InProcess:
    """A `Blocking` solver that first writes the id of the process it runs in to `pid_file`."""

    def __init__(self) -> None:
        self.blocking = Blocking()
        self.pid_file = self.blocking.started.path.with_name("pid")

    def __call__(self, instance: Instance, weights: Weights, **kwargs: Any) -> dict[str, Any]:
        self.pid_file.write_text(str(os.getpid()))
        return self.blocking(instance, weights, **kwargs)
