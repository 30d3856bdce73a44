"""dispatches.continues_id: the earlier dispatch of the same plan a dispatch continues from (it flies
only the sorties that one did not finish)

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-18 08:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0007"
down_revision: str | None = "0006"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("dispatches", schema=None) as batch_op:
        batch_op.add_column(sa.Column("continues_id", sa.Integer(), nullable=True))
        batch_op.create_index(batch_op.f("ix_dispatches_continues_id"), ["continues_id"], unique=True)
        batch_op.create_foreign_key(
            batch_op.f("fk_dispatches_continues_id_dispatches"),
            "dispatches",
            ["continues_id"],
            ["id"],
            ondelete="RESTRICT",
        )


def downgrade() -> None:
    with op.batch_alter_table("dispatches", schema=None) as batch_op:
        batch_op.drop_constraint(batch_op.f("fk_dispatches_continues_id_dispatches"), type_="foreignkey")
        batch_op.drop_index(batch_op.f("ix_dispatches_continues_id"))
        batch_op.drop_column("continues_id")
