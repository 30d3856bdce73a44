"""plans.runner and dispatches.runner renamed replica: they hold the name of the replica
(TOWERPATROL_REPLICA_NAME) that accepted the work, as siting_runs.replica does, not a dispatch runner

Revision ID: 0013
Revises: 0012
Create Date: 2026-12-19 10:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0013"
down_revision: str | None = "0012"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

TABLES = ("plans", "dispatches")


def _rename(old: str, new: str) -> None:
    for table in TABLES:
        with op.batch_alter_table(table, schema=None) as batch_op:
            batch_op.alter_column(
                old, new_column_name=new, existing_type=sa.String(length=200), existing_nullable=False
            )


def upgrade() -> None:
    _rename("runner", "replica")


def downgrade() -> None:
    _rename("replica", "runner")
