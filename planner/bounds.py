"""Cheap bounds on an instance: proofs that no route exists, and a lower bound on every route's distance.

Positions are only read through k-d trees, Delaunay edges and sparse graphs (no dense matrix over more
than 2000 points), so both run on lines of 50 000 towers and 6 000 hangars. Each bound is a proof:
`infeasibility` never reports an instance that some route flies, and `distance_lower_bound` never
exceeds the distance of a feasible route. Energies are compared with `TOL_S`, ten times the evaluator's
tolerance, so that rounding never turns a feasible route into a proof. Energy is bounded from below
through the flight model: a leg takes at least its length over the fastest ground speed (cruise plus a
tailwind), climbs and stops cost no less than nothing, and a sortie's take-off and landing at least the
cheapest hangar's (`Instance.fastest_mps`, `Instance.least_fixed_s`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
from scipy.spatial import Delaunay, cKDTree
from scipy.spatial.distance import pdist

from planner.model import Instance

TOL_S = 1e-5
DENSE_MST_MAX = 2000
LIST_MAX = 10


def euclidean_mst(points: np.ndarray, dense_up_to: int = DENSE_MST_MAX) -> tuple[np.ndarray, ...]:
    """The len(points) - 1 edges (i, j, length) of a Euclidean minimum spanning tree, coincident points
    joined by length 0. Exact: up to `dense_up_to` distinct points the MST of all pairs; beyond, the MST
    of the Delaunay edges (a superset of every Euclidean MST) united with 8-nearest-neighbour edges, so
    that qhull's joggle ("QJ", which lets collinear points triangulate) cannot lose a short edge."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    uniq, first, which = np.unique(pts, axis=0, return_index=True, return_inverse=True)
    twin = np.flatnonzero(first[which.ravel()] != np.arange(len(pts)))  # joined to their first copy
    u = len(uniq)
    if u <= max(dense_up_to, 9):  # the sparse graph needs 9 points for its neighbours
        i, j = np.triu_indices(u, 1)  # pdist's order; a dense array would lose lengths below 1e-8 m
        length = pdist(uniq)
    else:
        simplices = Delaunay(uniq, qhull_options="QJ").simplices
        _, near = cKDTree(uniq).query(uniq, k=9)
        ends = np.vstack(
            [
                simplices[:, [0, 1]],
                simplices[:, [1, 2]],
                simplices[:, [0, 2]],
                np.column_stack([np.repeat(np.arange(u), near.shape[1]), near.ravel()]),
            ]
        )
        ends = np.sort(ends, axis=1)
        key = np.unique(ends[ends[:, 0] != ends[:, 1]] @ np.array([u, 1]))
        i, j = key // u, key % u
        length = np.hypot(*(uniq[i] - uniq[j]).T)
    graph = coo_matrix((length, (i, j)), shape=(u, u))
    tree = minimum_spanning_tree(graph).tocoo()
    return (
        np.concatenate([first[tree.row], twin]),
        np.concatenate([first[tree.col], first[which.ravel()[twin]]]),
        np.concatenate([tree.data, np.zeros(len(twin))]),
    )


@dataclass(frozen=True)
class _Reach:
    """Per tower: distance to its nearest hangar (and which), and `radius`, the most d(a, t) + d(t, b)
    a sortie a -> t -> b may fly with t alone; sorties with more towers fly at least that far."""

    near_m: np.ndarray
    near_hangar: np.ndarray
    radius: np.ndarray

    @classmethod
    def of(cls, instance: Instance) -> _Reach:
        n, uav = instance.num_towers, instance.uav
        near_m, near_hangar = cKDTree(instance.xy[n:]).query(instance.xy[:n])
        spare = uav.usable_s + TOL_S - instance.least_fixed_s - instance.inspect_s
        return cls(np.asarray(near_m), np.asarray(near_hangar), spare * instance.fastest_mps)


def _quoted(names: Sequence[str]) -> str:
    """'a', 'b' and 3 more: at most LIST_MAX names, so that messages stay readable on big lines."""
    shown = ", ".join(f"'{s}'" for s in names[:LIST_MAX])
    return shown if len(names) <= LIST_MAX else f"{shown} and {len(names) - LIST_MAX} more"


