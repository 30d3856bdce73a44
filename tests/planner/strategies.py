"""Hypothesis strategies and brute force references for the planner tests."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from hypothesis import strategies as st

from planner import Instance, Weights, evaluate, parse_instance


@st.composite
def instances(draw: st.DrawFn, min_towers: int = 2, max_towers: int = 6, max_hangars: int = 3) -> Instance:
    """A random small instance in a 1 km square whose every tower some hangar can serve."""
    n = draw(st.integers(min_towers, max_towers))
    m = draw(st.integers(1, max_hangars))
    coord = st.floats(0, 1000, allow_nan=False).map(lambda v: round(v, 1))
    towers = [
        {
            "id": f"t{i}",
            "x": draw(coord),
            "y": draw(coord),
            "risk": draw(st.floats(0.05, 1.0)),
            "inspect_s": 30,
        }
        for i in range(n)
    ]
    hangars: list[dict[str, Any]] = [{"id": f"H{j}", "x": draw(coord), "y": draw(coord)} for j in range(m)]
    for h in hangars:
        limit = draw(st.sampled_from([None, None, 1, 2, 3]))
        if limit is not None:
            h["max_departures"] = limit
    speed = 10.0
    need = max(
        min(2 * np.hypot(t["x"] - h["x"], t["y"] - h["y"]) for h in hangars) / speed + 30 for t in towers
    )
    usable = need * draw(st.floats(1.0, 4.0)) + 1.0
    data = {
        "name": "random",
        "towers": towers,
        "hangars": hangars,
        "uav": {"cruise_speed_mps": speed, "endurance_s": usable / 0.8, "reserve_fraction": 0.2},
        "start_hangar": "H0",
    }
    if draw(st.booleans()):
        data["uav"]["max_towers_per_sortie"] = draw(st.integers(1, 3))
    return parse_instance(data)


def weights() -> st.SearchStrategy[Weights]:
    """Distance only, a ratio mix, or a latency mix."""
    return st.sampled_from([Weights(1, 0), Weights(0.3, 0.7, "ratio"), Weights(0.5, 0.5, "latency")])


def brute_force_split(inst: Instance, order: list[str], w: Weights) -> float:
    """Best feasible objective over every way of cutting `order` into sorties and choosing hangars."""
    n = len(order)
    hangars = list(inst.hangar_ids)
    start = hangars[inst.start]
    best = float("inf")
    for cuts in itertools.product([False, True], repeat=n - 1):
        groups: list[list[str]] = [[order[0]]]
        for tower, cut in zip(order[1:], cuts, strict=True):
            if cut:
                groups.append([])
            groups[-1].append(tower)
        for lands in itertools.product(hangars, repeat=len(groups)):
            route = [start]
            for group, land in zip(groups, lands, strict=True):
                route += [*group, land]
            ev = evaluate(inst, route, w)
            if ev.feasible:
                best = min(best, ev.objective)
    return best


def brute_force_plan(inst: Instance, w: Weights) -> float:
    """Best feasible objective over all tower orders (tiny instances only)."""
    return min(brute_force_split(inst, list(p), w) for p in itertools.permutations(inst.tower_ids))
