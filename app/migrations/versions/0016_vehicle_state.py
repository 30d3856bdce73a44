"""Where every vehicle is: vehicles.hangar_id (the hangar it stands in now), state (docked, flying,
charging, unavailable), battery_pct, last_seen_at and position; a vehicle stands in its home hangar
(docked) to begin with, or is unavailable without one

Revision ID: 0016
Revises: 0015
Create Date: 2026-12-19 09:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op


revision: str = "0016"
down_revision: str | None = "0015"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("vehicles", schema=None) as batch_op:
        batch_op.add_column(sa.Column("hangar_id", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("state", sa.String(20), nullable=False, server_default="unavailable"))
        batch_op.add_column(sa.Column("battery_pct", sa.Float(), nullable=True))
        batch_op.add_column(sa.Column("last_seen_at", sa.DateTime(timezone=True), nullable=True))
        batch_op.add_column(sa.Column("position", sa.JSON(), nullable=True))
        batch_op.create_index(batch_op.f("ix_vehicles_hangar_id"), ["hangar_id"], unique=False)
        batch_op.create_foreign_key(
            batch_op.f("fk_vehicles_hangar_id_hangars"), "hangars", ["hangar_id"], ["id"], ondelete="SET NULL"
        )
    op.execute(
        "UPDATE vehicles SET hangar_id = home_hangar_id, state = 'docked' WHERE home_hangar_id IS NOT NULL"
    )
    with op.batch_alter_table("vehicles", schema=None) as batch_op:
        batch_op.alter_column("state", server_default=None)


def downgrade() -> None:
    with op.batch_alter_table("vehicles", schema=None) as batch_op:
        batch_op.drop_constraint(batch_op.f("fk_vehicles_hangar_id_hangars"), type_="foreignkey")
        batch_op.drop_index(batch_op.f("ix_vehicles_hangar_id"))
        batch_op.drop_column("position")
        batch_op.drop_column("last_seen_at")
        batch_op.drop_column("battery_pct")
        batch_op.drop_column("state")
        batch_op.drop_column("hangar_id")
