"""Multi-UAV: our fleet solver (`planner.fleet.solve.solve_fleet`) against OR-Tools routing
(`bench.fleet_ortools`) at equal wall time, M = 1..5 vehicles; both solvers' schedules are judged by
`planner.fleet.check`, never by their own figures.

The fleet: vehicles spread along the line's hangars (vehicle k of M at hangar (2k + 1) m // 2M), every
hangar with 2 spare packs, a recharge of 1 h, 1 pad (more where vehicles start) and 2 min on the pad
between sorties. OR-Tools models neither packs nor pads: its sorties fly back to back and the check
says whether that keeps them. Model building (and our numba JIT load, one short solve first) is done
before each clock starts. Our solver's half imports lazily, so that the OR-Tools half runs on its own.
Needs the `peers` extra for OR-Tools. Usage:
    python bench/fleet.py [--instances line499 corridor2000] [--vehicles 1 2 3 4 5] [--budget 30]
                          [--solvers ours ortools] [--json FILE]
    python bench/fleet.py --render FILE   # the table of a finished run
"""

from __future__ import annotations

import argparse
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

INSTANCES = ("line499", "corridor2000")
VEHICLES = (1, 2, 3, 4, 5)
BUDGET_S = 30.0
SOLVERS = ("ours", "ortools")


def fleet_of(instance: Instance, vehicles: int) -> Fleet:
    """The benchmark fleet: `vehicles` spread along the hangars, 2 spare packs, 1 h recharge, 1 pad."""
    m = instance.num_hangars
    starts = tuple((2 * k + 1) * m // (2 * vehicles) for k in range(vehicles))
    return Fleet.uniform(instance, starts, battery_sets=2, recharge_s=3600.0, pads=1, swap_s=120.0)


def ours(instance: Instance, fleet: Fleet, budget_s: float) -> tuple[FleetSchedule | None, float | None]:
    from planner.fleet.solve import solve_fleet  # the other branch's heuristic, imported when run

    solve_fleet(instance, fleet, stop=Stop(time_limit_s=None, max_iterations=1))  # numba JIT load
    result = solve_fleet(instance, fleet, stop=Stop(time_limit_s=budget_s), seed=0)
    return result.schedule, result.first_feasible_s


def ortools(instance: Instance, fleet: Fleet, budget_s: float) -> tuple[FleetSchedule | None, float | None]:
    from bench.fleet_ortools import FleetModel

    result = FleetModel(instance, fleet).solve(budget_s)
    return result.schedule, result.first_feasible_s


def cell(instance: Instance, vehicles: int, solver: str, budget_s: float) -> dict[str, Any]:
    """One instance, fleet size and solver: its schedule as the checker sees it."""
    fleet = fleet_of(instance, vehicles)
    run = ours if solver == "ours" else ortools
    began = time.perf_counter()
    schedule, first = run(instance, fleet, budget_s)
    row: dict[str, Any] = {
        "instance": instance.name,
        "vehicles": vehicles,
        "solver": solver,
        "budget_s": budget_s,
        "wall_s": round(time.perf_counter() - began, 2),
        "first_feasible_s": first,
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
    lines = [
        "| instance | M | solver | makespan h | distance km | first feasible s | budget s | check |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["violations"] is None:
            figures, verdict = "— | —", "no schedule"
        else:
            figures = f"{r['makespan_h']:.2f} | {r['distance_km']:.1f}"
            verdict = "ok" if r["violations"] == 0 else f"{r['violations']} violations"
        first = "—" if r["first_feasible_s"] is None else f"{r['first_feasible_s']:.2f}"
        lines.append(
            f"| {r['instance']} | {r['vehicles']} | {r['solver']} | {figures} | {first} | "
            f"{r['budget_s']:g} | {verdict} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", nargs="+", default=list(INSTANCES))
    parser.add_argument("--vehicles", nargs="+", type=int, default=list(VEHICLES))
    parser.add_argument("--budget", type=float, default=BUDGET_S)
    parser.add_argument("--solvers", nargs="+", choices=SOLVERS, default=list(SOLVERS))
    parser.add_argument("--json", type=Path, help="append each cell as a JSON line")
    parser.add_argument("--render", type=Path, help="print the table of a finished run and stop")
    args = parser.parse_args()
    if args.render:
        print(render([json.loads(line) for line in args.render.read_text().splitlines() if line]))
        return
    rows = []
    for name in args.instances:
        instance = parse_instance(build(name))
        for vehicles in args.vehicles:
            for solver in args.solvers:
                row = cell(instance, vehicles, solver, args.budget)
                rows.append(row)
                print(json.dumps(row), flush=True)
                if args.json:
                    with args.json.open("a") as fh:
                        fh.write(json.dumps(row) + "\n")
    print(render(rows))


if __name__ == "__main__":
    main()
