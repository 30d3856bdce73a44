"""Do the seeds agree? paper20 at low alpha (the risk term dominates), stopped by a time limit and by
an iteration count, side by side in one run: a count budget gives results that do not depend on how
busy the machine is. Usage: python bench/planner_seeds.py [--seeds 6] [--time-limit 2] [--iterations 1000]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import Weights, read_instance
from planner.search import Stop
from planner.solve import solve
from planner.warmup import ensure_compiled

PAPER20 = Path(__file__).resolve().parents[1] / "planner" / "instances" / "paper20.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=6)
    parser.add_argument("--time-limit", type=float, default=2.0)
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--alphas", type=float, nargs="*", default=[0.1, 0.2])
    args = parser.parse_args()
    ensure_compiled()
    inst = read_instance(PAPER20)
    stops = {
        f"{args.time_limit:g} s": Stop(time_limit_s=args.time_limit),
        f"{args.iterations} iterations": Stop(time_limit_s=None, max_iterations=args.iterations),
    }
    print("| alpha | beta | stop | objectives over the seeds | distinct | iterations (min–max) |")
    print("|---|---|---|---|---|---|")
    for alpha in args.alphas:
        w = Weights(alpha, 1.0 - alpha)
        for label, stop in stops.items():
            runs = [solve(inst, w, stop, seed=seed) for seed in range(args.seeds)]
            objectives = [round(r.evaluation.objective, 6) for r in runs if r.evaluation is not None]
            iterations = [r.iterations for r in runs]
            print(
                f"| {alpha:g} | {1 - alpha:g} | {label} | {', '.join(map(str, objectives))} | "
                f"{len(set(objectives))} | {min(iterations)}–{max(iterations)} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
