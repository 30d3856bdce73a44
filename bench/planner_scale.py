"""Planner speed and quality from paper20 to 2000 towers: objective, distance, time, peak memory.

Each instance runs in its own process so that peak RSS is that instance's. Usage:
    python bench/planner_scale.py [--seeds 3] [--budget paper20=1 line200=10 ...]
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.instances import build
from planner import Weights, parse_instance
from planner.search import Stop
from planner.solve import solve

BUDGETS = {"paper20": 1.0, "line200": 10.0, "line499": 30.0, "corridor1000": 60.0, "corridor2000": 60.0}


def one(name: str, budget: float, seed: int) -> dict[str, object]:
    """Plan one instance (distance objective) and measure it."""
    t0 = time.perf_counter()
    inst = parse_instance(build(name))
    solve(inst, Weights(), Stop(time_limit_s=None, max_iterations=1), seed=seed)  # JIT load, not timed
    setup = time.perf_counter() - t0
    result = solve(inst, Weights(), Stop(time_limit_s=budget), seed=seed)
    ev = result.evaluation
    final = ev.objective
    return {
        "instance": name,
        "towers": inst.num_towers,
        "hangars": inst.num_hangars,
        "seed": seed,
        "budget_s": budget,
        "feasible": ev.feasible,
        "distance_m": round(ev.distance_m, 2),
        "objective": round(final, 6),
        "sorties": len(ev.sorties),
        "first_feasible_s": round(result.history[0][0], 3),
        "time_to_best_s": round(next(t for t, _, f in result.history if f <= final + 1e-12), 3),
        "iterations": result.iterations,
        "setup_s": round(setup, 2),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    parser.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--budget", nargs="*", default=[], help="NAME=SECONDS overrides")
    args = parser.parse_args()
    budgets = dict(BUDGETS)
    for item in args.budget:
        key, value = item.split("=")
        budgets[key] = float(value)
    if args.one:
        print(json.dumps(one(args.one, budgets[args.one], args.seed)))
        return
    print(f"# {platform.processor() or platform.machine()}, {platform.python_version()}")
    print(
        "| instance | towers | hangars | seed | budget s | feasible | distance m | objective | sorties "
        "| first feasible s | time to best s | peak RSS MiB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in budgets:
        for seed in range(args.seeds):
            cmd = [sys.executable, __file__, "--one", name, "--seed", str(seed),
                   "--budget", *[f"{k}={v}" for k, v in budgets.items()]]  # fmt: skip
            row = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
            print(f"| {row['instance']} | {row['towers']} | {row['hangars']} | {row['seed']} | "
                  f"{row['budget_s']} | {row['feasible']} | {row['distance_m']} | {row['objective']} | "
                  f"{row['sorties']} | {row['first_feasible_s']} | {row['time_to_best_s']} | "
                  f"{row['peak_rss_mib']} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
