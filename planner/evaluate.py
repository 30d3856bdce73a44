"""Score any route against an instance: sorties, energy, reserve, departures, both risk terms, objective.

A route is a sequence of node ids, first and last a hangar; every hangar in between ends one sortie and
starts the next with a fresh battery. The evaluator never rejects a route for breaking a rule: it reports
each broken rule as a violation naming the sortie, tower or hangar, so the paper's routes can be scored.
"""

from __future__ import annotations

import itertools
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from planner.flight import BLOCKED_S
from planner.model import Instance
from planner.objective import Scale, Weights

_ARROWS = re.compile(r"\s*(?:→|->|,)\s*")
_EPS = 1e-6


class RouteError(ValueError):
    """A route that cannot be read against the instance (unknown ids, empty)."""


def parse_route(text: str | Sequence[str]) -> list[str]:
    """Read a route: a list of ids, a JSON-like comma list, or the paper's printed form 'I → 4 → 12'."""
    if isinstance(text, str):
        stripped = text.strip().strip("[]")
        items = [s.strip().strip("\"'") for s in _ARROWS.split(stripped)]
        return [s for s in items if s]
    return [str(s) for s in text]


@dataclass(frozen=True)
class Sortie:
    """One battery: take off at `from_hangar`, inspect `towers` in order, land at `to_hangar`."""

    from_hangar: str
    to_hangar: str
    towers: tuple[str, ...]
    distance_m: float
    energy_s: float
    reserve_left_s: float

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["from"] = d.pop("from_hangar")
        d["to"] = d.pop("to_hangar")
        d["towers"] = list(self.towers)
        return {k: d[k] for k in ("from", "to", "towers", "distance_m", "energy_s", "reserve_left_s")}


@dataclass(frozen=True)
class Evaluation:
    """The scores of one route; `violations` is empty exactly when `feasible`."""

    route: tuple[str, ...]
    sorties: tuple[Sortie, ...]
    distance_m: float
    risk_ratio_sum: float
    risk_latency: float
    objective: float
    weights: Weights
    violations: tuple[str, ...] = field(default=())

    @property
    def feasible(self) -> bool:
        return not self.violations

    def to_dict(self) -> dict[str, Any]:
        return {
            "route": list(self.route),
            "sorties": [s.to_dict() for s in self.sorties],
            "distance_m": self.distance_m,
            "risk_ratio_sum": self.risk_ratio_sum,
            "risk_latency": self.risk_latency,
            "objective": self.objective,
            "alpha": self.weights.alpha,
            "beta": self.weights.beta,
            "risk_term": self.weights.risk_term,
            "feasible": self.feasible,
            "violations": list(self.violations),
        }


def to_nodes(instance: Instance, route: Sequence[str]) -> list[int]:
    """Route ids to node numbers; raises `RouteError` naming unknown ids."""
    index = instance.node_index()
    unknown = [f"'{r}' (position {k})" for k, r in enumerate(route) if r not in index]
    if unknown:
        raise RouteError("route names unknown towers or hangars: " + ", ".join(unknown))
    if not route:
        raise RouteError("route is empty")
    return [index[r] for r in route]


def evaluate(instance: Instance, route: Sequence[str], weights: Weights | None = None) -> Evaluation:
    """Score `route` (ids) under `weights` (default: distance only)."""
    return evaluate_nodes(instance, to_nodes(instance, route), weights or Weights())


