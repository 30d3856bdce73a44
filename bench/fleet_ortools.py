"""OR-Tools routing as a fleet peer: M vehicles, battery swaps as optional hangar nodes, the makespan as
the global span of a time dimension; its routes become a `FleetSchedule` for `planner.fleet.check`.

Nodes: one start node per vehicle (its start hangar), the towers, optional reload nodes per hangar
(disjunction, penalty 0; any vehicle may use any), and one end node shared by all vehicles (land
anywhere: from a tower the quickest landing, from a hangar node nothing more). Arcs between two hangar
nodes are removed, as in `bench.peers_ortools`: an empty hop never shortens these lines' schedules.
A hangar's copies (`reload_copies`) come from a lower bound on the sorties that land there (on line499
195 in all, where 441 at a flat 7 a hangar let the search fly one tower a sortie).

- **Energy** (centiseconds in the air, each arc rounded up, so that OR-Tools never thinks a sortie
  lighter than it is): an arc costs its leg (`Instance.leg_s`), the inspection of a tower it reaches,
  the take-off when it leaves a hangar node, the landing when it reaches one; arcs out of a reload node
  carry -usable besides. The dimension's slack (in [0, usable], 0 at reload nodes) lets a cumul only
  rise, and a reload node's cumul is fixed at one battery's `usable_s`: the sortie that lands there
  used at most a battery, the next starts from 0. This is a time window, which the routing filters
  check as they build; the cvrp_reload pattern (slack at the reload node, ``cumul + slack >= usable``
  added as a constraint of the CP solver) is invisible to them, and with it no first solution came
  even on paper20.
- **Time** (centiseconds): the same arcs plus `swap_s` on the pad out of a reload node; fixed to 0 at
  the starts. The makespan is the span of the time dimension, `SetGlobalSpanCostCoefficient`
  (coefficient 100 against the arc costs). The arc cost is the time, plus `reload_cost_s` (600 s) on
  an arc out of a reload node, so that a battery swap is never free.

Not modelled: the hangars' shared packs and recharge time, their pads, and departure limits (the
benchmark lines have none). The schedule is the vehicles' sorties back to back; the checker then says
whether it keeps packs and pads (`bench.fleet` compares on docks where they never bind). The search:
PARALLEL_CHEAPEST_INSERTION first (on line499 in 10 s, one and three vehicles, the only one of it,
SAVINGS and LOCAL_CHEAPEST_INSERTION to find a solution; LOCAL_CHEAPEST_COST_INSERTION found none
either), then guided local search until the budget; OR-Tools has no seed, and it is never warm-started
from our routes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from bench.peers_ortools import search_parameters
from planner import Instance
from planner.fleet import Fleet, FleetSchedule, TimedSortie
from planner.fleet.check import price

CS = 100  # centiseconds per second
SPAN_COEFFICIENT = 100
FIRST_SOLUTION = "PARALLEL_CHEAPEST_INSERTION"
COPY_FACTOR = 1.0
RELOAD_COST_S = 600.0


@dataclass(frozen=True)
class OrToolsFleetResult:
    """The best schedule found (None: none within the budget), when the first came, and the search's
    own wall time."""

    schedule: FleetSchedule | None
    first_feasible_s: float | None
    runtime_s: float
    reload_nodes: int


def leg_matrix(instance: Instance) -> np.ndarray:
    """Every leg's time in the air (s), node to node: straight legs at cruise speed when the instance
    flies the flat model without wind, the flight model's `leg_s` one by one otherwise."""
    if instance.flight is None and instance.wind_speed_mps == 0.0:
        return np.asarray(instance.dist) / instance.uav.cruise_speed_mps
    size = instance.num_towers + instance.num_hangars
    return np.array([[instance.leg_s(p, q) for q in range(size)] for p in range(size)])


def reload_copies(instance: Instance, leg: np.ndarray, factor: float = 1.0) -> np.ndarray:
    """Reload nodes per hangar, from a lower bound on the sorties that land there: each tower is given to
    its nearest hangar, and a hangar's towers (their inspections and the spans between consecutive ones
    of them) fill at least ceil(work / usable) batteries; `factor` times that, rounded up, plus one."""
    n, m, uav = instance.num_towers, instance.num_hangars, instance.uav
    near = np.argmin(leg[:n, n:], axis=1)
    work = np.bincount(near, np.asarray(instance.inspect_s, np.float64), minlength=m)
    same = near[:-1] == near[1:]
    work += np.bincount(near[:-1][same], np.diag(leg[:n, :n], 1)[same], minlength=m)
    bound = np.ceil(work / uav.usable_s)
    return (np.ceil(factor * bound) + 1).astype(np.int64)