def _plural(count: int, word: str) -> str:
    """'1 departure', '4 departures'."""
    return f"{count} {word}{'s' * (count != 1)}"


def _span(values: np.ndarray, unit: str = "") -> str:
    """'4' when all values agree, else '2 to 4', each followed by `unit`."""
    lo, hi = values.min(), values.max()
    return f"{lo:.0f}{unit}" if lo == hi else f"{lo:.0f}{unit} to {hi:.0f}{unit}"


def _unservable(instance: Instance, reach: _Reach) -> list[str]:
    """Towers no single battery can serve from any hangar: a sortie a -> ... t ... -> b flies at least
    d(a, t) + d(t, b) >= 2 * d(t, nearest hangar), besides t's inspection and the fixed take-off/landing."""
    uav, speed = instance.uav, instance.fastest_mps
    bad = np.flatnonzero(2 * reach.near_m > reach.radius)
    need = 2 * reach.near_m / speed + instance.inspect_s + instance.least_fixed_s
    problems = [
        f"tower '{instance.tower_ids[t]}': no hangar can serve it within one battery: the best sortie "
        f"(from and back to hangar '{instance.hangar_ids[reach.near_hangar[t]]}') needs {need[t]:.0f} s, "
        f"usable energy is {uav.usable_s:.0f} s"
        for t in bad[:LIST_MAX]
    ]
    if len(bad) > LIST_MAX:
        problems.append(f"and {len(bad) - LIST_MAX} more towers that no hangar can serve within one battery")
    return problems


def _reachable(instance: Instance) -> np.ndarray:
    """Mask of the hangars some route may take off from: departable hangars (max_departures >= 1) that a
    chain of flights from the start hangar reaches.

    A sortie from a to b flies at least d(a, b) (triangle inequality), its towers only add to that, and a
    hop from hangar to hangar without towers is a sortie too (the evaluator accepts it): b is one flight
    from a only if d(a, b) <= (usable - fixed) * speed. That is symmetric, so the reachable hangars are
    the start's component of the graph of departable hangars within that range, which is connected as
    their Euclidean MST's edges within the range are. Non-departable hangars are dead ends.
    """
    n, uav = instance.num_towers, instance.uav
    departable = np.flatnonzero(instance.max_departures >= 1)
    out = np.zeros(instance.num_hangars, dtype=bool)
    if instance.max_departures[instance.start] < 1:
        return out
    i, j, length = euclidean_mst(instance.xy[n + departable])
    near = length <= (uav.usable_s + TOL_S - instance.least_fixed_s) * instance.fastest_mps
    size = len(departable)
    links = coo_matrix((np.ones(int(near.sum())), (i[near], j[near])), shape=(size, size))
    _, label = connected_components(links, directed=False)
    out[departable[label == label[np.searchsorted(departable, instance.start)]]] = True
    return out


def _unreached(instance: Instance, reach: _Reach, hangars: np.ndarray, skip: np.ndarray) -> list[str]:
    """Towers (other than `skip`) no sortie from a reachable hangar a can serve: it would fly at least
    d(a, t) + d(t, nearest hangar) for t alone."""
    n = instance.num_towers
    start = instance.hangar_ids[instance.start]
    if not hangars.any():
        return [f"start hangar '{start}' has max_departures 0: no route can take off"]
    from_m, _ = cKDTree(instance.xy[n + np.flatnonzero(hangars)]).query(instance.xy[:n])
    lost = np.flatnonzero((from_m + reach.near_m > reach.radius) & ~skip)
    if not len(lost):
        return []
    names = [instance.tower_ids[t] for t in lost]
    kind, them = ("tower", "it") if len(names) == 1 else ("towers", "them")
    reached = [instance.hangar_ids[j] for j in np.flatnonzero(hangars)]
    dead = " (hangars with max_departures 0 are never left)" if (instance.max_departures < 1).any() else ""
    return [
        f"{kind} {_quoted(names)} cannot be reached from start hangar '{start}': chains of flights from "
        f"'{start}', each within one battery, reach only hangar{'s' * (len(reached) > 1)} {_quoted(reached)}"
        f"{dead}, and no sortie from {'these' if len(reached) > 1 else 'it'} can serve {them} within one "
        "battery"
    ]


