"""plans.request: what a plan's job builds its planner instance of, so that a request does not build
it; plans.instance is null until the job has

Revision ID: 0012
Revises: 0011
Create Date: 2026-12-18 11:15:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0012"
down_revision: str | None = "0011"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.add_column(sa.Column("request", sa.JSON(), nullable=True))
        batch_op.alter_column("instance", existing_type=sa.JSON(), nullable=True)


def downgrade() -> None:
    op.execute("DELETE FROM plans WHERE instance IS NULL")
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.alter_column("instance", existing_type=sa.JSON(), nullable=False)
        batch_op.drop_column("request")
