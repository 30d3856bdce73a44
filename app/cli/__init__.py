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
    exits,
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

HELP = f"""towerpatrol: inspection planning and flight for power-line towers from hangars.

{exits.HELP}"""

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
    """Run the CLI; an exception no command handled exits INTERNAL (3) with one line on stderr (typer
    itself exits 2 on usage errors and 130 on Ctrl-C, as `exits.ExitCode` says)."""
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
        sys.exit(exits.ExitCode.INTERNAL)