def _towers_per_sortie(instance: Instance, first_m: np.ndarray, last_m: float) -> np.ndarray:
    """Per take-off hangar, the most towers one sortie can inspect: k towers take at least the k smallest
    inspections, the k - 1 smallest nearest-neighbour spans between towers, `first_m` out to the first
    tower and `last_m` back to a hangar; capped by max_towers_per_sortie."""
    n, uav = instance.num_towers, instance.uav
    xy = instance.xy[:n]
    spans = np.sort(cKDTree(xy).query(xy, k=2)[0][:, 1]) if n > 1 else np.zeros(0)
    need = np.cumsum(np.sort(instance.inspect_s)) + np.concatenate([[0.0], np.cumsum(spans[: n - 1])]) / (
        instance.fastest_mps
    )
    away = (np.asarray(first_m) + last_m) / instance.fastest_mps
    budget = uav.usable_s + TOL_S - instance.least_fixed_s - away
    most = np.searchsorted(need, budget, side="right")
    return np.minimum(most, uav.max_towers_per_sortie or n)


def _too_few_departures(instance: Instance, reach: _Reach, hangars: np.ndarray) -> list[str]:
    """Every sortie takes off at a reachable hangar a, at most max_departures[a] times (and at most n times,
    as a sortie inspects a tower), and inspects at most k_a towers (`_towers_per_sortie`, its landing leg
    at least the shortest tower-to-hangar distance): fewer than n in all proves there is no route."""
    n, uav = instance.num_towers, instance.uav
    index = np.flatnonzero(hangars)
    if not len(index):
        return []
    first_m, _ = cKDTree(instance.xy[:n]).query(instance.xy[n + index])
    per = _towers_per_sortie(instance, first_m, float(reach.near_m.min()))
    deps = np.minimum(instance.max_departures[index], n)
    most = int((deps * per).sum())
    if most >= n:
        return []
    start = instance.hangar_ids[instance.start]
    if len(index) > 1:
        where = f"{len(index)} hangars reachable from '{start}' allow {_plural(int(deps.sum()), 'departure')}"
        where += f" ({_span(deps)} each)"
    else:
        where = f"only '{start}' is reachable and it allows {_plural(int(deps.sum()), 'departure')}"
    sortie = f"at most {_span(per)} tower{'' if per.max() == 1 else 's'}"
    if per.min() != per.max():
        sortie += " depending on the hangar"
    if uav.max_towers_per_sortie is not None and per.max() == uav.max_towers_per_sortie:
        why = f"the UAV takes at most {_plural(uav.max_towers_per_sortie, 'tower')} per sortie"
    else:
        spans = instance.inspect_s
        why = (
            f"{spans[0]:.0f} s each" if spans.min() == spans.max() else f"inspections of {_span(spans, ' s')}"
        )
        why += f", {uav.usable_s:.0f} s usable"
        if instance.least_fixed_s:
            why += f" of which take-off and landing take at least {instance.least_fixed_s:.0f} s"
    return [f"at most {most} of {n} towers can be served: {where} and one sortie inspects {sortie} ({why})"]


def infeasibility(instance: Instance) -> list[str]:
    """Sentences for a dispatcher, each a proof that no route serves every tower; empty when these cheap
    bounds cannot decide (a route may still not exist).

    (a) a tower that no hangar serves within one battery (out to its nearest hangar and back);
    (b) towers that no hangar reachable from the start hangar by a chain of flights can serve;
    (c) reachable hangars whose departures times the most towers per sortie add up to fewer than n.
    The docstrings of `_unservable`, `_reachable`, `_unreached` and `_too_few_departures` argue
    that each only ever claims what holds for every route.
    """
    reach = _Reach.of(instance)
    hangars = _reachable(instance)
    unservable = _unservable(instance, reach)
    skip = 2 * reach.near_m > reach.radius
    return [
        *unservable,
        *_unreached(instance, reach, hangars, skip),
        *_too_few_departures(instance, reach, hangars),
    ]


