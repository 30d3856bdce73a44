"""Our solver against the paper's algorithms at equal wall time on paper20, at every (alpha, beta) of the
paper's Table 5, several seeds each; prints Markdown for bench/README.md.

Every algorithm runs for the same time per run (the baselines without the paper's iteration caps, so that
they use all of it), after a warm-up that loads the compiled kernels. The paper's printed Table 5 route is
scored with our evaluator at the same weights for reference. With --evaluations N every run stops after N
objective evaluations instead (a decoded order, or one of our local-search moves). Usage:
    python bench/compare_paper.py [--time-limit 2 | --evaluations N] [--seeds 3]
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import Weights, evaluate, read_instance
from planner.baselines.compare import DEFAULT_SOLVERS, Summary, compare
from planner.search import Stop

ROOT = Path(__file__).resolve().parents[1]
PAPER20 = ROOT / "planner" / "instances" / "paper20.json"


def paper_tables() -> dict[str, object]:
    """The paper's tables from the nearest `shared/data` above the repository."""
    for parent in Path(__file__).resolve().parents:
        path = parent / "shared" / "data" / "paper_tables.json"
        if path.is_file():
            return dict(json.loads(path.read_text()))
    raise SystemExit("shared/data/paper_tables.json not found above the repository")


def machine() -> str:
    model = next(
        (line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
         if line.startswith("model name")),
        platform.processor() or platform.machine(),
    )  # fmt: skip
    return f"{os.cpu_count()} cores (nproc), {model}, Python {platform.python_version()}"


def cell(s: Summary) -> str:
    """'mean (best–worst)', and the share of feasible runs when some were not."""
    text = f"{s.mean_objective:.5f} ({s.best_objective:.5f}–{s.worst_objective:.5f})"
    if s.feasible_runs < len(s.runs):
        text += f" {s.feasible_runs}/{len(s.runs)} feasible"
    return text


def main() -> None:
    raw = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=raw)
    parser.add_argument("--time-limit", type=float, default=2.0, help="seconds per run (default 2)")
    parser.add_argument("--evaluations", type=int, help="stop each run after N evaluations, not on time")
    parser.add_argument("--seeds", type=int, default=3, help="runs per algorithm and weight (default 3)")
    args = parser.parse_args()
    inst = read_instance(PAPER20)
    rows = paper_tables()["table5_routes"]
    assert isinstance(rows, list)
    if args.evaluations:
        stop = Stop(time_limit_s=None, max_evaluations=args.evaluations)
        budget, flag = f"{args.evaluations:,} evaluations", f"--evaluations {args.evaluations}"
    else:
        stop = Stop(time_limit_s=args.time_limit)
        budget, flag = f"{args.time_limit:g} s", f"--time-limit {args.time_limit:g}"
    seeds = range(args.seeds)
    names = list(DEFAULT_SOLVERS)
    print(f"Command: `python bench/compare_paper.py {flag} --seeds {args.seeds}`  ")
    print(f"Machine: {machine()}  ")
    print(f"Date: {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC\n")
    print(f"Objective f (lower is better): mean over seeds (best–worst); {budget} per run.\n")
    print("| alpha | beta | paper's route | " + " | ".join(names) + " |")
    print("|---" * (3 + len(names)) + "|")
    wins = []
    runs: dict[str, list[int]] = {n: [] for n in names}
    for row in rows:
        w = Weights(row["alpha"], row["beta"])
        paper = evaluate(inst, row["route"], w)
        paper_text = f"{paper.objective:.5f}" + ("" if paper.feasible else " (infeasible)")
        summaries = compare(inst, w, names, stop, seeds)
        ours = summaries[0]
        for s in summaries:
            runs[s.solver] += [r.evaluations for r in s.runs]
        print(f"| {w.alpha:g} | {w.beta:g} | {paper_text} | " + " | ".join(cell(s) for s in summaries) + " |")
        others = summaries[1:]
        wins.append(
            (
                w,
                all(ours.best_objective <= s.best_objective + 1e-12 for s in others),
                all(ours.mean_objective <= s.mean_objective + 1e-12 for s in others),
                all(ours.worst_objective <= s.best_objective + 1e-12 for s in others),
                min(others, key=lambda s: s.best_objective).solver,
            )
        )
        sys.stdout.flush()
    print("\n| alpha | beta | ours best <= every best | ours mean <= every mean | ours worst <= every best "
          "| strongest baseline |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for w, best, mean, worst, rival in wins:
        yes = {True: "yes", False: "**no**"}
        print(f"| {w.alpha:g} | {w.beta:g} | {yes[best]} | {yes[mean]} | {yes[worst]} | {rival} |")
    print("\nEvaluations per run (mean over weights and seeds; ours counts its local-search moves):\n")
    print("| " + " | ".join(names) + " |")
    print("|---" * len(names) + "|")
    print("| " + " | ".join(f"{statistics.fmean(runs[n]):,.0f}" for n in names) + " |")


if __name__ == "__main__":
    main()
