"""dispatches.pause_requested_at: an operator's pause of a flying dispatch, through the database like an
abort (set by a pause, cleared by a continue), and the status 'paused' among the active ones of
uq_dispatches_active_vehicle (a paused dispatch still has its vehicle)

Revision ID: 0019
Revises: 0018
Create Date: 2026-12-19 09:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0019"
down_revision: str | None = "0018"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

ACTIVE_BEFORE = "status IN ('pending', 'running', 'held', 'link_lost')"
ACTIVE = "status IN ('pending', 'running', 'held', 'paused', 'link_lost')"


def _active_index(where: str) -> None:
    with op.batch_alter_table("dispatches", schema=None) as batch_op:
        batch_op.drop_index("uq_dispatches_active_vehicle")
        batch_op.create_index(
            "uq_dispatches_active_vehicle",
            ["vehicle_id"],
            unique=True,
            sqlite_where=sa.text(where),
            postgresql_where=sa.text(where),
        )


def upgrade() -> None:
    with op.batch_alter_table("dispatches", schema=None) as batch_op:
        batch_op.add_column(sa.Column("pause_requested_at", sa.DateTime(timezone=True), nullable=True))
    _active_index(ACTIVE)


def downgrade() -> None:
    # a paused dispatch runs on without its pause (the old schema cannot say paused)
    op.execute("UPDATE dispatches SET status = 'running' WHERE status = 'paused'")
    _active_index(ACTIVE_BEFORE)
    with op.batch_alter_table("dispatches", schema=None) as batch_op:
        batch_op.drop_column("pause_requested_at")
