"""`towerpatrol apikey create|list|revoke`: API keys, whose secrets are shown once and stored hashed."""

from __future__ import annotations

from typing import Annotated

import typer
from sqlalchemy.orm import Session, sessionmaker

from app.cli.exits import fail
from app.db import make_engine, session_factory
from app.errors import DomainError
from app.models import ROLES
from app.services import access
from app.settings import Settings

group = typer.Typer(help="API keys for the REST API (roles: " + ", ".join(ROLES) + ").")


def _sessions() -> sessionmaker[Session]:
    return session_factory(make_engine(Settings().database_url))


@group.command("create")
def create(
    role: Annotated[str, typer.Option("--role", help="viewer, planner, dispatcher or admin")],
    name: Annotated[str, typer.Option("--name", help="who or what uses the key")] = "cli",
) -> None:
    """Create a key and print its secret (only this once)."""
    if role not in ROLES:
        raise fail(f"--role must be one of {', '.join(ROLES)}, got '{role}'")
    with _sessions().begin() as session:
        key, secret = access.create_key(session, name, role)
        typer.echo(f"created key {key.id} ({key.role}, '{key.name}'):", err=True)
    typer.echo(secret)


@group.command("list")
def list_keys() -> None:
    """List keys (never their secrets)."""
    with _sessions()() as session:
        rows, _ = access.list_keys(session, 0, 10_000)
        for k in rows:
            state = f"revoked {k.revoked_at:%Y-%m-%d}" if k.revoked_at else "active"
            typer.echo(f"{k.id:5d}  {k.role:10s}  {k.prefix}…  {state:18s}  {k.name}")


@group.command("revoke")
def revoke(key_id: Annotated[int, typer.Argument(help="the key's id (see list)")]) -> None:
    """Revoke a key; requests with it are refused from now on."""
    with _sessions().begin() as session:
        try:
            access.revoke_key(session, key_id)
        except DomainError as exc:
            raise fail(exc.detail) from None
    typer.echo(f"revoked key {key_id}")


def register(cli: typer.Typer) -> None:
    cli.add_typer(group, name="apikey")
