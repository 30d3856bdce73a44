"""vehicles.flight_params: the PX4 parameters a vehicle last reported, so plans for it are priced at them;
uav_profiles.climb_rate_mps and descent_rate_mps: the vertical rates the flight model prices climbs with

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-18 01:50:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("vehicles", schema=None) as batch_op:
        batch_op.add_column(sa.Column("flight_params", sa.JSON(), nullable=True))
    with op.batch_alter_table("uav_profiles", schema=None) as batch_op:
        batch_op.add_column(sa.Column("climb_rate_mps", sa.Float(), nullable=False, server_default="3.0"))
        batch_op.add_column(sa.Column("descent_rate_mps", sa.Float(), nullable=False, server_default="1.5"))


def downgrade() -> None:
    with op.batch_alter_table("uav_profiles", schema=None) as batch_op:
        batch_op.drop_column("descent_rate_mps")
        batch_op.drop_column("climb_rate_mps")
    with op.batch_alter_table("vehicles", schema=None) as batch_op:
        batch_op.drop_column("flight_params")
