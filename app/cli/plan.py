"""`towerpatrol plan` and `towerpatrol evaluate`: plan an instance file, or score any route against it."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer

from app.cli.exits import fail, verdict
from app.cli.progress import Bar, progress_bar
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
from planner.baselines import PENALTY
from planner.search import Stop
from planner.solve import SOLVERS, solve
from planner.warmup import ensure_compiled

InstanceArg = Annotated[Path, typer.Argument(help="planner instance JSON (see DESIGN.md)", exists=True)]
AlphaOpt = Annotated[float, typer.Option("--alpha", help="weight of the distance term")]
BetaOpt = Annotated[float, typer.Option("--beta", help="weight of the risk term")]
RiskTermOpt = Annotated[str, typer.Option("--risk-term", help="ratio (paper eq. 3) or latency")]
JsonOpt = Annotated[bool, typer.Option("--json", help="print the result as JSON")]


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


def _route_text(route: str) -> tuple[str, str]:
    """ROUTE's text and what to call it in errors: the file's content, or ROUTE itself if it names none."""
    try:
        is_file = Path(route).is_file()
    except OSError:  # e.g. a route too long to be a file name
        is_file = False
    if not is_file:
        return route, "the route"
    try:
        return Path(route).read_text(encoding="utf-8"), route
    except (OSError, UnicodeDecodeError) as exc:
        raise fail(f"{route}: cannot be read: {exc}") from None


def read_route(route: str) -> list[str]:
    """The node ids of ROUTE: `towerpatrol plan --json`'s object (its "route"), a JSON list, or the printed
    form 'I → 4 → 12 …' (or 'I,4,12'), each given as a file or as the text itself."""
    text, name = _route_text(route)
    if text.lstrip().startswith("{"):
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise fail(f"{name}: not valid JSON: {exc}") from None
        ids = doc.get("route") if isinstance(doc, dict) else None
        if not (isinstance(ids, list) and ids and all(isinstance(i, str | int) for i in ids)):
            raise fail(
                f'{name}: a JSON object needs "route", a list of node ids (as `towerpatrol plan --json` '
                f"prints); {'its route is ' + json.dumps(ids)[:80] if ids is not None else 'it has none'}"
            )
        return parse_route([str(i) for i in ids])
    if text.lstrip().startswith("[") and '"' in text:
        try:
            return parse_route(json.loads(text))
        except json.JSONDecodeError as exc:
            raise fail(f"{name}: not valid JSON: {exc}") from None
    return parse_route(text)


def evaluate_cmd(
    instance: InstanceArg,
    route: Annotated[
        str,
        typer.Argument(
            help="the route, as a file or the text itself: what `plan --json` prints, a JSON list of node "
            "ids, or 'I → 4 → 12 …' ('I,4,12,…')",
        ),
    ],
    alpha: AlphaOpt = 1.0,
    beta: BetaOpt = 0.0,
    risk_term: RiskTermOpt = "ratio",
    as_json: JsonOpt = False,
) -> None:
    """Score any route (a plan's, the paper's printed ones) against an instance; exit 1 when infeasible."""
    inst = load(instance)
    weights = weights_of(alpha, beta, risk_term)
    nodes = read_route(route)
    try:
        ev = evaluate(inst, nodes, weights)
    except RouteError as exc:
        raise fail(str(exc)) from None
    if as_json:
        typer.echo(json.dumps(ev.to_dict(), indent=2))
    else:
        print_evaluation(ev)
    raise verdict(ev.feasible)


def shows_on(bar: Bar, offset: float = 0.0, share: float = 1.0) -> Callable[[float, float], bool]:
    """A search's progress callback that moves `bar` over `share` of its work from `offset` on, with the
    best objective so far (never cancels)."""

    def report(fraction: float, best: float) -> bool:
        bar.update(offset + share * fraction, f"best {best:.5f}" if best < PENALTY else "searching")
        return True

    return report


def plan_cmd(
    instance: InstanceArg,
    alpha: AlphaOpt = 1.0,
    beta: BetaOpt = 0.0,
    risk_term: RiskTermOpt = "ratio",
    solver: Annotated[str, typer.Option("--solver", help=f"one of: {', '.join(sorted(SOLVERS))}")] = "hgs",
    time_limit: Annotated[
        float,
        typer.Option(
            "--time-limit",
            help="seconds for the whole planning work: reading and checking the instance, bounds and "
            "search (interpreter start-up and the one-time kernel compile come before the clock)",
        ),
    ] = 2.0,
    iterations: Annotated[int | None, typer.Option("--iterations", help="stop after N iterations")] = None,
    stagnation: Annotated[
        int | None, typer.Option("--stagnation", help="stop after N iterations without improvement")
    ] = None,
    evaluations: Annotated[
        int | None,
        typer.Option("--evaluations", help="stop after N scored candidates: results independent of load"),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="random seed")] = 0,
    as_json: JsonOpt = False,
) -> None:
    """Plan a battery-feasible inspection route over every tower of an instance.

    Exits 0 with a feasible plan, 1 when there is none (proven infeasible, or none found in time)."""
    ensure_compiled()
    started = time.perf_counter()
    try:
        stop = Stop(
            time_limit_s=time_limit,
            max_iterations=iterations,
            max_stagnation=stagnation,
            max_evaluations=evaluations,
        )
    except ValueError as exc:
        raise fail(str(exc)) from None
    inst = load(instance)
    weights = weights_of(alpha, beta, risk_term)
    try:
        with progress_bar(f"planning {inst.num_towers} towers", quiet=as_json) as bar:
            result = solve(
                inst, weights, stop, seed=seed, solver=solver, started=started, on_progress=shows_on(bar)
            )
    except (ValueError, RouteError) as exc:
        raise fail(str(exc)) from None
    if as_json:
        typer.echo(json.dumps(result.to_dict(), indent=2))
    elif result.evaluation is None:
        heading = "INFEASIBLE (proven)" if result.proven_infeasible else "NO PLAN FOUND"
        typer.echo(f"{heading}:\n  " + "\n  ".join(result.reasons))
    else:
        print_evaluation(result.evaluation)
        gap = "" if result.gap is None else f", {100 * result.gap:.2f} % above it at most"
        typer.echo(f"lower bound on the distance {result.lower_bound_m:.1f} m{gap}")
    if not as_json:
        typer.echo(
            f"solver {result.solver}, seed {result.seed}, {result.iterations} iterations, "
            f"search {result.search_s:.2f} s, total {result.runtime_s:.2f} s"
        )
    raise verdict(result.feasible)


def register(cli: typer.Typer) -> None:
    cli.command("plan")(plan_cmd)
    cli.command("evaluate")(evaluate_cmd)