class FleetModel:
    """The routing model of one instance and fleet, built once and solvable at any time budget."""

    def __init__(
        self,
        instance: Instance,
        fleet: Fleet,
        copy_factor: float = COPY_FACTOR,
        reload_cost_s: float = RELOAD_COST_S,
        first_solution: str = FIRST_SOLUTION,
    ):
        self.instance, self.fleet, self.first_solution = instance, fleet, first_solution
        n, m, k = instance.num_towers, instance.num_hangars, fleet.size
        leg = leg_matrix(instance)
        self.copies = reload_copies(instance, leg, copy_factor)
        # node -> instance node number (towers first, then hangars); the end node maps to -1
        self.nodes = np.array(
            [*(n + s for s in fleet.starts), *range(n), *np.repeat(np.arange(n, n + m), self.copies), -1],
            np.int64,
        )
        size = len(self.nodes)
        end = size - 1
        reload = np.zeros(size, np.bool_)
        reload[k + n : end] = True
        hangar = np.zeros(size, np.bool_)
        hangar[:k] = True
        hangar[reload] = True
        real = self.nodes[:-1]
        up, down = np.asarray(instance.up_s), np.asarray(instance.down_s)
        energy = np.zeros((size, size))
        energy[:-1, :-1] = leg[np.ix_(real, real)]
        towers = ~hangar[:-1]
        energy[:-1, :-1][:, towers] += np.asarray(instance.inspect_s)[real[towers]]
        energy[np.ix_(hangar[:-1], np.ones(size - 1, np.bool_))] += up[real[hangar[:-1]] - n][:, None]
        energy[:-1, :-1][:, reload[:-1]] += down[real[reload[:-1]] - n]
        # ending after a tower: its quickest landing, remembered for the schedule
        landing = leg[:n, n:] + down[None, :]
        self.land_at = np.argmin(landing, axis=1)
        energy[k : k + n, end] = landing.min(axis=1)
        energy_cs = np.ceil(energy * CS - 1e-9).astype(np.int64)
        usable = math.floor(instance.uav.usable_s * CS)
        time_cs = energy_cs.copy()
        time_cs[reload] += round(fleet.swap_s * CS)
        time_cs[reload, end] = 0
        energy_cs[reload] -= usable
        time_cs[end, :] = 0
        energy_cs[end, :] = 0

        self.manager = pywrapcp.RoutingIndexManager(size, k, list(range(k)), [end] * k)
        self.routing = pywrapcp.RoutingModel(self.manager)
        clock = self.routing.RegisterTransitMatrix(time_cs.tolist())
        cost_cs = time_cs.copy()
        cost_cs[reload, :end] += round(reload_cost_s * CS)
        self.routing.SetArcCostEvaluatorOfAllVehicles(self.routing.RegisterTransitMatrix(cost_cs.tolist()))
        self.routing.AddDimension(clock, 0, int(time_cs.sum(axis=1).max()) * size, True, "time")
        self.routing.GetDimensionOrDie("time").SetGlobalSpanCostCoefficient(SPAN_COEFFICIENT)
        battery = self.routing.RegisterTransitMatrix(energy_cs.tolist())
        self.routing.AddDimension(battery, usable, usable, True, "energy")
        dim = self.routing.GetDimensionOrDie("energy")
        for node in np.flatnonzero(reload):
            index = self.manager.NodeToIndex(int(node))
            dim.CumulVar(index).SetValue(usable)
            dim.SlackVar(index).SetValue(0)
            self.routing.AddDisjunction([index], 0)
        reloads = [self.manager.NodeToIndex(node) for node in range(k + n, end)]
        for v in range(k):
            self.routing.NextVar(self.routing.Start(v)).RemoveValues(reloads)
        for index in reloads:
            self.routing.NextVar(index).RemoveValues([r for r in reloads if r != index])

    def solve(self, budget_s: float) -> OrToolsFleetResult:
        """The best schedule within `budget_s` seconds of search (model building not counted)."""
        began = time.perf_counter()
        first: list[float] = []

        def found() -> None:
            if not first:
                first.append(time.perf_counter() - began)

        self.routing.AddAtSolutionCallback(found)
        params = search_parameters(budget_s)
        params.first_solution_strategy = getattr(routing_enums_pb2.FirstSolutionStrategy, self.first_solution)
        solution = self.routing.SolveWithParameters(params)
        runtime = time.perf_counter() - began
        schedule = None if solution is None else self.schedule(solution)
        return OrToolsFleetResult(schedule, first[0] if first else None, runtime, int(self.copies.sum()))

    def schedule(self, solution: pywrapcp.Assignment) -> FleetSchedule:
        """Each vehicle's route as sorties back to back from time 0, priced by the checker's `price`."""
        inst, n = self.instance, self.instance.num_towers
        timed: list[TimedSortie] = []
        for v, vehicle in enumerate(self.fleet.vehicle_ids):
            at, towers, clock = self.fleet.starts[v], [], 0.0
            index = solution.Value(self.routing.NextVar(self.routing.Start(v)))
            while True:
                node = -1 if self.routing.IsEnd(index) else int(self.nodes[self.manager.IndexToNode(index)])
                if 0 <= node < n:
                    towers.append(node)
                elif towers:
                    to = node - n if node >= n else int(self.land_at[towers[-1]])
                    sortie = _sortie(inst, vehicle, at, towers, to, clock)
                    timed.append(sortie)
                    at, towers, clock = to, [], sortie.land_s + self.fleet.swap_s
                if node < 0:
                    break
                index = solution.Value(self.routing.NextVar(index))
        return FleetSchedule(tuple(timed))


def _sortie(
    inst: Instance, vehicle: str, start: int, towers: list[int], end: int, depart: float
) -> TimedSortie:
    draft = TimedSortie(
        vehicle,
        inst.hangar_ids[start],
        inst.hangar_ids[end],
        tuple(inst.tower_ids[t] for t in towers),
        depart,
        depart,
        0.0,
        0.0,
    )
    distance, energy = price(inst, draft)
    return TimedSortie(
        draft.vehicle,
        draft.from_hangar,
        draft.to_hangar,
        draft.towers,
        depart,
        depart + energy,
        distance,
        energy,
    )
