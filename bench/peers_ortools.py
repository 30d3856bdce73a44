"""OR-Tools routing as a peer: one vehicle, battery swaps as optional duplicate hangar nodes.

Nodes: 0 the start hangar, 1..n the towers, then `copies` optional reload nodes per hangar, then a
dummy end node (zero from a hangar, a tower's nearest-hangar distance from a tower: land anywhere).
A "load" dimension counts the towers of the current sortie (capacity = the cap); a reload node has
transit -cap and a slack in [0, cap], which lets the load drop back to zero there (the classic
reload pattern of OR-Tools' cvrp_reload example). Arcs from a hangar node to another hangar node are
removed: an empty sortie never shortens a route (triangle inequality), our split never flies one, and
with those arcs PATH_CHEAPEST_ARC finds no first solution at all. The search is deterministic: no seed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from bench.peers_instance import PeerRoute, cap_of, centimetres, landing_cm, route_ids
from planner import Instance


def reload_copies(instance: Instance) -> int:
    """Reload nodes per hangar: twice a hangar's fair share of the sorties a cap-filled route needs,
    plus one, and never more than that number of sorties."""
    sorties = math.ceil(instance.num_towers / cap_of(instance))
    return min(sorties, 2 * math.ceil(sorties / instance.num_hangars) + 1)


def search_parameters(budget_s: float) -> Any:
    """PATH_CHEAPEST_ARC, then guided local search until `budget_s` seconds have passed."""
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(1, round(budget_s * 1000)))
    return params


class Model:
    """The routing model of one instance, built once and solvable at any time budget."""

    def __init__(self, instance: Instance, copies: int | None = None):
        self.instance = instance
        n, m = instance.num_towers, instance.num_hangars
        cap = cap_of(instance)
        self.copies = copies if copies is not None else reload_copies(instance)
        # node -> instance node number (towers first, then hangars); the end node maps to -1
        self.nodes = np.array(
            [n + instance.start, *range(n), *np.repeat(np.arange(n, n + m), self.copies), -1], np.int64
        )
        size = len(self.nodes)
        end = size - 1
        d = centimetres(instance)
        real = self.nodes[:-1]
        matrix = np.zeros((size, size), np.int64)
        matrix[:-1, :-1] = d[np.ix_(real, real)]
        matrix[1 : n + 1, end] = landing_cm(instance)
        matrix[end, :] = int(d.max()) * (size + 1)
        matrix[end, end] = 0
        demand = np.zeros(size, np.int64)
        demand[1 : n + 1] = 1
        demand[n + 1 : end] = -cap

        self.manager = pywrapcp.RoutingIndexManager(size, 1, [0], [end])
        self.routing = pywrapcp.RoutingModel(self.manager)
        arc = self.routing.RegisterTransitMatrix(matrix.tolist())
        self.routing.SetArcCostEvaluatorOfAllVehicles(arc)
        load = self.routing.RegisterUnaryTransitVector(demand.tolist())
        self.routing.AddDimension(load, cap, cap, True, "load")
        dim = self.routing.GetDimensionOrDie("load")
        for node in range(end):
            index = self.manager.NodeToIndex(node)
            if n < node:
                dim.SlackVar(index).SetRange(0, cap)
                self.routing.AddDisjunction([index], 0)
            else:
                dim.SlackVar(index).SetValue(0)
        reloads = [self.manager.NodeToIndex(node) for node in range(n + 1, end)]
        for node in [0, *range(n + 1, end)]:
            index = self.manager.NodeToIndex(node)
            self.routing.NextVar(index).RemoveValues([r for r in reloads if r != index])

    def route(self, budget_s: float) -> PeerRoute | None:
        """The best route found within `budget_s` seconds; None if none was found."""
        params = search_parameters(budget_s)
        return self.extract(self.routing.SolveWithParameters(params))

    def extract(self, solution: pywrapcp.Assignment | None) -> PeerRoute | None:
        """A solution of this model as our route; None for no solution."""
        if solution is None:
            return None
        visited: list[int] = []
        index = self.routing.Start(0)
        while not self.routing.IsEnd(index):
            visited.append(int(self.nodes[self.manager.IndexToNode(index)]))
            index = solution.Value(self.routing.NextVar(index))
        return PeerRoute(route_ids(self.instance, visited, ends_open=True), int(solution.ObjectiveValue()))


def ortools_route(instance: Instance, budget_s: float) -> PeerRoute | None:
    """OR-Tools' best route for `instance` within `budget_s` seconds (model building not counted)."""
    return Model(instance).route(budget_s)
