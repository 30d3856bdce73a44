"""The cheap bounds: each infeasibility proof and its message, the distance lower bound, the sparse MST."""

from __future__ import annotations

import dataclasses
import math
import tracemalloc
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
from scipy.spatial.distance import pdist, squareform

from planner import Instance, Weights, evaluate, instance_to_dict, parse_instance
from planner.bounds import _hub_savings, distance_lower_bound, euclidean_mst, infeasibility
from planner.exact import InfeasibleError, solve_exact
from planner.generate import PAPER_UAV, corridor, hangars_along, line_instance, synthetic_risk
from planner.objective import Scale
from tests.planner.conftest import tiny_dict
from tests.planner.strategies import instances


def line(num_towers: int, every: int, seed: int = 0, departures: int | None = 4) -> dict[str, Any]:
    """A generated corridor with the paper's UAV, 360 s inspections and a hangar every `every` towers."""
    rng = np.random.default_rng(seed)
    xy = corridor(num_towers, rng)
    data = line_instance("line", xy, hangars_along(xy, every), synthetic_risk(num_towers, rng), PAPER_UAV)
    if departures is not None:
        for h in data["hangars"]:
            h["max_departures"] = departures
    return data


def dense_mst(points: np.ndarray) -> float:
    """Reference: Prim's algorithm over all pairs (csgraph's dense input would drop 0-length edges)."""
    d = squareform(pdist(points))
    best, total = d[0].copy(), 0.0
    done = np.zeros(len(points), dtype=bool)
    done[0] = True
    for _ in range(len(points) - 1):
        k = int(np.argmin(np.where(done, np.inf, best)))
        total += best[k]
        done[k] = True
        best = np.minimum(best, d[k])
    return total


def test_counting_proof_on_a_corridor() -> None:
    """490 towers, a hangar every 20 with 4 departures, 4 towers a sortie: 25 hangars serve at most 400."""
    problems = infeasibility(parse_instance(line(490, 20)))
    assert problems == [
        "at most 400 of 490 towers can be served: 25 hangars reachable from 'H0' allow 100 departures "
        "(4 each) and one sortie inspects at most 4 towers (360 s each, 1824 s usable)"
    ]


def test_counting_proof_names_the_sortie_cap() -> None:
    """One tower a sortie and one departure per hangar: 2 departures cannot serve 3 towers."""
    data = tiny_dict()
    data["uav"]["max_towers_per_sortie"] = 1
    for h in data["hangars"]:
        h["max_departures"] = 1
    assert infeasibility(parse_instance(data)) == [
        "at most 2 of 3 towers can be served: 2 hangars reachable from 'H1' allow 2 departures (1 each) "
        "and one sortie inspects at most 1 tower (the UAV takes at most 1 tower per sortie)"
    ]


def on_a_row(
    towers: list[tuple[float, float]], hangars: list[tuple[float, int]], usable_s: float
) -> Instance:
    """Towers (x, inspect_s) and hangars (x, max_departures) on the x axis, a UAV at 10 m/s."""
    return parse_instance(
        {
            "towers": [
                {"id": "abcde"[k], "x": x, "y": 0.0, "risk": 0.5, "inspect_s": s}
                for k, (x, s) in enumerate(towers)
            ],
            "hangars": [
                {"id": f"H{j + 1}", "x": x, "y": 0.0, "max_departures": m} for j, (x, m) in enumerate(hangars)
            ],
            "uav": {"cruise_speed_mps": 10.0, "endurance_s": usable_s / 0.8, "reserve_fraction": 0.2},
            "start_hangar": "H1",
        }
    )


