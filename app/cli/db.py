"""`towerpatrol db upgrade|downgrade|current`: apply or inspect the Alembic migrations."""

from __future__ import annotations

from typing import Annotated

import typer
from sqlalchemy import Engine

from app import db
from app.cli.exits import fail
from app.errors import SchemaOutdated
from app.settings import Settings

group = typer.Typer(help="Database schema: Alembic migrations are the only way it is made or changed.")


def migrated_engine(url: str) -> Engine:
    """An engine on `url` if its schema is at the newest migration; otherwise the error (naming the
    command that fixes it) on stderr and exit status 2, for the commands that need the schema."""
    engine = db.make_engine(url)
    try:
        db.check_schema(engine)
    except SchemaOutdated as exc:
        engine.dispose()
        raise fail(str(exc)) from None
    return engine


@group.command("upgrade")
def upgrade(revision: Annotated[str, typer.Argument(help="target revision")] = "head") -> None:
    """Apply migrations up to REVISION (default: the newest)."""
    url = Settings().database_url
    db.upgrade(url, revision)
    typer.echo(f"database at revision {db.current_revision(db.make_engine(url))}")


@group.command("downgrade")
def downgrade(revision: Annotated[str, typer.Argument(help="target revision, e.g. -1 or base")]) -> None:
    """Undo migrations down to REVISION."""
    url = Settings().database_url
    db.downgrade(url, revision)
    typer.echo(f"database at revision {db.current_revision(db.make_engine(url)) or 'base (empty)'}")


@group.command("current")
def current() -> None:
    """Show the database's revision and the newest one the code has."""
    engine = db.make_engine(Settings().database_url)
    typer.echo(f"database: {db.current_revision(engine) or 'none'}  code: {db.head_revision()}")


def register(cli: typer.Typer) -> None:
    cli.add_typer(group, name="db")
