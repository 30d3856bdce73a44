"""Alembic migrations: the only way the schema is made; reversible; the service refuses an old schema."""

from __future__ import annotations

import pytest
from sqlalchemy import inspect
from typer.testing import CliRunner

from app import db
from app.cli import cli
from app.errors import SchemaOutdated
from app.main import create_app
from app.models import Base
from tests.app.conftest import BOTH, service_settings

pytestmark = BOTH


def test_upgrade_makes_every_table_and_downgrade_removes_them(empty_db_url: str) -> None:
    """upgrade head creates exactly the models' tables (and on PostgreSQL the job engine's); downgrade
    base leaves only alembic_version."""
    db.upgrade(empty_db_url)
    engine = db.make_engine(empty_db_url)
    engine_tables = set()
    if engine.dialect.name == "postgresql":
        engine_tables = {f"procrastinate_{t}" for t in ("jobs", "events", "periodic_defers", "workers")}
    tables = set(Base.metadata.tables) | {"alembic_version"} | engine_tables
    assert set(inspect(engine).get_table_names()) == tables
    assert db.current_revision(engine) == db.head_revision()
    db.downgrade(empty_db_url, "base")
    engine.dispose()
    engine = db.make_engine(empty_db_url)
    assert set(inspect(engine).get_table_names()) <= {"alembic_version"}
    db.upgrade(empty_db_url)
    assert db.current_revision(engine) == db.head_revision()
    engine.dispose()


def test_migrated_schema_matches_the_models(empty_db_url: str) -> None:
    """Autogenerate finds nothing to change after upgrade: models and migrations agree."""
    from alembic.autogenerate import compare_metadata
    from alembic.runtime.migration import MigrationContext

    db.upgrade(empty_db_url)
    engine = db.make_engine(empty_db_url)
    with engine.connect() as conn:
        context = MigrationContext.configure(conn, opts={"include_object": db.ours})
        diff = compare_metadata(context, Base.metadata)
    engine.dispose()
    assert diff == []


def test_app_refuses_an_unmigrated_database(empty_db_url: str) -> None:
    """The app's startup raises SchemaOutdated on an empty database, naming the command to run."""
    from fastapi.testclient import TestClient

    app = create_app(service_settings(empty_db_url))
    with pytest.raises(SchemaOutdated, match="towerpatrol db upgrade"), TestClient(app):
        pass


def test_cli_upgrade_then_serve_refusal(empty_db_url: str) -> None:
    """`towerpatrol serve` exits 2 with a message on an old schema; `towerpatrol db upgrade` fixes it."""
    env = {"TOWERPATROL_DATABASE_URL": empty_db_url}
    refused = CliRunner().invoke(cli, ["serve", "--port", "0"], env=env)
    assert refused.exit_code == 2
    assert "schema" in refused.stderr and "towerpatrol db upgrade" in refused.stderr
    upgraded = CliRunner().invoke(cli, ["db", "upgrade"], env=env)
    assert upgraded.exit_code == 0, upgraded.output
    assert db.head_revision() in upgraded.stdout
    current = CliRunner().invoke(cli, ["db", "current"], env=env)
    assert current.stdout.count(str(db.head_revision())) == 2