@pytest.mark.parametrize(
    ("inst", "expect"),
    [
        (
            on_a_row([(100, 30), (200, 60), (400, 60), (500, 60)], [(0, 1), (600, 2)], 100.0),
            "at most 3 of 4 towers can be served: 2 hangars reachable from 'H1' allow 3 departures (1 to 2 "
            "each) and one sortie inspects at most 1 tower (inspections of 30 s to 60 s, 100 s usable)",
        ),
        (
            on_a_row([(200, 30), (200, 60), (350, 60), (300, 60), (550, 60)], [(0, 1), (500, 1)], 100.0),
            "at most 3 of 5 towers can be served: 2 hangars reachable from 'H1' allow 2 departures (1 each) "
            "and one sortie inspects at most 1 to 2 towers depending on the hangar (inspections of 30 s to "
            "60 s, 100 s usable)",
        ),
    ],
    ids=["departures", "towers per sortie"],
)
def test_counting_proof_phrases_mixed_values(inst: Instance, expect: str) -> None:
    """Mixed departures, sortie sizes and inspections are given as ranges; the MILP finds no route either."""
    assert infeasibility(inst) == [expect]
    with pytest.raises(InfeasibleError):
        solve_exact(inst)


def test_unservable_tower_is_named_with_the_energy_it_needs() -> None:
    """A tower farther than half a battery from every hangar is named with its best hangar and energy."""
    data = tiny_dict()
    data["towers"][2]["x"] = 5000.0
    problems = infeasibility(parse_instance(data))
    assert problems[0] == (
        "tower 'c': no hangar can serve it within one battery: the best sortie (from and back to hangar "
        "'H2') needs 980 s, usable energy is 200 s"
    )


def test_many_unservable_towers_are_cut_to_ten() -> None:
    """25 towers out of reach: ten are named, then one sentence counts the other 15."""
    data = tiny_dict()
    data["towers"] += [{"id": f"far{i}", "x": 9000.0 + i, "y": 0.0, "risk": 0.5} for i in range(25)]
    problems = infeasibility(parse_instance(data))
    assert [p.split(":")[0] for p in problems[:10]] == [f"tower 'far{i}'" for i in range(10)]
    assert problems[10] == "and 15 more towers that no hangar can serve within one battery"
    assert len(problems) == 11


def test_towers_beyond_a_lone_hangar_are_unreachable() -> None:
    """Two towers served only by a hangar 10 km off that no sortie from H1 or H2 can reach."""
    data = tiny_dict()
    data["hangars"].append({"id": "H3", "x": 10000.0, "y": 0.0})
    data["towers"] += [
        {"id": t, "x": 10050.0, "y": y, "risk": 0.5, "inspect_s": 60} for t, y in [("x", 0), ("y", 40)]
    ]
    assert infeasibility(parse_instance(data)) == [
        "towers 'x', 'y' cannot be reached from start hangar 'H1': chains of flights from 'H1', each within "
        "one battery, reach only hangars 'H1', 'H2', and no sortie from these can serve them within one "
        "battery"
    ]


def test_a_hop_between_hangars_links_them() -> None:
    """Hangars no tower bridges but an empty hop links are reachable: no proof, and the hop route flies."""
    data = tiny_dict()
    data["hangars"].append({"id": "H3", "x": 2300.0, "y": 0.0})
    data["towers"].append({"id": "d", "x": 2350.0, "y": 0.0, "risk": 0.5, "inspect_s": 60})
    inst = parse_instance(data)
    assert infeasibility(inst) == []
    assert evaluate(inst, ["H1", "a", "b", "H2", "c", "H2", "H3", "d", "H3"]).feasible


def test_an_unreachable_island_is_named() -> None:
    """Two corridors 60 km apart, each with its hangars: from either start the other one's towers are lost."""
    near, far = line(30, 8, seed=1, departures=None), line(30, 8, seed=2, departures=None)
    for t in far["towers"]:
        t["id"], t["y"] = f"f{t['id']}", t["y"] + 60_000
    for h in far["hangars"]:
        h["id"], h["y"] = f"F{h['id']}", h["y"] + 60_000
    data = {**near, "towers": near["towers"] + far["towers"], "hangars": near["hangars"] + far["hangars"]}
    (problem,) = infeasibility(parse_instance(data))
    assert problem.startswith("towers 'f0', 'f1', 'f2'") and "and 20 more cannot be reached" in problem
    assert "reach only hangars 'H0', 'H1', 'H2', 'H3'," in problem and "'FH" not in problem
    (other,) = infeasibility(parse_instance({**data, "start_hangar": "FH0"}))
    assert other.startswith("towers '0', '1'") and "from start hangar 'FH0'" in other


