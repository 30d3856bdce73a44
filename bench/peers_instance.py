"""The problem variant our solver and both peer solvers can express, and the integer data they share.

Variant: one UAV, a fixed maximum number of towers per sortie (`uav.max_towers_per_sortie`), energy so
loose that only that cap binds, no hangar departure limits, start at the start hangar, land last at any
hangar, objective = distance. Peers need integer arc costs: metres are scaled to centimetres and rounded.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from bench.instances import build
from planner import Instance, parse_instance

LOOSE_ENDURANCE_S = 1.0e7  # about 115 days in the air: no sortie of these instances comes near it
CM_PER_M = 100


@dataclass(frozen=True)
class PeerRoute:
    """A peer's best route as route ids, and its length in the peer's own integer centimetres."""

    route: list[str]
    cost_cm: int


def comparable(name: str, max_towers: int) -> Instance:
    """Benchmark instance `name` in the peer-comparable variant, at most `max_towers` per sortie."""
    data: dict[str, Any] = build(
        name, extra_uav={"max_towers_per_sortie": max_towers, "endurance_s": LOOSE_ENDURANCE_S}
    )
    for hangar in data["hangars"]:
        hangar.pop("max_departures", None)
    return parse_instance(data)


def cap_of(instance: Instance) -> int:
    """The towers-per-sortie cap; the peers model nothing else, so an instance without one is refused."""
    cap = instance.uav.max_towers_per_sortie
    if cap is None:
        raise ValueError(f"instance '{instance.name}' has no uav.max_towers_per_sortie; peers need one")
    return cap


def centimetres(instance: Instance) -> np.ndarray:
    """Node-to-node distances (towers first, then hangars) in whole centimetres."""
    return np.rint(instance.dist * CM_PER_M).astype(np.int64)


def landing_cm(instance: Instance) -> np.ndarray:
    """Per tower, the distance (cm) to its nearest hangar: the cost of ending the route after it."""
    n = instance.num_towers
    return centimetres(instance)[:n, n:].min(axis=1)


def route_ids(instance: Instance, nodes: Sequence[int], ends_open: bool) -> list[str]:
    """Node numbers (towers first, then hangars) to route ids. With `ends_open` the route stopped after
    its last node and lands at the hangar nearest to it; repeated hangars (zero-length hops) merge."""
    n = instance.num_towers
    path = list(nodes)
    if ends_open and path[-1] < n:
        path.append(n + int(np.argmin(instance.dist[path[-1], n:])))
    out: list[int] = []
    for node in path:
        if out and node >= n and out[-1] == node:
            continue
        out.append(node)
    return [instance.node_id(v) for v in out]
