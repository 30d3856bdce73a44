"""`towerpatrol demo load`: the demo datasets (paper20 on the map, the real OSM line with SYNTHETIC risk,
the paper's UAV, vehicles sim-1, sim-2 and sim-3), each loaded once."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated

import typer

from app.cli.db import migrated_engine
from app.cli.exits import fail
from app.errors import DomainError
from app.services.demo import DEFAULT_VEHICLE_URLS, DemoDataMissing, DemoReport, load_demo
from app.settings import Settings

group = typer.Typer(help="Demo data: paper20 placed on a real map and the real 499-tower line.")


def load_into(url: str, vehicle_urls: Sequence[str]) -> DemoReport:
    """Load the demo into a migrated database; a clear error and exit status 2 when it cannot."""
    engine = migrated_engine(url)
    try:
        return load_demo(engine, vehicle_urls=vehicle_urls)
    except DemoDataMissing as exc:
        raise fail(str(exc)) from None
    except DomainError as exc:
        raise fail(exc.detail) from None
    finally:
        engine.dispose()


@group.command("load")
def load(
    vehicle_url: Annotated[
        list[str] | None,
        typer.Option(
            "--vehicle-url",
            help="connection URL of a demo vehicle: the first sim-1's, the next sim-2's, ... (default: "
            + ", ".join(DEFAULT_VEHICLE_URLS)
            + ")",
        ),
    ] = None,
) -> None:
    """Load the demo datasets that are not in the database yet (run `db upgrade` first)."""
    report = load_into(Settings().database_url, vehicle_url or DEFAULT_VEHICLE_URLS)
    for name in report.created:
        typer.echo(f"loaded {name}")
    for name in report.skipped:
        typer.echo(f"exists {name}")


def register(cli: typer.Typer) -> None:
    cli.add_typer(group, name="demo")