def test_a_hangar_that_may_not_be_left_is_a_dead_end(paper20: Instance) -> None:
    """A hangar with max_departures 0 (built directly) is never left: as start, or as a tower's only base."""
    stuck = dataclasses.replace(paper20, max_departures=np.array([0, 4, 4]))
    assert infeasibility(stuck) == ["start hangar 'I' has max_departures 0: no route can take off"]
    data = tiny_dict()
    data["hangars"].append({"id": "H3", "x": 1000.0, "y": 0.0})
    data["towers"].append({"id": "d", "x": 1600.0, "y": 0.0, "risk": 0.5, "inspect_s": 60})
    data["towers"].append({"id": "e", "x": 700.0, "y": 0.0, "risk": 0.5, "inspect_s": 60})
    inst = parse_instance(data)
    assert infeasibility(inst) == []
    (problem,) = infeasibility(dataclasses.replace(inst, max_departures=np.array([9, 9, 0])))
    assert problem.startswith("tower 'd' cannot be reached") and "max_departures 0 are never left" in problem


@pytest.mark.parametrize("every", [8, 9, 10])
def test_no_proof_on_corridors_with_enough_hangars(every: int) -> None:
    """A hangar every 8-10 towers with 4 departures of 4 towers each: nothing is claimed."""
    inst = parse_instance(line(490, every, seed=every))
    assert infeasibility(inst) == []
    assert 0 < distance_lower_bound(inst) < math.inf


def test_paper20_bound(paper20: Instance) -> None:
    """paper20: no proof, and the bound (3880.7 m) lies between the towers' MST and the 5009.2 m optimum."""
    assert infeasibility(paper20) == []
    bound = distance_lower_bound(paper20)
    assert bound == pytest.approx(3880.73, abs=0.01) and bound <= 5009.2
    assert float(euclidean_mst(paper20.xy[:20])[2].sum()) == pytest.approx(3331.59, abs=0.01)


@st.composite
def tight_instances(draw: st.DrawFn) -> Instance:
    """A small random instance whose battery is shrunk by up to half, so that some have no route."""
    inst = draw(instances(min_towers=2, max_towers=6, max_hangars=3))
    shrink = draw(st.sampled_from([1.0, 1.0, 0.9, 0.7, 0.5]))
    return dataclasses.replace(
        inst, uav=dataclasses.replace(inst.uav, endurance_s=inst.uav.endurance_s * shrink)
    )


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=tight_instances())
def test_bounds_agree_with_the_exact_solver(inst: Instance) -> None:
    """Small random instances: no proof where the MILP finds a route, and the bound <= its optimum."""
    note(repr(instance_to_dict(inst)))
    problems = infeasibility(inst)
    try:
        result = solve_exact(inst, Weights(1, 0))
    except InfeasibleError:
        return
    assert problems == []
    assert result.proven_optimal
    assert distance_lower_bound(inst) <= result.evaluation.distance_m * (1 + 1e-9) + 1e-6


def test_hub_savings_match_the_priced_mst() -> None:
    """MST + S_1 - (K-1 largest savings) is phi(lambda) - K lambda at lambda = the (K-1)-th saving."""
    rng = np.random.default_rng(3)
    pts, near = rng.uniform(0, 1000, (40, 2)), rng.uniform(0, 300, 40)
    i, j, length = euclidean_mst(pts)
    theta = _hub_savings(i, j, length, near)
    for k in (2, 5, 12, 40):
        lam = theta[k - 2]
        rows, cols = np.concatenate([i, np.full(40, 40)]), np.concatenate([j, np.arange(40)])
        weights = np.concatenate([length, near + lam]) + 1e4  # every tree has 40 edges: shift to > 0
        priced = float(minimum_spanning_tree(coo_matrix((weights, (rows, cols)), shape=(41, 41))).sum())
        closed = length.sum() + near.min() - theta[: k - 1].sum()
        assert priced - 40 * 1e4 - k * lam == pytest.approx(closed, rel=1e-9)


