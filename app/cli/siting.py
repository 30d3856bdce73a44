"""`towerpatrol site-hangars`: site hangars for a line (paper section II), compare k by planning each
layout, and write the chosen hangars into an instance file the planner takes.

planner.siting pulls in scikit-learn and HiGHS, so it is imported inside the command: other `towerpatrol`
commands start without paying for it.
"""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from app.cli.exits import fail
from app.cli.progress import progress_bar
from planner import InstanceError, Weights, parse_instance

if TYPE_CHECKING:
    from planner.siting import LayoutResult

_K = re.compile(r"^\s*(\d+)\s*(?:\.\.\s*(\d+))?\s*$")


def parse_ks(text: str) -> list[int]:
    """'2..6', '3' or '2,4,9' into a sorted list of k values."""
    ks: set[int] = set()
    for part in text.split(","):
        m = _K.match(part)
        if not m:
            raise ValueError(f"--k {text!r}: expected N, A..B or a comma list of them")
        lo, hi = int(m[1]), int(m[2] or m[1])
        if lo < 1 or hi < lo:
            raise ValueError(f"--k {text!r}: k must be >= 1 and ranges increasing")
        ks.update(range(lo, hi + 1))
    return sorted(ks)


def _row(r: LayoutResult, label: str = "") -> str:
    d = r.to_dict()
    dist = "-" if d["distance_m"] is None else f"{d['distance_m'] / 1000:10.2f}"
    sorties = "-" if d["sorties"] is None else str(d["sorties"])
    most = max(d["departures"].values(), default=0)
    feasible = "-" if d["feasible"] is None else "yes" if d["feasible"] else "NO"
    return (
        f"{label or d['k']:>6}  {d['method']:<36} {len(d['towers_out_of_reach']):>6}  "
        f"{d['towers_planned']:>7}  {dist:>10}  {sorties:>7}  {d['hangars_used']:>4}/{d['k']:<4} "
        f"{most:>8}  {len(d['islands']):>7}  {feasible:>8}"
    )


HEADER = (
    f"{'k':>6}  {'method':<36} {'out of':>6}  {'planned':>7}  {'plan km':>10}  {'sorties':>7}  "
    f"{'used/k':<9} {'max deps':>8}  {'islands':>7}  {'feasible':>8}\n"
    f"{'':>6}  {'':<36} {'reach':>6}  {'towers':>7}"
)


