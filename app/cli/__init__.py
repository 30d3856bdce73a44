"""The `towerpatrol` command line: one typer app, one module per command group, and `main`, which gives
every command the same exit statuses."""

from __future__ import annotations

import sys
import traceback
from typing import Annotated

import typer

from app.cli import (
    apikey,
    compare,
    db,
    demo,
    mission,
    plan,
    risk,
    run,
    serve,
    siting,
    terrain,
    warmup,
    worker,
)

HELP = """towerpatrol: inspection planning and flight for power-line towers from hangars.

Exit statuses, the same for every command:
0 success (plan, evaluate: the route is feasible);
1 a negative verdict (plan, evaluate: the route is infeasible; site-hangars: no layout serves every tower; \
fly: the dispatch did not finish);
2 bad input, or a usage error;
3 internal error: a crash, told in one line on stderr (the traceback with --debug), or for run a service \
or mock vehicle that stopped;
130 interrupted (Ctrl-C)."""

cli = typer.Typer(
    help=HELP,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
_debug = False


@cli.callback()
def _root(
    debug: Annotated[bool, typer.Option("--debug", help="on an internal error, print the traceback")] = False,
) -> None:
    """Plan, evaluate, site hangars, score risk, serve the API and fly missions."""
    global _debug
    _debug = debug


for module in (plan, compare, risk, siting, mission, db, serve, apikey, demo, terrain, run, worker, warmup):
    module.register(cli)


def main() -> None:
    """Run the CLI; an exception no command handled exits 3 with one line on stderr (typer itself exits 2
    on usage errors and 130 on Ctrl-C)."""
    try:
        cli()
    except Exception as exc:
        if _debug:
            traceback.print_exc()
        else:
            message = " ".join(str(exc).split())
            typer.echo(
                f"towerpatrol: internal error: {type(exc).__name__}{': ' + message if message else ''} "
                "(run with --debug for the traceback)",
                err=True,
            )
        sys.exit(3)