points = st.lists(
    st.tuples(st.integers(0, 30), st.integers(0, 30)).map(lambda p: (p[0] * 37.5, p[1] * 37.5)),
    min_size=1,
    max_size=60,
)


@settings(max_examples=60, deadline=None)
@given(pts=points)
def test_sparse_mst_equals_the_dense_one(pts: list[tuple[float, float]]) -> None:
    """On grid points (ties, duplicates, collinear runs) the sparse MST is a spanning tree of MST length."""
    xy = np.array(pts)
    i, j, length = euclidean_mst(xy, dense_up_to=0)
    assert len(length) == len(xy) - 1
    assert length == pytest.approx(np.hypot(*(xy[i] - xy[j]).T))
    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(len(xy), len(xy)))
    assert connected_components(graph, directed=False)[0] == 1
    assert length.sum() == pytest.approx(dense_mst(xy), rel=1e-12)


@pytest.mark.parametrize(
    ("xy", "dense_up_to"),
    [
        (np.column_stack([np.linspace(0.0, 5e4, 2500) ** 1.1, np.zeros(2500)]), 2000),  # collinear, uneven
        (np.random.default_rng(4).uniform(0, 1e4, (2500, 2)), 2000),
        (np.repeat(np.random.default_rng(5).uniform(0, 1e4, (900, 2)), 3, axis=0), 0),  # each point thrice
    ],
    ids=["collinear", "random", "triples"],
)
def test_sparse_mst_on_many_points(xy: np.ndarray, dense_up_to: int) -> None:
    """Over 2000 points the default takes the sparse path, as do repeated points, matching Prim's MST."""
    assert euclidean_mst(xy, dense_up_to)[2].sum() == pytest.approx(dense_mst(xy), rel=1e-12)


def test_objective_scale_keeps_its_reference(paper20: Instance) -> None:
    """D_ref is the MST over the towers and the start hangar, coincident points joined at length 0."""
    nodes = [*range(20), paper20.start_node]
    assert Scale.of(paper20).distance_ref_m == pytest.approx(dense_mst(paper20.xy[nodes]), rel=1e-12)
    data = tiny_dict()
    data["towers"][1]["x"] = data["towers"][2]["x"] = 100.0
    inst = parse_instance(data)
    assert Scale.of(inst).distance_ref_m == pytest.approx(dense_mst(inst.xy[[0, 1, 2, 3]]), rel=1e-12)


def test_degenerate_instances_bound_to_zero() -> None:
    """Take-off and landing eating the battery, or too few departures for the sorties: bound 0.0."""
    data = tiny_dict()
    data["uav"]["takeoff_s"] = 300.0
    assert distance_lower_bound(parse_instance(data)) == 0.0
    data = tiny_dict()
    data["uav"]["max_towers_per_sortie"] = 1
    for h in data["hangars"]:
        h["max_departures"] = 1
    assert distance_lower_bound(parse_instance(data)) == 0.0
    one = {**tiny_dict(), "towers": [{"id": "a", "x": 100.0, "y": 0.0, "risk": 0.5, "inspect_s": 60}]}
    assert distance_lower_bound(parse_instance(one)) == pytest.approx(200.0)


def test_a_50000_tower_line_is_bounded_sparsely() -> None:
    """50 000 towers: no proof, a finite bound > 0, no dense matrix, far less memory than towers x hangars."""
    inst = parse_instance(line(50_000, 8, seed=7, departures=None))
    assert inst.num_hangars == 6251
    tracemalloc.start()
    try:
        problems, bound = infeasibility(inst), distance_lower_bound(inst)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert problems == [] and 0 < bound < math.inf
    assert peak < 200e6 and "dist" not in vars(inst)
