"""Can a peer improve our route? Warm-start PyVRP and OR-Tools from our solver's best route and let each
search for the budget: a shorter peer route shows headroom in our search, none is evidence (not proof)
that our route is a local optimum for the peers' neighbourhoods too. Needs the `peers` extra. Usage:
    python bench/peers_polish.py [--instances line200 ...] [--ours-budget 10] [--budget 60] [--cap 4]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pyvrp import Activity, ActivityType, Route, Solution, solve

from bench.peers_instance import PeerRoute, comparable
from bench.peers_ortools import Model, search_parameters
from bench.peers_pyvrp import WallClock, extract, params, problem
from planner import Instance, Weights, evaluate
from planner.search import Stop
from planner.solve import solve as solve_ours


def pyvrp_polish(instance: Instance, nodes: list[int], budget_s: float) -> PeerRoute | None:
    """PyVRP started from our route (node numbers, hangar first and last). Our last landing becomes the
    dummy end, i.e. the nearest hangar, which is never longer."""
    n, m = instance.num_towers, instance.num_hangars
    data = problem(instance)
    inner = [
        Activity(ActivityType.DEPOT, v - n) if v >= n else Activity(ActivityType.CLIENT, v)
        for v in nodes[1:-1]
    ]
    start, end = Activity(ActivityType.DEPOT, nodes[0] - n), Activity(ActivityType.DEPOT, m)
    init = Solution(data, [Route(data, [start, *inner, end], 0)])
    result = solve(data, WallClock(budget_s), 0, False, False, params(instance), init)
    return extract(instance, result.best)


def ortools_polish(instance: Instance, nodes: list[int], budget_s: float) -> PeerRoute | None:
    """OR-Tools started from our route: each swap at hangar h takes the next unused reload copy of h."""
    n = instance.num_towers
    model = Model(instance)
    used: dict[int, int] = {}
    path: list[int] = []
    for v in nodes[1:]:
        if v < n:
            path.append(v + 1)
            continue
        h = v - n
        k = used.get(h, 0)
        if k >= model.copies:
            raise ValueError(f"our route swaps at hangar {instance.hangar_ids[h]} more than {k} times")
        used[h] = k + 1
        path.append(n + 1 + h * model.copies + k)
    params = search_parameters(budget_s)
    model.routing.CloseModelWithParameters(params)
    init = model.routing.ReadAssignmentFromRoutes([path], True)
    if init is None:
        raise ValueError("OR-Tools rejects our route as a start")
    return model.extract(model.routing.SolveFromAssignmentWithParameters(init, params))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--instances", nargs="*", default=["paper20", "line200", "line499", "corridor1000"])
    parser.add_argument("--ours-budget", type=float, default=10.0)
    parser.add_argument("--budget", type=float, default=60.0, help="seconds for each peer's polish")
    parser.add_argument("--cap", type=int, default=4)
    args = parser.parse_args()
    print("| instance | ours m | PyVRP from ours m | OR-Tools from ours m |\n|---|---|---|---|", flush=True)
    for name in args.instances:
        inst = comparable(name, args.cap)
        ours = solve_ours(inst, Weights(1.0, 0.0), Stop(time_limit_s=args.ours_budget), seed=0).evaluation
        nodes = [inst.node_index()[v] for v in ours.route]
        found = (pyvrp_polish(inst, nodes, args.budget), ortools_polish(inst, nodes, args.budget))
        cells = ["no route" if f is None else f"{evaluate(inst, f.route).distance_m:.1f}" for f in found]
        print(f"| {name} | {ours.distance_m:.1f} | {cells[0]} | {cells[1]} |", flush=True)


if __name__ == "__main__":
    main()
