"""uq_dispatches_active_vehicle: at most one active dispatch per vehicle, enforced by the database (a
partial unique index), so racing requests on several replicas cannot fly one vehicle twice; older
duplicates an earlier check let through are failed first, saying why

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-18 09:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

ACTIVE = "status IN ('pending', 'running', 'held', 'link_lost')"


def upgrade() -> None:
    op.execute(
        "UPDATE dispatches SET status = 'failed', error = 'another dispatch of its vehicle was active: "
        f"resume it once that one ended' WHERE {ACTIVE} AND id NOT IN "
        f"(SELECT MAX(id) FROM dispatches WHERE {ACTIVE} GROUP BY vehicle_id)"
    )
    with op.batch_alter_table("dispatches", schema=None) as batch_op:
        batch_op.create_index(
            "uq_dispatches_active_vehicle",
            ["vehicle_id"],
            unique=True,
            sqlite_where=sa.text(ACTIVE),
            postgresql_where=sa.text(ACTIVE),
        )


def downgrade() -> None:
    with op.batch_alter_table("dispatches", schema=None) as batch_op:
        batch_op.drop_index("uq_dispatches_active_vehicle")
