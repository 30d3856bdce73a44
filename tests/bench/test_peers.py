"""The peer adapters (bench/peers_*.py): the comparable variant, and PyVRP's and OR-Tools' routes as
our evaluator sees them: feasible, as long as the peer itself says, and (OR-Tools) optimal on instances
small enough to solve by enumeration."""

from __future__ import annotations

import itertools
from importlib.util import find_spec
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.peers_instance import PeerRoute, comparable, route_ids
from planner import Instance, Weights, evaluate, parse_instance
from planner.kernel import KernelData
from planner.model import UNLIMITED_DEPARTURES
from planner.split import split, to_route

PEERS_MISSING = find_spec("pyvrp") is None or find_spec("ortools") is None
needs_peers = pytest.mark.skipif(
    PEERS_MISSING,
    reason="PyVRP or OR-Tools not installed: they are benchmark-only, in the `peers` extra "
    "(pip install -e '.[peers]'), not in make test's install; so this skips even with CI=true",
)


def peer_route(peer: str, instance: Instance, budget_s: float) -> PeerRoute | None:
    if peer == "pyvrp":
        from bench.peers_pyvrp import pyvrp_route

        return pyvrp_route(instance, budget_s, seed=0)
    from bench.peers_ortools import ortools_route

    return ortools_route(instance, budget_s)


Point = tuple[float, float]


def small_instance(towers: list[Point], hangars: list[Point], cap: int) -> Instance:
    data: dict[str, Any] = {
        "name": "small",
        "towers": [{"id": f"t{i}", "x": x, "y": y, "risk": 0.5} for i, (x, y) in enumerate(towers)],
        "hangars": [{"id": f"H{j}", "x": x, "y": y} for j, (x, y) in enumerate(hangars)],
        "uav": {"cruise_speed_mps": 10.0, "endurance_s": 1e7, "reserve_fraction": 0.2,
                "max_towers_per_sortie": cap},
        "start_hangar": "H0",
    }  # fmt: skip
    return parse_instance(data)


def optimum_m(instance: Instance) -> float:
    """Shortest route by enumeration: every tower order, each with its optimal (exact) split."""
    data = KernelData.of(instance, Weights())
    best = float("inf")
    for perm in itertools.permutations(range(instance.num_towers)):
        order = np.array(perm, np.int64)
        nodes = to_route(data, order, split(data, order))
        best = min(best, evaluate(instance, [instance.node_id(v) for v in nodes]).distance_m)
    return best


def test_comparable_variant_binds_only_the_cap() -> None:
    """The comparable paper20 has no departure limits and so much energy that only the cap can bind."""
    inst = comparable("paper20", 4)
    assert inst.uav.max_towers_per_sortie == 4
    assert np.all(inst.max_departures == UNLIMITED_DEPARTURES)
    one_sortie = ["I", *inst.tower_ids, "I"]
    assert evaluate(inst, one_sortie).violations == ("sortie 1 (I → I): 20 towers, at most 4",)


def test_open_end_lands_at_the_nearest_hangar_and_repeats_merge() -> None:
    """A route that stops at a tower lands at that tower's nearest hangar; repeated hangars merge."""
    inst = small_instance([(100.0, 0.0), (900.0, 0.0)], [(0.0, 0.0), (1000.0, 0.0)], cap=2)
    n = inst.num_towers
    assert route_ids(inst, [n, 0, n, n, 1], ends_open=True) == ["H0", "t0", "H0", "t1", "H1"]
    assert route_ids(inst, [n, 0, 1, n], ends_open=True) == ["H0", "t0", "t1", "H0"]


@needs_peers
@pytest.mark.parametrize("peer", ["pyvrp", "ortools"])
def test_peer_route_on_paper20_is_feasible(peer: str) -> None:
    """Each peer's paper20 route passes our evaluator: every tower once, at most 4 per sortie."""
    inst = comparable("paper20", 4)
    found = peer_route(peer, inst, 0.5)
    assert found is not None
    ev = evaluate(inst, found.route)
    assert ev.feasible, ev.violations
    assert found.route[0] == "I"
    assert max(len(s.towers) for s in ev.sorties) <= 4


points = st.tuples(st.integers(0, 2000).map(float), st.integers(0, 2000).map(float))


small = {
    "towers": st.lists(points, min_size=2, max_size=5, unique=True),
    "hangars": st.lists(points, min_size=1, max_size=3, unique=True),
    "cap": st.integers(1, 3),
}


def small_case(towers: list[Point], hangars: list[Point], cap: int) -> Instance:
    if set(towers) & set(hangars):
        hangars = [(x + 0.5, y) for x, y in hangars]
    return small_instance(towers, hangars, cap)


@needs_peers
@pytest.mark.parametrize("peer", ["pyvrp", "ortools"])
@settings(max_examples=4, deadline=None)
@given(**small)
def test_peer_length_is_our_length(peer: str, towers: list[Point], hangars: list[Point], cap: int) -> None:
    """Each peer's own length of its route (cm) is our evaluator's, up to rounding: same problem."""
    inst = small_case(towers, hangars, cap)
    found = peer_route(peer, inst, 0.2)
    assert found is not None
    ev = evaluate(inst, found.route)
    assert ev.feasible, ev.violations
    assert abs(ev.distance_m * 100 - found.cost_cm) <= 0.5 * len(found.route)


@needs_peers
@settings(max_examples=4, deadline=None)
@given(**small)
def test_ortools_finds_the_optimum_of_small_instances(
    towers: list[Point], hangars: list[Point], cap: int
) -> None:
    """On up to 5 towers OR-Tools' re-scored route is the enumerated optimum, up to centimetre rounding
    (PyVRP is not held to this: it misses the optimum of some 2-tower, cap-1 instances, see README)."""
    inst = small_case(towers, hangars, cap)
    found = peer_route("ortools", inst, 0.3)
    assert found is not None
    ev = evaluate(inst, found.route)
    assert ev.feasible, ev.violations
    assert ev.distance_m <= optimum_m(inst) + 0.01 * (len(found.route) - 1)
