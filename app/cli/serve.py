"""`towerpatrol serve`: the REST API with its job queue and nightly scheduler, under uvicorn."""

from __future__ import annotations

from typing import Annotated

import typer
import uvicorn

from app.cli.db import migrated_engine
from app.main import create_app
from app.settings import Settings


def serve(
    host: Annotated[str, typer.Option(help="address to listen on")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="port to listen on", min=0, max=65535)] = 8000,
) -> None:
    """Serve the API (OpenAPI at /docs); refuses to start on an outdated database schema."""
    settings = Settings()
    migrated_engine(settings.database_url).dispose()
    uvicorn.run(create_app(settings), host=host, port=port, log_level="info")


def register(cli: typer.Typer) -> None:
    cli.command("serve")(serve)