def site_hangars_cmd(
    instance: Annotated[
        Path,
        typer.Argument(
            help="instance JSON (its hangars are replaced) or line CSV", exists=True, dir_okay=False
        ),
    ],
    k: Annotated[str, typer.Option("--k", help="hangar counts to compare: '2..6', '3', '2,4,9'")] = "2..6",
    candidates: Annotated[
        Path | None,
        typer.Option(
            "--candidates",
            help="CSV of allowed sites (id and x,y or lat,lon): choose k of them (p-median)",
            exists=True,
            dir_okay=False,
        ),
    ] = None,
    output: Annotated[
        Path | None,
        typer.Option(
            "-o", "--output", help="instance file for the chosen hangars (default: ./NAME-hangars.json)"
        ),
    ] = None,
    choose_k: Annotated[
        int | None,
        typer.Option("--choose", help="write this k instead of the fewest hangars that serve every tower"),
    ] = None,
    time_limit: Annotated[float, typer.Option("--time-limit", help="planner seconds per layout")] = 3.0,
    seed: Annotated[int, typer.Option("--seed")] = 0,
    max_departures: Annotated[
        int | None,
        typer.Option(
            "--max-departures", help="departures allowed per hangar (0 = unlimited; default: the instance's)"
        ),
    ] = None,
    risk: Annotated[
        float | None,
        typer.Option(
            "--risk", help="risk for line-CSV towers without one (a constant: label results synthetic)"
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the comparison as JSON")] = False,
) -> None:
    """Site hangars for k = 2..6 (k-means on tower-group centres, or p-median over candidate sites), plan
    each layout, print the comparison, and write the chosen hangars into an instance file."""
    from planner.siting import SitingError, choose, compare, plan_layout, sites_needed
    from planner.siting.compare import solver_planner
    from planner.siting.io import read_candidates, read_siting

    try:
        ks = parse_ks(k)
        problem = read_siting(instance, default_risk=risk)
        if max_departures is not None:
            if max_departures < 0:
                raise ValueError("--max-departures must be >= 0")
            problem = replace(problem, max_departures=max_departures or None)
        cands = read_candidates(candidates, problem) if candidates else None
        with progress_bar(f"siting {problem.num_towers} towers", total=len(ks) + 1, quiet=as_json) as bar:
            at = [0]

            def on_layout(i: int, k: int) -> None:
                at[0] = i
                bar.update(i, f"planning k={k}")

            def on_search(fraction: float, _best: float) -> bool:
                bar.update(at[0] + fraction)
                return True

            planner = solver_planner(Weights(), time_limit_s=time_limit, seed=seed, on_progress=on_search)
            results = compare(problem, ks, planner, candidates=cands, seed=seed, on_layout=on_layout)
            needed = None
            if not any(r.serves_all for r in results):
                fewest = sites_needed(problem, cands)
                on_layout(len(ks), fewest.k)
                needed = plan_layout(problem, fewest, planner)
    except InstanceError as exc:
        raise fail("\n  ".join([f"{instance}: invalid input", *exc.problems])) from None
    except (SitingError, ValueError) as exc:
        raise fail(str(exc)) from None

    pool = [*results, *([needed] if needed else [])]
    if choose_k is not None:
        picked = next((r for r in pool if r.layout.k == choose_k and r.serves_all), None)
        if picked is None:
            raise fail(f"--choose {choose_k}: no compared layout with {choose_k} hangars serves every tower")
    else:
        picked = choose(pool)
    written = None
    if picked is not None:
        written = output or Path(f"{problem.name}-hangars.json")
        data = problem.instance_dict(picked.layout.hangars_xy)
        parse_instance(data)  # what is written must be what the planner takes
        written.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")

    if as_json:
        out: dict[str, Any] = {
            "instance": str(instance),
            "towers": problem.num_towers,
            "layouts": [r.to_dict() for r in results],
            "needed": None if needed is None else needed.to_dict(),
            "chosen": None
            if picked is None
            else {"k": picked.layout.k, "method": picked.layout.method, "output": str(written)},
        }
        typer.echo(json.dumps(out, indent=2))
    else:
        typer.echo(
            f"{problem.name}: {problem.num_towers} towers; UAV {problem.uav.cruise_speed_mps:g} m/s, "
            f"{problem.uav.endurance_s / 60:g} min, reserve {problem.uav.reserve_fraction:.0%}; "
            f"departures per hangar: {problem.max_departures or 'unlimited'}"
        )
        typer.echo(HEADER)
        for r in results:
            typer.echo(_row(r))
        if needed is not None:
            typer.echo(_row(needed, "needed"))
        for r in [*results, *([needed] if needed else [])]:
            for line in ([r.note] if r.note else []) + [f"planner gave up on {f}" for f in r.failures]:
                typer.echo(f"  k={r.layout.k} {r.layout.method}: {line}")
        if needed is not None:
            typer.echo(
                f"fewest hangars that reach every tower in one island ({needed.layout.method}): "
                f"{needed.layout.k}"
            )
        if picked is not None:
            typer.echo(f"chosen: {picked.layout.k} hangars ({picked.layout.method}) -> {written}")
    if picked is None:
        typer.echo("no layout serves every tower with a feasible plan; nothing written", err=True)
        raise typer.Exit(1)


def register(cli: typer.Typer) -> None:
    cli.command("site-hangars")(site_hangars_cmd)
