"""The warm start: `ensure_compiled` runs its warm-up once per process, also when called from several
threads or from a solver inside the warm-up; from an empty numba cache it compiles every planner kernel,
after which planning paper20 with every solver compiles nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from planner import warmup

ROOT = Path(__file__).resolve().parents[2]


def test_warm_up_runs_once_and_never_recurses(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two threads call it at once: one warms (its solvers calling it again get 0.0 at once), the other
    gets 0.0 only after the warm-up ended; a failed warm-up is tried again by the next call."""
    ended: list[float] = []
    nested: list[float] = []

    def fake_warm() -> None:
        time.sleep(0.2)
        nested.append(warmup.ensure_compiled())  # as `planner.solve.solve` does
        ended.append(time.perf_counter())

    monkeypatch.setattr(warmup, "_started", False)
    monkeypatch.setattr(warmup, "_warm", fake_warm)
    results: list[tuple[float, float]] = []

    def call() -> None:
        seconds = warmup.ensure_compiled()
        results.append((seconds, time.perf_counter()))

    threads = [threading.Thread(target=call) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(10)
    assert len(ended) == 1 and nested == [0.0]
    (warmed, _), (waited, returned) = sorted(results, reverse=True)
    assert warmed >= 0.2 and waited == 0.0 and returned >= ended[0]
    assert warmup.ensure_compiled() == 0.0 and len(ended) == 1

    def failing() -> None:
        raise RuntimeError("no kernels")

    monkeypatch.setattr(warmup, "_started", False)
    monkeypatch.setattr(warmup, "_warm", failing)
    with pytest.raises(RuntimeError, match="no kernels"):
        warmup.ensure_compiled()
    retried: list[bool] = []
    monkeypatch.setattr(warmup, "_warm", lambda: retried.append(True))
    warmup.ensure_compiled()
    assert retried == [True]


# Run in a fresh interpreter on an empty numba cache. It reports what the warm-up took, the kernels it left
# uncompiled, and every compilation while paper20 is then planned; as a check that compilations are seen,
# it also reports the compilation of a new kernel.
PROBE = """
import json, sys
import numpy as np
from numba import njit
from numba.core import event
from planner import Weights, read_instance
from planner.baselines import BASELINES
from planner.search import Stop
from planner.solve import solve
from planner.warmup import ensure_compiled, kernels

first, second = ensure_compiled(), ensure_compiled()
unreached = [f"{k.py_func.__module__}.{k.py_func.__qualname__}" for k in kernels() if not k.signatures]

def compiled(recorder):
    return [f"{e.data['dispatcher'].py_func.__qualname__}{e.data['args']}" for _, e in recorder.buffer
            if e.is_start]

paper20 = read_instance(sys.argv[1])
weights = [Weights(1.0, 0.0), Weights(0.5, 0.5, "ratio"), Weights(0.5, 0.5, "latency")]
runs = [("hgs", w) for w in weights] + [(name, w) for name in BASELINES for w in weights[1:]]
with event.install_recorder("numba:compile") as planning:
    for solver, w in runs:
        solve(paper20, w, Stop(time_limit_s=None, max_iterations=5), seed=1, solver=solver)
with event.install_recorder("numba:compile") as check:
    njit(lambda x: x + 1)(np.arange(3))
print(json.dumps({"first": first, "second": second, "unreached": unreached,
                  "planning": compiled(planning), "check": compiled(check)}))
"""


@pytest.mark.slow
def test_cold_warm_up_compiles_every_kernel_and_planning_then_compiles_none(tmp_path: Path) -> None:
    """From an empty NUMBA_CACHE_DIR the first call compiles (into that directory) and reaches every
    planner kernel, the second returns 0.0, and planning paper20 with HGS and every baseline, both risk
    terms, triggers no numba compilation (which the same recorder does see for a new kernel)."""
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    env = os.environ | {"NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
    paper20 = str(ROOT / "planner" / "instances" / "paper20.json")
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(PROBE), paper20],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.splitlines()[-1])
    assert report["first"] > 0.0 and report["second"] == 0.0
    assert report["unreached"] == []
    assert report["planning"] == []
    assert len(report["check"]) == 1
    assert any(cache.rglob("*.nbi")), "the kernels were not cached in NUMBA_CACHE_DIR"
