"""Our solver against PyVRP and OR-Tools routing on the variant all three express (see
`bench.peers_instance`), at equal wall-time budgets; every route is re-scored by our evaluator.

Model building (and our numba JIT load) is done before each clock starts; each solver's own set-up
inside its solve call (PyVRP's neighbourhoods and initial search, OR-Tools' first solution, our
initial population) counts. Needs the `peers` extra. Usage:
    python bench/peers.py [--instances paper20 line200 ...] [--budgets 1 10 60] [--seeds 1] [--json FILE]
    python bench/peers.py --render FILE   # the table of a finished run
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.peers_instance import PeerRoute, comparable
from bench.peers_ortools import Model as OrToolsModel
from bench.peers_pyvrp import problem, pyvrp_route
from planner import Instance, Weights, evaluate
from planner.evaluate import Evaluation
from planner.search import Stop
from planner.solve import solve

INSTANCES = ("paper20", "line200", "line499", "corridor1000")
BUDGETS = (1.0, 10.0, 60.0)
DISTANCE = Weights(alpha=1.0, beta=0.0)


def scored(instance: Instance, solver: str, found: PeerRoute | list[str] | None) -> Evaluation | None:
    """Our evaluator's verdict on a solver's route; an infeasible route is a bug, not a result."""
    if found is None:
        return None
    ev = evaluate(instance, found.route if isinstance(found, PeerRoute) else found, DISTANCE)
    if not ev.feasible:
        raise AssertionError(f"{solver} route on {instance.name} is infeasible: {'; '.join(ev.violations)}")
    return ev


def max_landings(ev: Evaluation | None) -> int:
    """Most battery swaps at one hangar (landings followed by another sortie)."""
    if ev is None or len(ev.sorties) < 2:
        return 0
    return max(Counter(s.to_hangar for s in ev.sorties[:-1]).values())


def cell(instance: Instance, budget: float, seed: int) -> dict[str, Any]:
    """One instance, budget and seed: the three solvers back to back."""
    row: dict[str, Any] = {
        "instance": instance.name,
        "towers": instance.num_towers,
        "hangars": instance.num_hangars,
        "cap": instance.uav.max_towers_per_sortie,
        "budget_s": budget,
        "seed": seed,
    }
    t = time.perf_counter()
    ours = solve(instance, DISTANCE, Stop(time_limit_s=budget), seed=seed)
    row["ours_wall_s"] = time.perf_counter() - t
    row["ours_iterations"] = ours.iterations
    evs = {"ours": scored(instance, "ours", list(ours.evaluation.route))}

    t = time.perf_counter()
    data = problem(instance)
    row["pyvrp_setup_s"] = time.perf_counter() - t
    t = time.perf_counter()
    evs["pyvrp"] = scored(instance, "PyVRP", pyvrp_route(instance, budget, seed, data))
    row["pyvrp_wall_s"] = time.perf_counter() - t

    t = time.perf_counter()
    model = OrToolsModel(instance)
    row["ortools_setup_s"] = time.perf_counter() - t
    row["ortools_copies"] = model.copies
    t = time.perf_counter()
    evs["ortools"] = scored(instance, "OR-Tools", model.route(budget))
    row["ortools_wall_s"] = time.perf_counter() - t

    for name, ev in evs.items():
        row[f"{name}_m"] = None if ev is None else ev.distance_m
        row[f"{name}_sorties"] = None if ev is None else len(ev.sorties)
        row[f"{name}_max_landings"] = max_landings(ev)
    for peer in ("pyvrp", "ortools"):
        theirs = row[f"{peer}_m"]
        row[f"ours_over_{peer}"] = None if theirs is None else row["ours_m"] / theirs
    return row


def fmt(value: float | None, digits: int) -> str:
    return "no route" if value is None else f"{value:.{digits}f}"


def verdict(row: dict[str, Any]) -> str:
    """Who is shortest: ours, a peer, or a tie (within a millimetre over the whole route)."""
    dists = {k: row[f"{k}_m"] for k in ("ours", "pyvrp", "ortools") if row[f"{k}_m"] is not None}
    best = min(dists.values())
    winners = [LABELS[k] for k, v in dists.items() if v <= best + 1e-3]
    return winners[0] if len(winners) == 1 else "tie: " + ", ".join(winners)


LABELS = {"ours": "ours", "pyvrp": "PyVRP", "ortools": "OR-Tools"}
HEADER = (
    "| instance | budget s | seed | ours m | PyVRP m | OR-Tools m | ours/PyVRP | ours/OR-Tools | shortest "
    "| wall s ours / PyVRP / OR-Tools |\n|---|---|---|---|---|---|---|---|---|---|"
)


def markdown_row(r: dict[str, Any]) -> str:
    walls = " / ".join(f"{r[f'{k}_wall_s']:.1f}" for k in ("ours", "pyvrp", "ortools"))
    return (
        f"| {r['instance']} | {r['budget_s']:g} | {r['seed']} | {fmt(r['ours_m'], 1)} | "
        f"{fmt(r['pyvrp_m'], 1)} | {fmt(r['ortools_m'], 1)} | {fmt(r['ours_over_pyvrp'], 4)} | "
        f"{fmt(r['ours_over_ortools'], 4)} | {verdict(r)} | {walls} |"
    )


def render(path: Path) -> None:
    """Print the cells of a finished run from its JSON lines, then the worst ratio per instance and budget."""
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    print(HEADER)
    for row in rows:
        print(markdown_row(row))
    print("\n| instance | towers | budget s | seeds | worst ours/PyVRP | worst ours/OR-Tools |")
    print("|---|---|---|---|---|---|")
    groups: dict[tuple[str, float], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["instance"], row["budget_s"]), []).append(row)
    for (name, budget), cells in groups.items():
        worst = [
            max((c[f"ours_over_{p}"] for c in cells if c[f"ours_over_{p}"] is not None), default=None)
            for p in ("pyvrp", "ortools")
        ]
        print(
            f"| {name} | {cells[0]['towers']} | {budget:g} | {len(cells)} | {fmt(worst[0], 4)} | "
            f"{fmt(worst[1], 4)} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--instances", nargs="*", default=list(INSTANCES))
    parser.add_argument("--budgets", nargs="*", type=float, default=list(BUDGETS))
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--cap", type=int, default=4, help="max towers per sortie (default 4)")
    parser.add_argument("--json", type=Path, help="also write every cell as one JSON line here")
    parser.add_argument("--render", type=Path, help="only print the table of the JSON lines in this file")
    args = parser.parse_args()
    if args.render:
        render(args.render)
        return
    out = args.json.open("w") if args.json else None
    print(f"# {platform.machine()}, Python {platform.python_version()}, cap {args.cap} towers per sortie")
    print(HEADER, flush=True)
    for name in args.instances:
        instance = comparable(name, args.cap)
        solve(instance, DISTANCE, Stop(time_limit_s=None, max_iterations=1))  # numba JIT load, untimed
        for budget in args.budgets:
            for seed in range(args.seeds):
                row = cell(instance, budget, seed)
                print(markdown_row(row), flush=True)
                if out is not None:
                    out.write(json.dumps(row) + "\n")
                    out.flush()
    if out is not None:
        out.close()


if __name__ == "__main__":
    main()
