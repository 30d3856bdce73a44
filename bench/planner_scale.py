"""Planner speed and quality from paper20 to 50,000 towers: distance, bound and gap, first feasible,
best, peak memory and how far the run overshoots its time limit.

Each instance runs in its own process so that peak RSS is that instance's. The clock starts before the
instance is built and parsed, as `towerpatrol plan --time-limit` counts it; the kernels are loaded first
(`ensure_compiled`, reported as "load s", outside the budget). Usage:
    python bench/planner_scale.py [--seeds 3] [--only corridor10000 ...] [--budget paper20=1 ...] [--flight]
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

from bench.instances import build, with_flight
from planner import Weights, parse_instance
from planner.search import Stop
from planner.solve import solve
from planner.warmup import ensure_compiled

BUDGETS = {
    "paper20": 1.0,
    "line200": 10.0,
    "line499": 30.0,
    "corridor1000": 60.0,
    "corridor2000": 60.0,
    "corridor5000": 60.0,
    "corridor10000": 10.0,
    "corridor50000": 60.0,
}


def one(name: str, budget: float, seed: int, flight: bool = False) -> dict[str, object]:
    """Plan one instance (distance objective) and measure it; `flight`: in 3-D (`with_flight`, a 5 m/s
    wind from the west)."""
    load_s = ensure_compiled()
    started = time.perf_counter()
    data = build(name)
    inst = parse_instance(with_flight(data, (5.0, 270.0)) if flight else data)
    result = solve(inst, Weights(), Stop(time_limit_s=budget), seed=seed, started=started)
    total = time.perf_counter() - started
    ev = result.evaluation
    assert ev is not None, result.reasons
    final = ev.objective
    return {
        "instance": name,
        "towers": inst.num_towers,
        "hangars": inst.num_hangars,
        "seed": seed,
        "budget_s": budget,
        "feasible": ev.feasible,
        "distance_m": round(ev.distance_m, 2),
        "lower_bound_m": round(result.lower_bound_m, 2),
        "gap_pct": round(100 * (result.gap or 0.0), 2),
        "sorties": len(ev.sorties),
        "first_feasible_s": round(result.history[0][0], 3),
        "time_to_best_s": round(next(t for t, _, f in result.history if f <= final + 1e-12), 3),
        "iterations": result.iterations,
        "load_s": round(load_s, 2),
        "total_s": round(total, 2),
        "overshoot_s": round(total - budget, 2),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }


COLUMNS = ("instance", "towers", "hangars", "seed", "budget_s", "feasible", "distance_m", "lower_bound_m",
           "gap_pct", "sorties", "first_feasible_s", "time_to_best_s", "iterations", "load_s", "total_s",
           "overshoot_s", "peak_rss_mib")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    parser.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--flight", action="store_true", help="plan in 3-D with terrain and wind")
    parser.add_argument("--only", nargs="*", default=[], help="instance names to run (default: all)")
    parser.add_argument("--budget", nargs="*", default=[], help="NAME=SECONDS overrides")
    args = parser.parse_args()
    budgets = dict(BUDGETS)
    for item in args.budget:
        key, value = item.split("=")
        budgets[key] = float(value)
    if args.one:
        print(json.dumps(one(args.one, budgets[args.one], args.seed, args.flight)))
        return
    print(f"# {platform.processor() or platform.machine()}, {platform.python_version()}")
    print("| " + " | ".join(c.replace("_", " ") for c in COLUMNS) + " |")
    print("|" + "---|" * len(COLUMNS))
    for name in args.only or budgets:
        for seed in range(args.seeds):
            cmd = [sys.executable, __file__, "--one", name, "--seed", str(seed), *["--flight"] * args.flight,
                   "--budget", *[f"{k}={v}" for k, v in budgets.items()]]  # fmt: skip
            row = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
            print("| " + " | ".join(str(row[c]) for c in COLUMNS) + " |", flush=True)


if __name__ == "__main__":
    main()
