"""audit_refusals: mutating requests refused without a valid key (or for too many requests), one row per
client address and reason with a count, instead of one audit_log row each

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-20 10:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "audit_refusals",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("client", sa.String(length=100), nullable=False),
        sa.Column("reason", sa.String(length=100), nullable=False),
        sa.Column("status_code", sa.Integer(), nullable=False),
        sa.Column("count", sa.Integer(), nullable=False),
        sa.Column("first_time", sa.DateTime(timezone=True), nullable=False),
        sa.Column("last_time", sa.DateTime(timezone=True), nullable=False),
        sa.Column("last_method", sa.String(length=10), nullable=False),
        sa.Column("last_path", sa.String(length=500), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_audit_refusals")),
        sa.UniqueConstraint("client", "reason", name=op.f("uq_audit_refusals_client_reason")),
    )
    with op.batch_alter_table("audit_refusals", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_audit_refusals_last_time"), ["last_time"], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("audit_refusals", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_audit_refusals_last_time"))
    op.drop_table("audit_refusals")
