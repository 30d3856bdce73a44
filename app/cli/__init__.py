"""The `towerpatrol` command line: one typer app, one module per command group."""

from __future__ import annotations

import typer

from app.cli import apikey, compare, db, demo, mission, plan, risk, run, serve, siting, worker

cli = typer.Typer(
    help="towerpatrol: inspection planning and flight for power-line towers from hangars.",
    no_args_is_help=True,
    add_completion=False,
)


@cli.callback()
def _root() -> None:
    """Plan, evaluate, site hangars, score risk, serve the API and fly missions."""


for module in (plan, compare, risk, siting, mission, db, serve, apikey, demo, run, worker):
    module.register(cli)


def main() -> None:
    cli()
