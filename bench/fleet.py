"""Multi-UAV: our fleet solver (`planner.fleet.solve.solve_fleet`) against OR-Tools routing
(`bench.fleet_ortools`) at equal wall time, M = 1..5 vehicles; both solvers' schedules are judged by
`planner.fleet.check`, never by their own figures.

The fleet: vehicles spread along the line's hangars (vehicle k of M at hangar (2k + 1) m // 2M), 2 min
on the pad between sorties, and one of two kinds of docks (`--docks`):
- open: no recharge (a landed pack is charged at once), M spare packs and M pads at every hangar, so
  that packs and pads never bind. OR-Tools models neither; here its relaxation is exact and the check
  judges both solvers by the same rules.
- real: 2 spare packs, a recharge of 1 h, 1 pad (more where vehicles start). Our solver alone: OR-Tools
  cannot model packs nor pads, so it is skipped there.
Model building (and our numba JIT load, one short solve first) is done before each clock starts. Our
solver's half imports lazily, so that the OR-Tools half runs on its own. Needs the `peers` extra for
OR-Tools. Usage:
    python bench/fleet.py [--instances line499 corridor2000] [--vehicles 1 2 3 4 5] [--budget 30]
                          [--solvers ours ortools] [--docks open real] [--ortools-factor 1]
                          [--at-end] [--json FILE]
    python bench/fleet.py --render FILE   # the tables of a finished run
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.instances import build
from planner import Instance, parse_instance
from planner.fleet import Fleet, FleetSchedule, check
from planner.search import Stop

DOCKS = ("open", "real")
INSTANCES = ("line499", "corridor2000")
VEHICLES = (1, 2, 3, 4, 5)
BUDGET_S = 30.0
SOLVERS = ("ours", "ortools")


def fleet_of(instance: Instance, vehicles: int, docks: str = "open", at_end: bool = False) -> Fleet:
    """The benchmark fleet: `vehicles` spread along the hangars, 2 min on the pad between sorties, and
    docks "open" (packs and pads never bind: no recharge, so a landed pack is charged at once and a
    vehicle always finds one, M spare packs besides and M pads; OR-Tools' relaxation is exact) or "real"
    (2 spare packs, 1 h recharge, 1 pad). `at_end`: vehicle k at hangar k m // M, the first at the line's
    end (hangar 0, the instance's own start)."""
    m = instance.num_hangars
    starts = tuple((2 * k + (0 if at_end else 1)) * m // (2 * vehicles) for k in range(vehicles))
    if docks == "open":
        return Fleet.uniform(
            instance, starts, battery_sets=vehicles, recharge_s=0.0, pads=vehicles, swap_s=120.0
        )
    return Fleet.uniform(instance, starts, battery_sets=2, recharge_s=3600.0, pads=1, swap_s=120.0)


Run = tuple[FleetSchedule | None, float | None, dict[str, Any]]


def ours(instance: Instance, fleet: Fleet, budget_s: float) -> Run:
    from planner.fleet.solve import solve_fleet  # imported when run, so that OR-Tools runs on its own

    solve_fleet(instance, fleet, stop=Stop(time_limit_s=None, max_iterations=1))  # numba JIT load
    result = solve_fleet(instance, fleet, stop=Stop(time_limit_s=budget_s), seed=0)
    return result.schedule, result.first_feasible_s, {"search_s": round(result.search_s, 2)}


def ortools(instance: Instance, fleet: Fleet, budget_s: float) -> Run:
    from bench.fleet_ortools import FIRST_SOLUTION, FleetModel

    model = FleetModel(instance, fleet)
    result = model.solve(budget_s)
    extra = {"search_s": round(result.runtime_s, 2), "reload_nodes": result.reload_nodes,
             "first_solution": FIRST_SOLUTION}  # fmt: skip
    return result.schedule, result.first_feasible_s, extra


def cell(
    instance: Instance, vehicles: int, solver: str, budget_s: float, docks: str, at_end: bool = False
) -> dict[str, Any]:
    """One instance, fleet size, docks and solver: its schedule as the checker sees it."""
    fleet = fleet_of(instance, vehicles, docks, at_end)
    run = ours if solver == "ours" else ortools
    began = time.perf_counter()
    schedule, first, extra = run(instance, fleet, budget_s)
    row: dict[str, Any] = {
        "instance": instance.name,
        "vehicles": vehicles,
        "docks": docks,
        "starts": list(fleet.starts),
        "solver": solver,
        "budget_s": budget_s,
        "wall_s": round(time.perf_counter() - began, 2),
        "first_feasible_s": first,
        **extra,
    }
    if schedule is None:
        return {**row, "makespan_h": None, "distance_km": None, "violations": None}
    violations = check(instance, fleet, schedule)
    return {
        **row,
        "makespan_h": schedule.makespan_s / 3600,
        "distance_km": schedule.distance_m / 1000,
        "sorties": len(schedule.sorties),
        "violations": len(violations),
        "first_violations": violations[:3],
    }


def render(rows: list[dict[str, Any]]) -> str:
    """One table per kind of docks, in the order the rows came."""
    tables = []
    for docks in dict.fromkeys(r.get("docks", "real") for r in rows):
        lines = [
            f"docks: {docks}",
            "",
            "| instance | M | solver | makespan h | distance km | first feasible s | budget s | check ok |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            if r.get("docks", "real") != docks:
                continue
            if r["violations"] is None:
                figures, verdict = "— | —", "no schedule"
            else:
                figures = f"{r['makespan_h']:.2f} | {r['distance_km']:.1f}"
                verdict = "yes" if r["violations"] == 0 else f"no: {r['violations']} violations"
            first = "—" if r["first_feasible_s"] is None else f"{r['first_feasible_s']:.2f}"
            lines.append(
                f"| {r['instance']} | {r['vehicles']}{' (H0)' if r.get('starts', [1])[0] == 0 else ''} | "
                f"{r['solver']} | {figures} | {first} | "
                f"{r['budget_s']:g} | {verdict} |"
            )
        tables.append("\n".join(lines))
    return "\n\n".join(tables)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", nargs="+", default=list(INSTANCES))
    parser.add_argument("--vehicles", nargs="+", type=int, default=list(VEHICLES))
    parser.add_argument("--budget", type=float, default=BUDGET_S)
    parser.add_argument("--solvers", nargs="+", choices=SOLVERS, default=list(SOLVERS))
    parser.add_argument("--docks", nargs="+", choices=DOCKS, default=["open"])
    parser.add_argument(
        "--ortools-factor", type=float, default=1.0, help="OR-Tools' budget as a multiple of ours"
    )
    parser.add_argument(
        "--at-end", action="store_true", help="the first vehicle at hangar 0, the rest k m // M"
    )
    parser.add_argument("--json", type=Path, help="append each cell as a JSON line")
    parser.add_argument("--render", type=Path, help="print the table of a finished run and stop")
    args = parser.parse_args()
    if args.render:
        print(render([json.loads(line) for line in args.render.read_text().splitlines() if line]))
        return
    rows = []
    for name in args.instances:
        instance = parse_instance(build(name))
        for docks, vehicles, solver in itertools.product(args.docks, args.vehicles, args.solvers):
            if solver == "ortools" and docks != "open":
                continue  # OR-Tools models no packs nor pads: only where they never bind
            budget = args.budget * (args.ortools_factor if solver == "ortools" else 1.0)
            row = cell(instance, vehicles, solver, budget, docks, args.at_end)
            rows.append(row)
            print(json.dumps(row), flush=True)
            if args.json:
                with args.json.open("a") as fh:
                    fh.write(json.dumps(row) + "\n")
    print(render(rows))


if __name__ == "__main__":
    main()
