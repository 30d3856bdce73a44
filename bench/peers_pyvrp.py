"""PyVRP as a peer: one vehicle that reloads at every hangar, load = towers in the current sortie.

Every hangar is a depot and a reload depot; the vehicle starts at the start hangar and ends at a dummy
end depot, zero centimetres from every hangar and, from a tower, as far as that tower's nearest hangar:
so the last sortie lands at any hangar, as in our model.

PyVRP searches through capacity-infeasible routes, priced by a load penalty per unit of excess that it
adapts up to `PenaltyParams.max_penalty` (default 100 000). One tower too many in a sortie can save up to
a hangar round trip, which in centimetres exceeds that default on a real line, and PyVRP then never
returns a feasible route; so the cap is raised to twice the longest arc, above any such saving.
"""

from __future__ import annotations

import time

import numpy as np
from pyvrp import (
    Client,
    Depot,
    Location,
    PenaltyParams,
    ProblemData,
    Solution,
    SolveParams,
    VehicleType,
    solve,
)

from bench.peers_instance import PeerRoute, cap_of, centimetres, landing_cm, route_ids
from planner import Instance


class WallClock:
    """Stop once `budget_s` has passed since construction: unlike `pyvrp.stop.MaxRuntime`, which starts
    at its first call, this counts PyVRP's neighbourhood set-up and initial local search too."""

    def __init__(self, budget_s: float):
        self.budget_s = budget_s
        self.started = time.perf_counter()

    def __call__(self, best_cost: float) -> bool:
        return time.perf_counter() - self.started >= self.budget_s


def problem(instance: Instance) -> ProblemData:
    """PyVRP data: locations are the hangars (0..m-1), the dummy end (m), then the towers."""
    n, m = instance.num_towers, instance.num_hangars
    d = centimetres(instance)
    end = m
    size = n + m + 1
    never = int(d.max()) * (size + 1)  # no route can afford one such arc
    perm = np.array([*range(n, n + m), 0, *range(n)])  # location -> instance node (end: placeholder)
    full = d[np.ix_(perm, perm)].copy()
    full[end, :] = never
    full[:, end] = 0
    full[m + 1 :, end] = landing_cm(instance)
    full[end, end] = 0
    xy = np.rint(instance.xy * 100).astype(np.int64)
    start_xy = xy[instance.start_node]
    locations = [Location(float(x), float(y)) for x, y in xy[n:]]
    locations.append(Location(float(start_xy[0]), float(start_xy[1]), name="end"))
    locations += [Location(float(x), float(y)) for x, y in xy[:n]]
    depots = [Depot(location=j, name=hid) for j, hid in enumerate(instance.hangar_ids)]
    depots.append(Depot(location=end, name="end"))
    clients = [Client(location=m + 1 + t, delivery=[1], name=tid) for t, tid in enumerate(instance.tower_ids)]
    vehicle = VehicleType(
        num_available=1,
        capacity=[cap_of(instance)],
        start_depot=instance.start,
        end_depot=end,
        reload_depots=list(range(m)),
    )
    return ProblemData(locations, clients, depots, [vehicle], [full], [np.zeros_like(full)])


def params(instance: Instance) -> SolveParams:
    """PyVRP's defaults but for the load-penalty cap (see the module docstring)."""
    return SolveParams(penalty=PenaltyParams(max_penalty=2.0 * float(centimetres(instance).max())))


def extract(instance: Instance, solution: Solution) -> PeerRoute | None:
    """A PyVRP solution of `problem(instance)` as our route; None if it breaks the cap."""
    if not solution.is_feasible():
        return None
    n, m = instance.num_towers, instance.num_hangars
    (route,) = solution.routes()
    nodes: list[int] = []
    for activity in route.schedule():
        if activity.is_depot():
            if activity.idx < m:
                nodes.append(n + activity.idx)
        else:
            nodes.append(activity.idx)
    return PeerRoute(route_ids(instance, nodes, ends_open=True), int(solution.distance()))


def pyvrp_route(
    instance: Instance, budget_s: float, seed: int, data: ProblemData | None = None
) -> PeerRoute | None:
    """PyVRP's best route within `budget_s` seconds of wall time, for our evaluator; None when its best
    solution by then still breaks the cap (PyVRP searches through infeasible ones)."""
    data = data if data is not None else problem(instance)
    result = solve(data, stop=WallClock(budget_s), seed=seed, collect_stats=False, params=params(instance))
    return extract(instance, result.best)
