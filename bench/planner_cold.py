"""Cold against warm start of `towerpatrol plan`: the kernels' compile time, and plan quality and the
overshoot of the time limit at 1, 2 and 5 s, each run a fresh command.

"Cold" runs with an empty numba cache (`NUMBA_CACHE_DIR` a new directory, as on a fresh clone that
was never warmed); "warm" with the cache that `towerpatrol warmup` filled. Usage:
    python bench/planner_cold.py [--seeds 3] [--limits 1 2 5]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER20 = ROOT / "planner" / "instances" / "paper20.json"
TOWERPATROL = Path(sys.executable).with_name("towerpatrol")


def compile_s(cache: str) -> float:
    """Seconds `ensure_compiled` takes with this cache directory."""
    code = "from planner.warmup import ensure_compiled; print(ensure_compiled())"
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    return float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                check=True).stdout.split()[-1])  # fmt: skip


def plan(cache: str, limit: float, seed: int) -> dict[str, float]:
    """One `towerpatrol plan` command: its wall time, the plan's own clocks and distance."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    cmd = [str(TOWERPATROL), "plan", str(PAPER20), "--time-limit", str(limit), "--seed", str(seed), "--json"]
    began = time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - began
    result = json.loads(out.stdout)
    return {"wall_s": wall, "runtime_s": result["runtime_s"], "search_s": result["search_s"],
            "distance_m": result["distance_m"], "iterations": result["iterations"]}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--limits", type=float, nargs="*", default=[1.0, 2.0, 5.0])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as warm:
        cold_compile = compile_s(warm)
        warm_compile = compile_s(warm)
        print(f"kernel load: cold (compile) {cold_compile:.1f} s, warm (from cache) {warm_compile:.1f} s")
        print(
            "| start | limit s | seed | command wall s | planning s (runtime_s) | search s | iterations "
            "| distance m | overshoot of the limit s (wall, planning) |"
        )
        print("|---|---|---|---|---|---|---|---|---|")
        for limit in args.limits:
            for seed in range(args.seeds):
                for start in ("cold", "warm"):
                    with tempfile.TemporaryDirectory() as cold:
                        r = plan(cold if start == "cold" else warm, limit, seed)
                    print(
                        f"| {start} | {limit:g} | {seed} | {r['wall_s']:.2f} | {r['runtime_s']:.3f} | "
                        f"{r['search_s']:.3f} | {r['iterations']} | {r['distance_m']:.1f} | "
                        f"{r['wall_s'] - limit:.2f}, {r['runtime_s'] - limit:.3f} |",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
