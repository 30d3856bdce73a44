"""`towerpatrol plan` and `towerpatrol evaluate`: plan an instance file, or score any route against it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from planner import (
    Evaluation,
    Instance,
    InstanceError,
    RouteError,
    Weights,
    evaluate,
    parse_route,
    read_instance,
)
from planner.search import Stop
from planner.solve import SOLVERS, solve

InstanceArg = Annotated[Path, typer.Argument(help="planner instance JSON (see DESIGN.md)", exists=True)]
AlphaOpt = Annotated[float, typer.Option("--alpha", help="weight of the distance term")]
BetaOpt = Annotated[float, typer.Option("--beta", help="weight of the risk term")]
RiskTermOpt = Annotated[str, typer.Option("--risk-term", help="ratio (paper eq. 3) or latency")]
JsonOpt = Annotated[bool, typer.Option("--json", help="print the result as JSON")]


def fail(message: str) -> typer.Exit:
    """Print a clear error to stderr and exit with status 2."""
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(2)


def weights_of(alpha: float, beta: float, risk_term: str) -> Weights:
    try:
        return Weights(alpha, beta, risk_term)  # type: ignore[arg-type]
    except ValueError as exc:
        raise fail(str(exc)) from None


def load(path: Path) -> Instance:
    try:
        return read_instance(path)
    except InstanceError as exc:
        raise fail("\n  ".join([f"{path}: invalid instance", *exc.problems])) from None


def print_evaluation(ev: Evaluation) -> None:
    """The human-readable form of a scored route: one line per sortie, then the totals."""
    typer.echo("route: " + " → ".join(ev.route))
    for k, s in enumerate(ev.sorties, 1):
        towers = ", ".join(s.towers) or "-"
        typer.echo(
            f"  sortie {k}: {s.from_hangar} → {s.to_hangar}  towers {towers}  {s.distance_m:8.1f} m  "
            f"energy {s.energy_s:7.1f} s  reserve left {s.reserve_left_s:7.1f} s"
        )
    typer.echo(
        f"distance {ev.distance_m:.1f} m  risk ratio sum {ev.risk_ratio_sum:.4f}  "
        f"risk latency {ev.risk_latency:.1f}  objective {ev.objective:.5f} "
        f"(alpha {ev.weights.alpha}, beta {ev.weights.beta}, {ev.weights.risk_term})"
    )
    typer.echo("feasible" if ev.feasible else "INFEASIBLE:\n  " + "\n  ".join(ev.violations))


def evaluate_cmd(
    instance: InstanceArg,
    route: Annotated[str, typer.Argument(help="node ids: 'I → 4 → 12 …', 'I,4,12,…' or a JSON file")],
    alpha: AlphaOpt = 1.0,
    beta: BetaOpt = 0.0,
    risk_term: RiskTermOpt = "ratio",
    as_json: JsonOpt = False,
) -> None:
    """Score any route (the paper's printed ones included) against an instance."""
    inst = load(instance)
    weights = weights_of(alpha, beta, risk_term)
    text = Path(route).read_text(encoding="utf-8") if Path(route).is_file() else route
    try:
        nodes = json.loads(text) if text.lstrip().startswith("[") and '"' in text else parse_route(text)
        ev = evaluate(inst, parse_route(nodes), weights)
    except (RouteError, json.JSONDecodeError) as exc:
        raise fail(str(exc)) from None
    if as_json:
        typer.echo(json.dumps(ev.to_dict(), indent=2))
    else:
        print_evaluation(ev)
    raise typer.Exit(0 if ev.feasible else 1)


def plan_cmd(
    instance: InstanceArg,
    alpha: AlphaOpt = 1.0,
    beta: BetaOpt = 0.0,
    risk_term: RiskTermOpt = "ratio",
    solver: Annotated[str, typer.Option("--solver", help=f"one of: {', '.join(sorted(SOLVERS))}")] = "hgs",
    time_limit: Annotated[float, typer.Option("--time-limit", help="seconds of search")] = 2.0,
    iterations: Annotated[int | None, typer.Option("--iterations", help="stop after N iterations")] = None,
    stagnation: Annotated[
        int | None, typer.Option("--stagnation", help="stop after N iterations without improvement")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="random seed")] = 0,
    as_json: JsonOpt = False,
) -> None:
    """Plan a battery-feasible inspection route over every tower of an instance."""
    inst = load(instance)
    weights = weights_of(alpha, beta, risk_term)
    try:
        stop = Stop(time_limit_s=time_limit, max_iterations=iterations, max_stagnation=stagnation)
        result = solve(inst, weights, stop, seed=seed, solver=solver)
    except ValueError as exc:
        raise fail(str(exc)) from None
    if as_json:
        typer.echo(json.dumps(result.to_dict(), indent=2))
    else:
        print_evaluation(result.evaluation)
        typer.echo(
            f"solver {result.solver}, seed {result.seed}, {result.iterations} iterations, "
            f"{result.runtime_s:.2f} s"
        )
    raise typer.Exit(0 if result.evaluation.feasible else 1)


def register(cli: typer.Typer) -> None:
    cli.command("plan")(plan_cmd)
    cli.command("evaluate")(evaluate_cmd)
