"""Hangar islands: hangars the UAV can fly between. A sortie a -> towers -> b fits one battery only if some
single tower t already fits (a -> t -> b is no longer than a -> t ... -> b, by the triangle inequality),
so hangars a and b are linked exactly when one tower bridges them. A route cannot leave its island, so
each island is planned on its own, and a layout whose hangars form several islands needs a UAV per island.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from planner.model import Instance
from planner.schema import instance_to_dict, parse_instance


def hangar_islands(instance: Instance) -> np.ndarray:
    """Island label per hangar (0..c-1), hangars linked when one tower bridges them in one battery."""
    n, uav = instance.num_towers, instance.uav
    d = np.asarray(instance.dist[:n, n:])  # (towers, hangars)
    budget = (uav.usable_s - instance.inspect_s - uav.fixed_s) * uav.cruise_speed_mps  # metres per tower
    pair = d[:, :, None] + d[:, None, :] <= budget[:, None, None] + 1e-6
    linked = pair.any(axis=0)
    _, labels = connected_components(csr_matrix(linked), directed=False)
    return np.asarray(labels, dtype=np.int64)


def split_islands(instance: Instance) -> list[Instance]:
    """One instance per island that serves towers: each tower goes to the island of its nearest hangar
    that reaches it (out and back); the start is that island's hangar nearest its first tower."""
    labels = hangar_islands(instance)
    if labels.max() == 0:
        return [instance]
    n, uav = instance.num_towers, instance.uav
    d = np.asarray(instance.dist[:n, n:])
    ok = 2 * d / uav.cruise_speed_mps + instance.inspect_s[:, None] + uav.fixed_s <= uav.usable_s + 1e-9
    home = labels[np.where(ok, d, np.inf).argmin(axis=1)]
    data = instance_to_dict(instance)
    parts = []
    for island in range(int(labels.max()) + 1):
        towers = [t for i, t in enumerate(data["towers"]) if home[i] == island]
        if not towers:
            continue
        hangars = [h for j, h in enumerate(data["hangars"]) if labels[j] == island]
        first = np.array([towers[0]["x"], towers[0]["y"]])
        start = min(hangars, key=lambda h: float(np.hypot(h["x"] - first[0], h["y"] - first[1])))
        part = {
            **data,
            "name": f"{instance.name} island {island + 1}",
            "towers": towers,
            "hangars": hangars,
            "start_hangar": start["id"],
        }
        parts.append(parse_instance(part))
    return parts
