"""The job engine's tables on PostgreSQL: Procrastinate's schema, as the installed version ships it
(`procrastinate.schema.SchemaManager.get_schema`; the dependency is pinned to one minor version, and a
new one comes with a migration that applies Procrastinate's own migration files). SQLite deployments
run their jobs on this machine (`app.jobs.local`) and get nothing here.

Revision ID: 0010
Revises: 0009
Create Date: 2026-12-18 10:45:00
"""

from collections.abc import Sequence

from alembic import op

revision: str = "0010"
down_revision: str | None = "0009"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

DROP = """
DO $$
DECLARE f regprocedure;
BEGIN
    FOR f IN SELECT oid::regprocedure FROM pg_proc WHERE proname LIKE 'procrastinate\\_%' LOOP
        EXECUTE 'DROP FUNCTION ' || f::text || ' CASCADE';
    END LOOP;
END $$;
DROP TABLE IF EXISTS procrastinate_events, procrastinate_periodic_defers, procrastinate_jobs,
    procrastinate_workers CASCADE;
DROP TYPE IF EXISTS procrastinate_job_to_defer_v1, procrastinate_job_event_type, procrastinate_job_status;
"""


def upgrade() -> None:
    if op.get_bind().dialect.name != "postgresql":
        return
    from procrastinate.schema import SchemaManager

    _execute(SchemaManager.get_schema())


def downgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        _execute(DROP)


def _execute(script: str) -> None:
    """A script through the driver's cursor without parameters: its PL/pgSQL quotes `%` as text, which
    a statement with (even empty) parameters would read as placeholders."""
    cursor = op.get_bind().connection.dbapi_connection.cursor()  # type: ignore[union-attr]
    try:
        cursor.execute(script)
    finally:
        cursor.close()