def evaluate_nodes(instance: Instance, nodes: Sequence[int], weights: Weights) -> Evaluation:
    """Score a route given as node numbers (towers 0..n-1, hangars n..n+m-1)."""
    n, uav, leg, leg_s = instance.num_towers, instance.uav, instance.leg_m, instance.leg_s
    up, down = instance.up_s, instance.down_s
    ident = instance.node_id
    violations: list[str] = []
    if nodes[0] != instance.start_node:
        violations.append(
            f"route starts at '{ident(nodes[0])}', not at the start hangar "
            f"'{instance.hangar_ids[instance.start]}'"
        )
    if nodes[0] < n:
        violations.append("route must start at a hangar")
    if nodes[-1] < n:
        violations.append(f"route ends at tower '{ident(nodes[-1])}', not at a hangar")

    sorties: list[Sortie] = []
    departures: Counter[int] = Counter()
    arrival: dict[int, float] = {}
    order: list[int] = []
    clock = 0.0
    k = 0 if nodes[0] >= n else -1
    while k < len(nodes) - 1:
        start = nodes[k] if k >= 0 else nodes[0]
        j = k + 1
        legs = 0.0
        prev = start
        towers: list[int] = []
        blocked: list[tuple[int, int]] = []
        energy = float(up[start - n]) if start >= n else uav.takeoff_s
        clock += energy
        while j < len(nodes) and nodes[j] < n:
            legs += leg(prev, nodes[j])
            step_s = leg_s(prev, nodes[j])
            if step_s >= BLOCKED_S:
                blocked.append((prev, nodes[j]))
            clock += step_s
            energy += step_s
            arrival.setdefault(nodes[j], clock)
            clock += instance.inspect_s[nodes[j]]
            energy += instance.inspect_s[nodes[j]]
            towers.append(nodes[j])
            prev = nodes[j]
            j += 1
        end = nodes[j] if j < len(nodes) else prev
        legs += leg(prev, end)
        if leg_s(prev, end) >= BLOCKED_S:
            blocked.append((prev, end))
        last_s = leg_s(prev, end) + (float(down[end - n]) if end >= n else uav.landing_s)
        clock += last_s
        energy += last_s
        number = len(sorties) + 1
        from_id = ident(start)
        to_id = ident(end) if end >= n else "(none)"
        if start >= n:
            departures[start] += 1
        reserve_left = uav.endurance_s - energy
        for a, b in blocked:
            violations.append(
                f"sortie {number}: the leg {ident(a)} → {ident(b)} was not surveyed against the terrain "
                "(too long, off the DEM, or an end too low or too high over the ground)"
            )
        if not blocked and reserve_left < uav.reserve_s - _EPS:
            violations.append(
                f"sortie {number} ({from_id} → {to_id}): needs {energy:.1f} s, leaving {reserve_left:.1f} s; "
                f"the reserve is {uav.reserve_s:.1f} s"
            )
        cap = uav.max_towers_per_sortie
        if cap is not None and len(towers) > cap:
            violations.append(f"sortie {number} ({from_id} → {to_id}): {len(towers)} towers, at most {cap}")
        sorties.append(
            Sortie(from_id, to_id, tuple(ident(t) for t in towers), float(legs), float(energy), reserve_left)
        )
        order += towers
        k = j

    counts = Counter(order)
    for t, c in sorted(counts.items()):
        if c > 1:
            violations.append(f"tower '{ident(t)}' is inspected {c} times")
    for t in range(n):
        if t not in counts:
            violations.append(f"tower '{ident(t)}' is never inspected")
    for h, c in sorted(departures.items()):
        limit = int(instance.max_departures[h - n])
        if c > limit:
            violations.append(f"hangar '{ident(h)}' is left {c} times, at most {limit}")

    risk = instance.risk
    ratio = float(sum(risk[b] / risk[a] for a, b in itertools.pairwise(order)))
    latency = float(sum(risk[t] * arrival[t] for t in arrival))
    distance = float(sum(s.distance_m for s in sorties))
    objective = Scale.of(instance).objective(weights, distance, ratio, latency)
    return Evaluation(
        route=tuple(ident(v) for v in nodes),
        sorties=tuple(sorties),
        distance_m=distance,
        risk_ratio_sum=ratio,
        risk_latency=latency,
        objective=objective,
        weights=weights,
        violations=tuple(violations),
    )
