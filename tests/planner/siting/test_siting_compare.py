"""Layouts compared by planning them: out-of-reach towers, plan cost, candidate sites, the choice."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner import Evaluation, Instance, Weights, evaluate, parse_instance
from planner.siting import SitingError, choose, compare, sites_needed
from planner.siting.compare import solver_planner
from planner.siting.io import parse_candidates, parse_line_csv, read_siting
from planner.siting.islands import hangar_islands

PAPER20 = Path(__file__).parents[3] / "planner" / "instances" / "paper20.json"
PLAN = solver_planner(Weights(), time_limit_s=0.5, seed=0)


@pytest.fixture(scope="module")
def paper20_results() -> list:
    return compare(read_siting(PAPER20), [2, 3], PLAN)


def test_paper20_layouts_are_planned_feasibly(paper20_results: list) -> None:
    """k = 2 and 3 on the paper's towers reach every tower and the planner finds feasible plans."""
    for r in paper20_results:
        assert r.serves_all
        d = r.to_dict()
        assert d["towers_out_of_reach"] == [] and d["feasible"] is True and d["towers_planned"] == 20
        assert sum(d["departures"].values()) == d["sorties"]
        assert max(d["departures"].values()) <= 4  # the instance's limit is kept


def test_chosen_layout_writes_a_valid_instance(paper20_results: list) -> None:
    """The choice is the fewest hangars serving everything, and its instance passes parse_instance."""
    picked = choose(paper20_results)
    assert picked is not None and picked.layout.k == 2
    inst = parse_instance(read_siting(PAPER20).instance_dict(picked.layout.hangars_xy))
    assert inst.num_hangars == 2 and inst.num_towers == 20
    assert list(inst.max_departures) == [4, 4]


# a straight line of 40 towers, 1 km apart: one hangar reaches towers within 14.64 km
LINE = "id,x,y\n" + "".join(f"T{i},{i * 1000.0},0\n" for i in range(40))
REACH_M = (2280 * 0.8 - 360) * 20 / 2


class Recorder:
    """A stand-in planner that records the instances it is given and scores one naive route for each
    (start hangar, every tower in order, start hangar): the siting logic is tested without the solver."""

    def __init__(self) -> None:
        self.seen: list[Instance] = []

    def __call__(self, inst: Instance) -> Evaluation:
        self.seen.append(inst)
        start = inst.hangar_ids[inst.start]
        return evaluate(inst, [start, *inst.tower_ids, start], Weights())


def test_far_towers_are_reported_out_of_reach() -> None:
    """On a 39 km line one hangar cannot reach every tower: exactly the far ones are named, others planned."""
    problem = parse_line_csv(LINE, default_risk=0.5)
    rec = Recorder()
    [one] = compare(problem, [1], rec)
    d = one.to_dict()
    hx = d["hangars"][0]["x"]
    assert set(d["towers_out_of_reach"]) == {f"T{i}" for i in range(40) if abs(i * 1000.0 - hx) > REACH_M}
    assert 0 < len(d["towers_out_of_reach"]) < 40
    [planned] = rec.seen
    assert planned.num_towers + len(d["towers_out_of_reach"]) == 40
    assert not one.serves_all


def test_unlinked_hangars_are_planned_as_islands() -> None:
    """Hangars 60 km apart cannot be flown between: each island is planned apart and the layout does not
    count as serving the line with one route."""
    text = "id,x,y\n" + "".join(f"A{i},{i * 500.0},0\n" for i in range(5))
    text += "".join(f"B{i},{60000 + i * 500.0},0\n" for i in range(5))
    problem = parse_line_csv(text, default_risk=0.5)
    rec = Recorder()
    [two] = compare(problem, [2], rec)
    assert not two.out_of_reach
    assert sorted(len(i.tower_ids) for i in rec.seen) == [5, 5]
    assert [len(i) for i in two.islands] == [1, 1]
    assert not two.serves_all and "2 islands" in two.note


def test_sites_needed_reaches_every_tower_in_one_island() -> None:
    """The fewest hangars reaching all 40 towers (two) come from the set cover and form one island."""
    problem = parse_line_csv(LINE, default_risk=0.5)
    layout = sites_needed(problem)
    assert layout.k == 2  # 39 km is wider than one 29.3 km reach disc
    inst, out = problem.served_instance(layout.hangars_xy)
    assert len(out) == 0 and inst is not None and inst.num_towers == 40
    assert hangar_islands(inst).max() == 0


def test_candidate_sites_p_median() -> None:
    """With candidate sites, k of them are chosen by the p-median; too few sites say how many are needed."""
    problem = parse_line_csv(LINE, default_risk=0.5)
    text = "id,x,y\n" + "".join(f"S{j},{j * 5000.0},500\n" for j in range(9))
    cands = parse_candidates(text, problem)
    results = compare(problem, [1, 2, 3], Recorder(), candidates=cands)
    assert "at least 2 are needed" in results[0].note and not results[0].plans
    for r in results[1:]:
        assert not r.out_of_reach
        assert set(r.layout.candidate_ids) <= {f"S{j}" for j in range(9)}


def test_k_larger_than_groups_or_candidates_is_refused() -> None:
    """k above the number of tower groups (or of candidate sites) is refused before any planning."""
    problem = read_siting(PAPER20)
    with pytest.raises(SitingError, match=r"k=8 is larger than the number of tower groups \(7"):
        compare(problem, [3, 8], PLAN)
    cands = parse_candidates("id,x,y\nA,0,0\nB,500,500\n", problem)
    with pytest.raises(SitingError, match=r"number of candidate sites \(2\)"):
        compare(problem, [3], PLAN, candidates=cands)


def test_wgs84_line_keeps_geography() -> None:
    """A lat/lon line gives a WGS84 instance whose towers keep their coordinates."""
    text = "seq,lat,lon\n" + "".join(f"{i},{-16.5 + i * 0.003},{-67.9}\n" for i in range(12))
    problem = parse_line_csv(text, default_risk=0.4)
    [r] = compare(problem, [2], Recorder())
    assert not r.out_of_reach and len(r.islands) == 1
    data = problem.instance_dict(r.layout.hangars_xy)
    assert data["crs"] == "wgs84" and data["towers"][3]["lat"] == pytest.approx(-16.491)
    inst = parse_instance(data)
    assert np.all(inst.risk == 0.4)


def test_planner_giving_up_is_reported_not_raised() -> None:
    """When the planner finds no plan for an island, the layout says so and counts as not serving."""

    def gives_up(inst: Instance) -> Evaluation:
        raise RuntimeError("no start order could be split into feasible sorties")

    problem = parse_line_csv(LINE, default_risk=0.5)
    [r] = compare(problem, [2], gives_up)
    d = r.to_dict()
    assert d["feasible"] is False and not r.serves_all
    assert "no start order" in d["planner_failures"][0] and d["distance_m"] is None
