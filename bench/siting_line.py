"""Hangar siting on the real Santivañez–Palca 230 kV line (499 towers, © OpenStreetMap contributors, ODbL)
with the paper's UAV: for each k, towers out of reach and what the plan costs; then the fewest hangars that
serve every tower. Tower risks are SYNTHETIC: a model trained on the synthetic decision table scores
synthetic factor values drawn for each tower (planner/risk/synthetic.py).

Usage:
    python bench/siting_line.py [--line PATH] [--time-limit 5] [--max-k 20] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import Weights
from planner.risk import train
from planner.risk.factors import matrix
from planner.risk.synthetic import PAPER_ABNORMAL, PAPER_RECORDS, synthetic_records
from planner.siting import LayoutResult, SitingProblem, compare, plan_layout, sites_needed
from planner.siting.compare import solver_planner
from planner.siting.io import parse_line_csv

LINE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "lines" / "santivanez_palca_230kv.csv"


def synthetic_risk(n: int, seed: int = 1) -> np.ndarray:
    """P_H per tower from the synthetic model on synthetic factors (labelled synthetic in every output)."""
    model = train(synthetic_records(seed=0))
    towers = synthetic_records(n, round(n * PAPER_ABNORMAL / PAPER_RECORDS), seed=seed, with_state=False)
    return model.p_high(matrix(towers))


def load(path: Path) -> SitingProblem:
    text = path.read_text(encoding="utf-8")
    problem = parse_line_csv(text, name="santivanez_palca_230kv", default_risk=0.5)
    return replace(problem, risk=synthetic_risk(problem.num_towers))


def row(r: LayoutResult) -> str:
    d = r.to_dict()
    km = "-" if d["distance_m"] is None else f"{d['distance_m'] / 1000:.1f}"
    deps = max(d["departures"].values(), default=0)
    feasible = "-" if d["feasible"] is None else "yes" if d["feasible"] else "no"
    failed = len(d["planner_failures"])
    return (
        f"| {d['k']} | {d['method']} | {len(d['towers_out_of_reach'])} | {d['towers_planned']} | "
        f"{len(d['islands'])}{f' ({failed} unplanned)' if failed else ''} | {km} | {d['sorties'] or '-'} | "
        f"{d['hangars_used']} | {deps} | {feasible} | {'yes' if d['serves_all'] else 'no'} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--line", type=Path, default=LINE)
    ap.add_argument("--time-limit", type=float, default=5.0, help="planner seconds per island")
    ap.add_argument("--max-k", type=int, default=20, help="k-means beyond 6 until every tower is served")
    ap.add_argument("--json", type=Path, help="also write every layout as JSON here")
    args = ap.parse_args()
    if not args.line.is_file():
        ap.error(f"line CSV not found: {args.line}")
    problem = load(args.line)
    planner = solver_planner(Weights(), time_limit_s=args.time_limit, seed=0)
    results = compare(problem, list(range(2, 7)), planner)
    k = 7
    while not results[-1].serves_all and k <= args.max_k:
        results += compare(problem, [k], planner)
        k += 1
    results.append(plan_layout(problem, sites_needed(problem), planner))
    u = problem.uav
    print(
        f"{problem.num_towers} towers; UAV {u.cruise_speed_mps:g} m/s, {u.endurance_s / 60:g} min, reserve "
        f"{u.reserve_fraction:.0%}, {problem.inspect_s[0] / 60:g} min per tower; departures unlimited; "
        f"risk SYNTHETIC; planner {args.time_limit:g} s per island, distance objective"
    )
    print(
        "| k | method | towers out of reach | towers planned | islands | plan km | sorties | hangars used "
        "| max departures of a hangar | plans feasible | serves every tower |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        print(row(r))
    if args.json:
        args.json.write_text(json.dumps([r.to_dict() for r in results], indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