def _hub_savings(i: np.ndarray, j: np.ndarray, length: np.ndarray, near_m: np.ndarray) -> np.ndarray:
    """Per edge e of the towers' MST, theta_e = its length less max(m_a, m_b), m the least nearest-hangar
    distance within each of the two components that e joins in Kruskal order: what cutting e and linking
    the cut-off part to a hangar instead saves. Sorted, largest first."""
    parent = list(range(len(near_m)))
    low = near_m.tolist()

    def root(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    theta = []
    for e in np.argsort(length, kind="stable").tolist():
        a, b = root(int(i[e])), root(int(j[e]))
        theta.append(length[e] - max(low[a], low[b]))
        parent[a] = b
        low[b] = min(low[a], low[b])
    return np.sort(np.array(theta))[::-1]


def distance_lower_bound(instance: Instance) -> float:
    """Metres that every feasible route flies at least (for the gap of a plan); 0.0 when no sortie count
    passes the checks below (then no route exists and any bound holds).

    A route of K sorties flies K take-off legs to K distinct first towers, tower-to-tower legs forming K
    paths that cover the towers, and K landing legs from K distinct last towers. Price a hangar leg at
    its tower's nearest-hangar distance, S_j the sum of the j smallest, g the start's nearest tower:
    - landing legs >= S_K;
    - take-off plus tower legs, with all hangars merged into one node H, are a spanning tree on towers + H
      with K edges at H. For every lambda it weighs >= phi(lambda) - K lambda, phi the MST with the hangar
      edges priced + lambda. That MST only uses the towers' MST edges (and hangar edges), and Kruskal keeps
      tower edge e exactly when lambda >= theta_e (`_hub_savings`), so phi(lambda) = MST + min S + lambda +
      sum(min(0, lambda - theta_e)); at lambda = the (K-1)-th largest theta this is MST + S_1 - (sum of
      the K-1 largest theta);
    - also, the K paths weigh >= the MST less its K - 1 longest edges (a forest of K trees), and the
      take-off legs >= max(S_K, g + S_(K-1)), as the first one leaves the start hangar.
    L_K is the larger of the two take-off-plus-tower bounds plus S_K. Summing the K batteries,
    K (usable - fixed) >= sum(inspect_s) + L_K / speed, and K >= n / (most towers per sortie), K <= n and
    K <= the departures allowed: the bound is the least L_K over the K that pass.
    """
    n, uav = instance.num_towers, instance.uav
    per_sortie = uav.usable_s + TOL_S - instance.least_fixed_s
    if per_sortie <= 0:
        return 0.0
    reach = _Reach.of(instance)
    start_m, _ = cKDTree(instance.xy[:n]).query(instance.xy[instance.start_node])
    lowest = float(reach.near_m.min())
    most = int(_towers_per_sortie(instance, np.array([lowest]), lowest)[0])
    fewest = math.ceil(n / most) if most else n + 1
    allowed = min(n, int(np.minimum(instance.max_departures, n).sum()))
    i, j, length = euclidean_mst(instance.xy[:n])
    mst = float(length.sum())
    cut = np.concatenate([[0.0], np.cumsum(np.sort(length)[::-1])])  # index K - 1: K - 1 longest edges
    saved = np.concatenate([[0.0], np.cumsum(_hub_savings(i, j, length, reach.near_m))])
    near = np.concatenate([[0.0], np.cumsum(np.sort(reach.near_m))])  # index j: S_j
    paths = np.maximum(mst - cut, 0.0) + np.maximum(near[1:], float(start_m) + near[:-1])
    total = np.maximum(mst + lowest - saved, paths) + near[1:]  # index K - 1
    k = np.arange(1, n + 1)
    ok = (k * per_sortie >= instance.inspect_s.sum() + total / instance.fastest_mps) & (k >= fewest)
    ok &= k <= allowed
    return float(total[ok].min()) if ok.any() else 0.0
