"""plans.tower_count: how many towers a plan's sorties inspect, in a column of its own (like
sortie_count), so that a list of plans shows it without reading any result; filled from each stored
result

Revision ID: 0020
Revises: 0019
Create Date: 2026-12-19 10:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0020"
down_revision: str | None = "0019"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.add_column(sa.Column("tower_count", sa.Integer(), nullable=True))
    plans = sa.table(
        "plans",
        sa.column("id", sa.Integer()),
        sa.column("result", sa.JSON()),
        sa.column("tower_count", sa.Integer()),
    )
    bind = op.get_bind()
    rows = bind.execute(sa.select(plans.c.id, plans.c.result).where(plans.c.result.is_not(None))).all()
    for plan_id, result in rows:
        towers = sum(len(s.get("towers", [])) for s in (result or {}).get("sorties", []))
        bind.execute(sa.update(plans).where(plans.c.id == plan_id).values(tower_count=towers))


def downgrade() -> None:
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.drop_column("tower_count")
