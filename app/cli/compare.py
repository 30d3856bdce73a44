"""`towerpatrol compare`: our solver against the paper's algorithms on one instance, as in Table 6 and
Fig. 5 of the paper (route, distance, risk sum, objective, feasible, time; convergence curves)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from app.cli.exits import fail
from app.cli.plan import AlphaOpt, BetaOpt, InstanceArg, RiskTermOpt, load, weights_of
from app.cli.progress import progress_bar
from planner.baselines import PENALTY
from planner.baselines.compare import DEFAULT_SOLVERS, Summary, check_names, compare
from planner.search import Stop

ROUTE_WIDTH = 48


def short_route(route: tuple[str, ...], full: bool) -> str:
    """The paper's notation 'I → 4 → …'; cut at a stop to at most ROUTE_WIDTH characters unless `full`."""
    text = " → ".join(route)
    if full or len(text) <= ROUTE_WIDTH:
        return text
    cut = text.rfind(" → ", 0, ROUTE_WIDTH - 4)
    return text[:cut] + " → …"


def table(summaries: list[Summary], full_route: bool) -> list[str]:
    """Text rows of the comparison; with several runs, best, mean and worst objective per solver."""
    many = len(summaries[0].runs) > 1
    head = ["algorithm", "route", "distance m", "risk sum"]
    head += ["best f", "mean f", "worst f"] if many else ["objective"]
    head += ["feasible", "time s", "to best s"]
    rows = [head]
    for s in summaries:
        ev = s.best.evaluation
        row = [s.solver, short_route(ev.route, full_route)]
        row += [f"{ev.distance_m:.1f}", f"{ev.risk_ratio_sum:.4f}"]
        if many:
            row += [f"{s.best_objective:.5f}", f"{s.mean_objective:.5f}", f"{s.worst_objective:.5f}"]
            row.append(f"{s.feasible_runs}/{len(s.runs)}")
        else:
            row += [f"{ev.objective:.5f}", "yes" if ev.feasible else "NO"]
        row += [f"{s.mean_runtime_s:.2f}", f"{s.best.time_to_best_s:.2f}"]
        rows.append(row)
    widths = [max(len(r[c]) for r in rows) for c in range(len(head))]
    align = [str.ljust, str.ljust] + [str.rjust] * (len(head) - 2)
    return ["  ".join(f(cell, w) for f, cell, w in zip(align, r, widths, strict=True)) for r in rows]


def plot(summaries: list[Summary], path: Path, title: str) -> None:
    """Convergence curves like the paper's Fig. 5: best feasible objective against time, every run; one
    colour per algorithm, dashed when it decodes the paper's way, solid through our split."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 5.5))
    colours = plt.get_cmap("tab10")
    families = sorted({s.solver.partition("+")[0] for s in summaries})
    for s in summaries:
        family, plus, _ = s.solver.partition("+")
        colour = colours(families.index(family) % 10)
        dashes = "-" if plus or family == "hgs" else "--"
        for i, run in enumerate(s.runs):
            points = [(t, f) for t, _, f in run.history if f < PENALTY]
            if not points:
                continue
            times = [t for t, _ in points] + [run.runtime_s]
            values = [f for _, f in points] + [points[-1][1]]
            label = s.solver if i == 0 else None
            ax.step(times, values, dashes, where="post", color=colour, alpha=0.8, lw=1.4, label=label)
    ax.set_xscale("log")
    ax.set_xlabel("time (s, log scale)")
    ax.set_ylabel("best objective f")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def compare_cmd(
    instance: InstanceArg,
    alpha: AlphaOpt = 0.5,
    beta: BetaOpt = 0.5,
    risk_term: RiskTermOpt = "ratio",
    time_limit: Annotated[float, typer.Option("--time-limit", help="seconds per run of each solver")] = 1.0,
    runs: Annotated[int, typer.Option("--runs", help="runs per solver, seeds 0..K-1")] = 1,
    solvers: Annotated[
        str | None,
        typer.Option("--solvers", help=f"comma-separated, from {', '.join(DEFAULT_SOLVERS)} [default: all]"),
    ] = None,
    paper_iterations: Annotated[
        bool,
        typer.Option("--paper-iterations", help="stop the baselines at the paper's iteration counts too"),
    ] = False,
    plot_file: Annotated[
        Path | None, typer.Option("--plot", help="write convergence curves (objective vs time) to FILE.png")
    ] = None,
    full_route: Annotated[bool, typer.Option("--full-route", help="print routes in full")] = False,
) -> None:
    """Our solver against the paper's algorithms (each decoded the paper's way and through our split)."""
    inst = load(instance)
    weights = weights_of(alpha, beta, risk_term)
    names = list(DEFAULT_SOLVERS) if solvers is None else [n.strip() for n in solvers.split(",") if n.strip()]
    if runs < 1:
        raise fail("--runs must be >= 1")
    if not names:
        raise fail("--solvers names no solver")
    try:
        check_names(names)
        stop = Stop(time_limit_s=time_limit)
    except ValueError as exc:
        raise fail(str(exc)) from None
    if plot_file is not None:
        if plot_file.suffix.lower() != ".png":
            raise fail(f"--plot {plot_file}: the file name must end in .png")
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise fail("--plot needs matplotlib: pip install 'towerpatrol[bench]'") from None
    try:
        with progress_bar(f"comparing {len(names)} solvers") as bar:
            summaries = compare(
                inst,
                weights,
                names,
                stop,
                range(runs),
                paper_iterations,
                bar.update,
            )
    except RuntimeError as exc:
        raise fail(str(exc)) from None
    typer.echo(
        f"{inst.name}: {inst.num_towers} towers, {inst.num_hangars} hangars; alpha {weights.alpha}, "
        f"beta {weights.beta}, {weights.risk_term}; {time_limit:g} s per run, {runs} run(s) per solver"
    )
    for line in table(summaries, full_route):
        typer.echo(line)
    if plot_file is not None:
        plot(summaries, plot_file, f"{inst.name}, alpha {weights.alpha}, beta {weights.beta}")
        typer.echo(f"convergence plot: {plot_file}")


def register(cli: typer.Typer) -> None:
    cli.command("compare")(compare_cmd)
