"""The paper's algorithms as baselines: decoders agree with the evaluator, searches are sound and
deterministic, and our solver is at least as good as each of them at equal evaluation budgets."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import Instance, Weights, evaluate
from planner import hgs as hgs_module
from planner.baselines import (
    BASELINES,
    PENALTY,
    Decoder,
    baseline,
    parse_solver_name,
    solver_name,
)
from planner.baselines.aco import _construct, heuristic
from planner.baselines.compare import DEFAULT_SOLVERS, compare, run_once
from planner.baselines.ga import _breed
from planner.baselines.pso import orders_of
from planner.evaluate import evaluate_nodes
from planner.kernel import KernelData
from planner.search import Monitor, Stop
from planner.solve import SOLVERS, solve
from planner.split import SplitResult
from tests.planner.strategies import instances, weights

PAPER_BUDGET = 100_000  # evaluations: the paper's GA and PSO (population 100 x 1000 iterations)


@pytest.fixture(scope="module")
def tables() -> dict[str, Any]:
    """The paper's tables from the nearest `shared/data` above the repository (a worktree sits deeper
    than the main checkout, which conftest's `paper_tables` assumes)."""
    here = Path(__file__).resolve()
    found = [p / "shared" / "data" / "paper_tables.json" for p in here.parents]
    return json.loads(next(f for f in found if f.is_file()).read_text())


def tower_order(inst: Instance, route: list[str]) -> np.ndarray:
    index = inst.node_index()
    return np.array([index[v] for v in route if v in inst.tower_ids], np.int64)


def test_paper_decoding_reproduces_the_printed_routes(paper20: Instance, tables: dict[str, Any]) -> None:
    """Decoding the tower order of each printed route the paper's way gives back that route, except the
    two rows where the paper lands at II after tower 20 although I is nearer (and the row that lists
    tower 1 twice)."""
    decoder = Decoder.of(paper20, Weights(0.5, 0.5), "paper")
    rows = [(f"alpha={r['alpha']}", r["route"]) for r in tables["table5_routes"]]
    rows += [(r["algorithm"], r["route"]) for r in tables["table6_routes"]]
    same, differ = [], []
    for label, route in rows:
        order = tower_order(paper20, route)
        if len(set(order.tolist())) < paper20.num_towers:
            continue
        ours = [paper20.node_id(v) for v in decoder.route(order)]
        (same if ours == route else differ).append(label)
    assert differ == ["alpha=0.1", "alpha=0.8"]
    assert len(same) == 12


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=instances(max_towers=8), w=weights(), data=st.data())
def test_decoders_score_as_the_evaluator(inst: Instance, w: Weights, data: st.DataObject) -> None:
    """Both decoders' scores are the evaluator's objective of the route they build (plus PENALTY per
    violation exactly when the evaluator finds it infeasible), and the split is never worse."""
    order = np.array(data.draw(st.permutations(range(inst.num_towers))), np.int64)
    scores = {}
    for name in ("paper", "split"):
        decoder = Decoder.of(inst, w, name)
        cost = float(decoder.costs(order[None, :])[0])
        ev = evaluate_nodes(inst, decoder.route(order), w)
        assert sorted(t for s in ev.sorties for t in s.towers) == sorted(inst.tower_ids)
        if ev.feasible:
            assert cost == pytest.approx(ev.objective, rel=1e-9, abs=1e-9)
        else:
            penalties = (cost - ev.objective) / PENALTY
            assert penalties >= 1 - 1e-9 and penalties == pytest.approx(round(penalties), abs=1e-6)
        scores[name] = cost
    assert scores["split"] <= scores["paper"] + 1e-9


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 12),
    ants=st.integers(1, 6),
    seed=st.integers(0, 2**32 - 1),
    zeros=st.floats(0, 0.9),
)
def test_ants_build_permutations(n: int, ants: int, seed: int, zeros: float) -> None:
    """Every ant visits every tower once, even where choice weights are zero or underflow."""
    rng = np.random.default_rng(seed)
    choice = rng.random((n + 1, n)) * (rng.random((n + 1, n)) > zeros)
    tours = _construct(choice, rng.random((ants, n)))
    assert all(sorted(t.tolist()) == list(range(n)) for t in tours)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 12), half=st.integers(1, 5), seed=st.integers(0, 2**32 - 1), pm=st.floats(0, 1))
