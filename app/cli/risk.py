"""`towerpatrol risk train|score|report|synth`: the tower risk model on CSV tables and JSON model files.

planner.risk pulls in scikit-learn (seconds to import), so it is imported inside the commands: every other
`towerpatrol` command starts without paying for it.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from app.cli.exits import fail

if TYPE_CHECKING:
    from planner.risk import RiskModel

risk_app = typer.Typer(
    help="Tower risk probabilities: naive Bayes over six influence factors (paper III).", no_args_is_help=True
)

TableArg = Annotated[
    Path,
    typer.Argument(help="decision table CSV (header: see planner/risk/io.py)", exists=True, dir_okay=False),
]
ModelArg = Annotated[
    Path, typer.Argument(help="risk model JSON written by 'risk train'", exists=True, dir_okay=False)
]
JsonOpt = Annotated[bool, typer.Option("--json", help="print JSON")]


def _thresholds(specs: list[str]) -> dict[str, list[float]]:
    """--thresholds slope_deg=5,15,30 (repeatable) into {factor: [thresholds]}."""
    from planner.risk import FACTOR_NAMES

    out: dict[str, list[float]] = {}
    for spec in specs:
        name, sep, values = spec.partition("=")
        if not sep or name.strip() not in FACTOR_NAMES:
            raise fail(
                f"--thresholds {spec!r}: expected FACTOR=T1,T2,... with FACTOR one of "
                f"{', '.join(FACTOR_NAMES[:-1])}"
            )
        try:
            out[name.strip()] = [float(v) for v in values.split(",") if v.strip()]
        except ValueError:
            raise fail(f"--thresholds {spec!r}: thresholds must be numbers") from None
    return out


def _load_model(path: Path) -> RiskModel:
    from planner.risk import RiskInputError
    from planner.risk.io import read_model

    try:
        return read_model(path)
    except RiskInputError as exc:
        raise fail("\n  ".join(exc.problems)) from None


def _print_metrics(title: str, m: dict[str, Any]) -> None:
    auc = "n/a" if m.get("roc_auc") is None else f"{m['roc_auc']:.3f}"
    typer.echo(f"{title} ({m['method']}, {m['records']} records)")
    typer.echo(
        f"  accuracy {m['accuracy']:.3f}  ROC AUC {auc}  log loss {m['log_loss']:.3f}  Brier {m['brier']:.3f}"
    )
    typer.echo("  reliability:  P_H bin     count  mean P_H  observed abnormal rate")
    for row in m["reliability"]:
        typer.echo(
            f"            [{row['p_from']:.1f}, {row['p_to']:.1f})  {row['count']:6d}  "
            f"{row['mean_predicted']:8.3f}  {row['observed_abnormal_rate']:8.3f}"
        )


@risk_app.command("train")
def train_cmd(
    table: TableArg,
    output: Annotated[Path, typer.Option("-o", "--output", help="where to write the model JSON")],
    bins: Annotated[int, typer.Option("--bins", help="quantile intervals per continuous factor")] = 4,
    thresholds: Annotated[
        list[str] | None,
        typer.Option("--thresholds", help="FACTOR=T1,T2,... fixed interval thresholds (repeatable)"),
    ] = None,
    alpha: Annotated[float, typer.Option("--alpha", help="Laplace smoothing")] = 1.0,
    folds: Annotated[int, typer.Option("--folds", help="stratified cross-validation folds")] = 5,
    seed: Annotated[int, typer.Option("--seed", help="cross-validation shuffle seed")] = 0,
) -> None:
    """Train the model on a decision table, cross-validate it, and save it as JSON."""
    from planner.risk import RiskInputError, TrainConfig, train
    from planner.risk.io import format_model, read_table

    try:
        config = TrainConfig(n_bins=bins, thresholds=_thresholds(thresholds or []), alpha=alpha)
        model = train(read_table(table), config, folds=folds, seed=seed, source=table.name)
    except (RiskInputError, ValueError) as exc:
        problems = exc.problems if isinstance(exc, RiskInputError) else [str(exc)]
        raise fail("\n  ".join(problems)) from None
    output.write_text(format_model(model), encoding="utf-8")
    n0, n1 = model.class_counts
    typer.echo(f"model {model.version}: {n0 + n1} records ({n1} abnormal, {n0} normal) -> {output}")
    _print_metrics("cross-validated", model.metrics["cross_validation"])


@risk_app.command("score")
def score_cmd(
    model: ModelArg,
    towers: Annotated[
        Path, typer.Argument(help="towers CSV: tower_id and the six factors", exists=True, dir_okay=False)
    ],
    as_json: JsonOpt = False,
) -> None:
    """Print P_H (high-risk probability) per tower as CSV (tower_id,p_high) or JSON."""
    from planner.risk import RiskInputError, score
    from planner.risk.io import read_table

    nb = _load_model(model)
    try:
        scores = score(nb, read_table(towers, with_state=False))
    except RiskInputError as exc:
        raise fail("\n  ".join(exc.problems)) from None
    if as_json:
        typer.echo(
            json.dumps({"model_version": nb.version, "scores": [s.to_dict() for s in scores]}, indent=2)
        )
        return
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["tower_id", "p_high"])
    writer.writerows([s.tower_id or "", f"{s.p_high:.6f}"] for s in scores)
    typer.echo(out.getvalue(), nl=False)


@risk_app.command("report")
def report_cmd(model: ModelArg, table: TableArg, as_json: JsonOpt = False) -> None:
    """The model's intervals and likelihoods, its cross-validated metrics, and its metrics on TABLE."""
    from planner.risk import FACTOR_NAMES, RiskInputError, assess
    from planner.risk.io import read_table
    from planner.risk.quantise import describe_intervals

    nb = _load_model(model)
    try:
        on_table = assess(nb, read_table(table))
    except RiskInputError as exc:
        raise fail("\n  ".join(exc.problems)) from None
    if as_json:
        typer.echo(json.dumps({"model": nb.to_dict(), "on_table": on_table}, indent=2))
        return
    n0, n1 = nb.class_counts
    typer.echo(f"model {nb.version} (trained on {nb.source or 'records'}: {n1} abnormal, {n0} normal)")
    typer.echo("factor intervals and P(interval | abnormal) / P(interval | normal):")
    for i, name in enumerate(FACTOR_NAMES):
        ratios = nb.log_likelihood[i][1] - nb.log_likelihood[i][0]
        cells = "  ".join(
            f"{iv}: {math.exp(r):.2f}"
            for iv, r in zip(describe_intervals(i, nb.bins[i]), ratios, strict=True)
        )
        typer.echo(f"  {name:24s} {cells}")
    if "cross_validation" in nb.metrics:
        _print_metrics("cross-validated", nb.metrics["cross_validation"])
    _print_metrics(f"on {table.name}", on_table)


@risk_app.command("synth")
def synth_cmd(
    output: Annotated[Path, typer.Option("-o", "--output", help="where to write the CSV")],
    records: Annotated[int, typer.Option("--records", help="the paper's table has 372")] = 372,
    abnormal: Annotated[int, typer.Option("--abnormal", help="the paper's table has 189")] = 189,
    seed: Annotated[int, typer.Option("--seed")] = 0,
    missing: Annotated[float, typer.Option("--missing", help="probability a factor value is blank")] = 0.0,
) -> None:
    """Write a SYNTHETIC decision table of the paper's shape (generating model: planner/risk/synthetic.py)."""
    from planner.risk.io import format_table
    from planner.risk.synthetic import synthetic_records

    try:
        recs = synthetic_records(records, abnormal, seed=seed, missing_fraction=missing)
    except ValueError as exc:
        raise fail(str(exc)) from None
    output.write_text(format_table(recs), encoding="utf-8")
    typer.echo(f"SYNTHETIC decision table: {records} records, {abnormal} abnormal, seed {seed} -> {output}")


def register(cli: typer.Typer) -> None:
    cli.add_typer(risk_app, name="risk")
