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

from ortools.constraint_solver import pywrapcp, routing_enums_pb2
from pyvrp import Activity, ActivityType, PenaltyParams, Route, Solution, SolveParams, solve

from bench.peers_instance import centimetres, comparable, route_ids
from bench.peers_ortools import Model
from bench.peers_pyvrp import WallClock, problem
from planner import Instance, Weights, evaluate
from planner.search import Stop
from planner.solve import solve as solve_ours


def pyvrp_polish(instance: Instance, nodes: list[int], budget_s: float) -> float | None:
    """PyVRP from our route (node numbers, hangar first and last): re-scored distance, or None."""
    n, m = instance.num_towers, instance.num_hangars
    data = problem(instance)
    acts = [
        Activity(ActivityType.DEPOT, v - n) if v >= n else Activity(ActivityType.CLIENT, v)
        for v in nodes[1:-1]
    ]
    start = Activity(ActivityType.DEPOT, nodes[0] - n)
    end = Activity(ActivityType.DEPOT, m)
    # our last landing becomes the dummy end (nearest hangar), at most as long as our landing
    init = Solution(data, [Route(data, [start, *acts, end], 0)])
    params = SolveParams(penalty=PenaltyParams(max_penalty=2.0 * float(centimetres(instance).max())))
    best = solve(data, WallClock(budget_s), 0, False, False, params, init).best
    if not best.is_feasible():
        return None
    visited: list[int] = []
    for activity in best.routes()[0].schedule():
        if activity.is_depot():
            if activity.idx < m:
                visited.append(n + activity.idx)
        else:
            visited.append(activity.idx)
    return evaluate(instance, route_ids(instance, visited, ends_open=True)).distance_m


def ortools_polish(instance: Instance, nodes: list[int], budget_s: float) -> float | None:
    """OR-Tools from our route: each swap at hangar h takes the next unused reload copy of h."""
    n = instance.num_towers
    model = Model(instance)
    used: dict[int, int] = {}
    path: list[int] = []
    for v in nodes[1:]:
        if v < n:
            path.append(v + 1)
        else:
            h = v - n
            k = used.get(h, 0)
            if k >= model.copies:
                raise ValueError(f"our route swaps at hangar {instance.hangar_ids[h]} more than {k} times")
            used[h] = k + 1
            path.append(n + 1 + h * model.copies + k)
    routing, manager = model.routing, model.manager
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(round(budget_s * 1000))
    routing.CloseModelWithParameters(params)
    init = routing.ReadAssignmentFromRoutes([path], True)
    if init is None:
        raise ValueError("OR-Tools rejects our route as a start")
    solution = routing.SolveFromAssignmentWithParameters(init, params)
    if solution is None:
        return None
    visited: list[int] = []
    index = routing.Start(0)
    while not routing.IsEnd(index):
        visited.append(int(model.nodes[manager.IndexToNode(index)]))
        index = solution.Value(routing.NextVar(index))
    return evaluate(instance, route_ids(instance, visited, ends_open=True)).distance_m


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
        pv = pyvrp_polish(inst, nodes, args.budget)
        ot = ortools_polish(inst, nodes, args.budget)
        cells = ["no route" if d is None else f"{d:.1f}" for d in (pv, ot)]
        print(f"| {name} | {ours.distance_m:.1f} | {cells[0]} | {cells[1]} |", flush=True)


if __name__ == "__main__":
    main()