def test_ga_children_are_permutations(n: int, half: int, seed: int, pm: float) -> None:
    """Tournament, order crossover and swap mutation keep every child a permutation of the towers."""
    rng = np.random.default_rng(seed)
    size = 2 * half
    pop = np.argsort(rng.random((size, n)), axis=1).astype(np.int64)
    children = _breed(
        pop,
        rng.random(size),
        rng.integers(size, size=(size, 2)),
        rng.random(half) < 0.7,
        np.sort(rng.integers(n, size=(half, 2)), axis=1),
        rng.random((size, n)) < pm,
        rng.integers(n, size=(size, n)),
    )
    assert all(sorted(c.tolist()) == list(range(n)) for c in children)


def test_ga_without_mutation_keeps_the_winners_slices() -> None:
    """Order crossover keeps the first parent's genes between the cuts in place and fills the rest in the
    other parent's order from after the second cut; a cut over the whole order copies the parent."""
    pop = np.array([[0, 1, 2, 3, 4], [4, 3, 2, 1, 0]], np.int64)
    entrants = np.array([[0, 0], [1, 1]], np.int64)
    no = np.zeros((2, 5), np.bool_)
    children = _breed(pop, np.zeros(2), entrants, np.array([True]), np.array([[1, 2]]), no, no.astype(int))
    assert children.tolist() == [[3, 1, 2, 0, 4], [1, 3, 2, 4, 0]]
    whole = _breed(pop, np.zeros(2), entrants, np.array([True]), np.array([[0, 4]]), no, no.astype(int))
    assert whole.tolist() == pop.tolist()


def test_random_keys_sort_towers() -> None:
    """A particle's order lists the towers by rising key."""
    keys = np.array([[0.9, 0.1, 0.5], [0.2, 0.3, 0.1]])
    assert orders_of(keys).tolist() == [[1, 2, 0], [2, 0, 1]]


def test_improved_heuristic_weighs_risk_ratio(paper20: Instance) -> None:
    """The improved heuristic is (P_j / P_i) / d_ij; the plain one 1 / d_ij; the start hangar row uses
    P_i = 1."""
    plain, improved = heuristic(paper20, False), heuristic(paper20, True)
    i, j, n = 3, 0, paper20.num_towers
    assert plain[i, j] == pytest.approx(1 / paper20.dist[i, j])
    assert improved[i, j] == pytest.approx(paper20.risk[j] / paper20.risk[i] / paper20.dist[i, j])
    assert improved[n, j] == pytest.approx(paper20.risk[j] / paper20.dist[paper20.start_node, j])


@pytest.mark.parametrize("name", list(BASELINES))
def test_baseline_is_deterministic_feasible_and_within_budget(paper20: Instance, name: str) -> None:
    """Each baseline spends exactly its evaluation budget, gives the same route for the same seed, returns
    a feasible route whose evaluator objective is its best recorded value, and its history only falls."""
    w = Weights(0.5, 0.5)
    stop = Stop(time_limit_s=None, max_evaluations=2_050)
    a = run_once(paper20, w, name, stop, seed=3)
    b = run_once(paper20, w, name, stop, seed=3)
    assert a.evaluations == 2_050 and a.evaluation.route == b.evaluation.route
    assert a.evaluation.feasible
    values = [f for _, _, f in a.history]
    assert values == sorted(values, reverse=True)
    assert values[-1] == pytest.approx(a.evaluation.objective)


def test_paper_iterations_bound_the_baselines(paper20: Instance) -> None:
    """Registered baselines stop at the paper's iteration counts; uncapped ones run until the Stop."""
    stop = Stop(time_limit_s=None, max_evaluations=60_000)
    capped = run_once(paper20, Weights(), "aco", stop, seed=0, paper_iterations=True)
    free = run_once(paper20, Weights(), "aco", stop, seed=0)
    assert capped.iterations == 500 and capped.evaluations == 500 * 100 + 1
    assert free.evaluations == 60_000 and free.iterations > 500


def test_solve_runs_a_baseline_by_name(paper20: Instance) -> None:
    """`solve` accepts the registered baseline names and scores their routes with the evaluator."""
    assert {"aco", "aco-improved", "ga", "pso", "aco+split", "ga+split", "pso+split"} <= set(SOLVERS)
    stop = Stop(time_limit_s=None, max_iterations=5)
    result = solve(paper20, Weights(0.3, 0.7), stop, seed=1, solver="pso")
    assert result.solver == "pso" and result.iterations == 5
    again = evaluate(paper20, list(result.evaluation.route), Weights(0.3, 0.7))
    assert again.objective == pytest.approx(result.evaluation.objective) and again.feasible


def test_names_and_bad_arguments(paper20: Instance) -> None:
    """Baseline names round-trip, and unknown algorithms or decoders are refused by name."""
    assert parse_solver_name(solver_name("ga", "split")) == ("ga", "split")
    assert parse_solver_name("aco-improved") == ("aco-improved", "paper")
    with pytest.raises(ValueError, match="'sa' is not a baseline"):
        parse_solver_name("sa")
    with pytest.raises(ValueError, match="unknown baseline 'sa'"):
        baseline("sa", "paper")
    with pytest.raises(ValueError, match="unknown decoder 'best'"):
        Decoder.of(paper20, Weights(), "best")  # type: ignore[arg-type]


def test_evaluation_budget_stops_our_solver(paper20: Instance) -> None:
    """A Stop with only an evaluation budget is valid; our solver stops within one education of it."""
    monitor = Monitor(Stop(time_limit_s=None, max_evaluations=30_000))
    SOLVERS["hgs"](paper20, Weights(), monitor, np.random.default_rng(0))
    assert 30_000 <= monitor.evaluations < 60_000 and monitor.fraction() == 1.0
    with pytest.raises(ValueError, match="max_evaluations must be >= 1"):
        Stop(max_evaluations=0)


def test_compare_summarises_runs(paper20: Instance) -> None:
    """With several seeds each summary's best <= mean <= worst, over feasible runs of that solver."""
    stop = Stop(time_limit_s=None, max_evaluations=1_000)
    summaries = compare(paper20, Weights(0.5, 0.5), ["hgs", "ga+split"], stop, seeds=[0, 1, 2])
    for s in summaries:
        assert len(s.runs) == 3 and s.feasible_runs == 3
        assert s.best_objective <= s.mean_objective <= s.worst_objective
        assert s.best.evaluation.objective == s.best_objective
    with pytest.raises(ValueError, match="unknown solver 'lkh'"):
        compare(paper20, Weights(), ["hgs", "lkh"], stop)


@pytest.mark.parametrize("alpha", [round(0.1 * k, 1) for k in range(11)])
def test_ours_at_least_as_good_on_fewer_decodes(
    paper20: Instance, alpha: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At every (alpha, beta) of Table 5, our solver after 100 iterations (seed 0) is at least as good as
    every baseline given the paper's budget of 100 000 decoded orders, although ours decoded fewer orders
    (split calls; its local-search moves are not decodes)."""
    w = Weights(alpha, round(1 - alpha, 1))
    decodes = 0
    original = hgs_module.split

    def counted(data: KernelData, order: np.ndarray, *args: Any, **kwargs: Any) -> SplitResult:
        nonlocal decodes
        decodes += 1
        return original(data, order, *args, **kwargs)

    monkeypatch.setattr(hgs_module, "split", counted)
    ours = run_once(paper20, w, "hgs", Stop(time_limit_s=None, max_iterations=100), seed=0)
    assert ours.evaluation.feasible and 0 < decodes < PAPER_BUDGET
    budget = Stop(time_limit_s=None, max_evaluations=PAPER_BUDGET)
    for name in DEFAULT_SOLVERS[1:]:
        theirs = run_once(paper20, w, name, budget, seed=0)
        assert theirs.evaluations == PAPER_BUDGET
        assert ours.evaluation.objective <= theirs.evaluation.objective + 1e-12, (name, theirs.evaluation)
